# bench/partition: our planner against METIS on the same tile graph (partition_bench.hpp).
# METIS is Debian's libmetis-dev (no CMake package of its own).
find_path(METIS_INCLUDE_DIR metis.h)
find_library(METIS_LIBRARY metis)
if(NOT METIS_INCLUDE_DIR OR NOT METIS_LIBRARY)
  message(FATAL_ERROR "bench/partition needs METIS (metis.h and libmetis): install Debian's libmetis-dev, "
                      "or configure with -DMEMBRANE_WITH_BENCH=OFF")
endif()

membrane_library(partition_bench
  SOURCES src/partition_bench.cpp
  PUBLIC_DEPS membrane::planner
  PRIVATE_DEPS nlohmann_json::nlohmann_json ${METIS_LIBRARY})
target_include_directories(membrane_partition_bench SYSTEM PRIVATE ${METIS_INCLUDE_DIR})
