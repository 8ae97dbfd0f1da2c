# peer/session: the scene's surface, level, material and integrator as the simulator gets them.
membrane_test(session_test SOURCES local_session_test.cpp LIBS membrane::session LABELS unit)
