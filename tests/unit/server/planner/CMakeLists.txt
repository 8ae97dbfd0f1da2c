# server/planner: the tile graph, figures, nearestNode and the partition planner.
membrane_test(planner_test
  SOURCES tile_graph_test.cpp nearest_node_test.cpp partition_planner_test.cpp
  LIBS membrane::planner
  LABELS unit)
