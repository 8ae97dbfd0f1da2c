# tests/unit/planner: the tile graph, figures, nearestNode and the partition planner; with the
# benchmarks, the partition bench against METIS on a quick setting.
membrane_test(planner_test
  SOURCES tile_graph_test.cpp nearest_node_test.cpp partition_planner_test.cpp
  LIBS membrane::planner
  LABELS unit)

if(MEMBRANE_WITH_BENCH)
  membrane_test(partition_bench_test
    SOURCES partition_bench_test.cpp
    LIBS membrane::partition_bench  # nlohmann-json comes with membrane::protocol
    LABELS unit)
endif()
