# server/planner: partition planning over the tile graph (pure, no I/O; see partition_planner.hpp)
membrane_library(planner
  SOURCES
    src/tile_graph.cpp
    src/nearest_node.cpp
    src/partition_planner.cpp
  PUBLIC_DEPS membrane::protocol)
