# The coordinator: its routes without sockets (unit), and over real sockets on loopback with a
# Beast client (integration).
membrane_test(coordinator_test
  SOURCES coordinator_test.cpp
  LIBS membrane::api membrane::planner
  LABELS unit)

membrane_test(coordinator_e2e_test
  SOURCES coordinator_e2e_test.cpp
  LIBS membrane::http membrane::planner
  LABELS integration)
