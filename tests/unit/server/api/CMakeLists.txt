# server/api without sockets: every route through Coordinator::handle, one file per resource as
# in server/api/src. coordinator_test_support.hpp (requests in memory, a recording EventSink,
# scratch directories) is tests/support's, shared with the end-to-end tests in tests/integration.
membrane_test(coordinator_test
  SOURCES
    request_target_test.cpp sessions_routes_test.cpp peers_routes_test.cpp partition_routes_test.cpp
    pokes_routes_test.cpp geometry_routes_test.cpp metrics_and_static_routes_test.cpp websockets_test.cpp
    coordinator_test.cpp frames_test.cpp limits_test.cpp
  LIBS membrane::api membrane::planner membrane::store
  LABELS unit)
# As membrane_api: one translation unit, so Beast and nlohmann-json compile once, not nine times.
set_target_properties(coordinator_test PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
