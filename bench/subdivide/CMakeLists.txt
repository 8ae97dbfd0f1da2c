# The subdivision benchmark: geometry::Subdivider against OpenMesh's modified butterfly, and
# the machine's memory bandwidth (STREAM triad) measured in the same run.
membrane_library(subdivide_bench
  SOURCES src/subdivide_bench.cpp
  PUBLIC_DEPS membrane::geometry membrane::stream_triad
  PRIVATE_DEPS membrane::openmesh_reference nlohmann_json::nlohmann_json)
