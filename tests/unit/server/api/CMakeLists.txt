# server/api without sockets: every route through Coordinator::handle. The support header
# (requests in memory, a recording EventSink, scratch directories) is tests/support's, shared
# with the end-to-end tests in tests/integration.
membrane_test(coordinator_test
  SOURCES coordinator_test.cpp
  LIBS membrane::api membrane::planner
  LABELS unit)
