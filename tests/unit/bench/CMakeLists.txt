# tests/unit/bench: the benchmarks' own code (built with MEMBRANE_WITH_BENCH).
add_subdirectory(partition)
add_subdirectory(physics)
add_subdirectory(cli)
