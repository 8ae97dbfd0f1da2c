# peer/session: the scene's surface, level, material and integrator as the simulator gets them.
membrane_test(session_test SOURCES local_session_test.cpp LIBS membrane::session LABELS unit)
# A peer's region under a plan, and partitioned simulation in one process: lockstep equals one peer.
membrane_test(region_test SOURCES region_test.cpp LIBS membrane::session LABELS unit)
# Two actors and a viewer over UDP on 127.0.0.1, actors in threads: lockstep exact, loose close, viewer replica.
membrane_test(network_session_test SOURCES network_session_test.cpp LIBS membrane::session LABELS unit)
if(MEMBRANE_WITH_RENDER)
  # Frames on demand: only while watched, paced by rate and takes, tint, picks.
  membrane_test(frame_source_test SOURCES frame_source_test.cpp LIBS membrane::session membrane::render LABELS unit)
endif()
