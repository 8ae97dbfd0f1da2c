# peer/session: the scene's surface, level, material and integrator as the simulator gets them.
membrane_test(session_test SOURCES local_session_test.cpp LIBS membrane::session LABELS unit)
# A peer's region under a plan, and partitioned simulation in one process: lockstep equals one peer.
membrane_test(region_test SOURCES region_test.cpp LIBS membrane::session LABELS unit)
