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
# GCC 12 at -O2 under ASan reports Beast's response parser's boost::optional<std::uint64_t>
# (content length) as maybe-uninitialized inside /usr/include (a false positive the system-header
# rule misses after inlining); only the test client parses responses.
target_compile_options(coordinator_e2e_test PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
