# The subdivision benchmark: geometry::Subdivider against OpenMesh's modified butterfly, and
# the machine's memory bandwidth (STREAM triad) measured in the same run.
membrane_library(bench
  SOURCES
    src/subdivide_bench.cpp
    src/stream.cpp
  PUBLIC_DEPS membrane::geometry membrane::reference
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
