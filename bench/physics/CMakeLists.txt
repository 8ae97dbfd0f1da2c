# The physics benchmarks (issue 4): error against run time with Boost.Odeint's steppers as the
# peers (work_precision), the stiff and extreme sweep (stability), and the sweep's speed against
# memory bandwidth and Eigen's sparse product (physics).
find_package(Boost 1.74 REQUIRED)

membrane_library(physics_bench
  SOURCES
    src/odeint_peers.cpp
    src/bench_problems.cpp
    src/work_precision_bench.cpp
    src/stability_bench.cpp
    src/physics_bench.cpp
  PUBLIC_DEPS membrane::physics membrane::stream_triad
  PRIVATE_DEPS membrane::session nlohmann_json::nlohmann_json Boost::headers)
