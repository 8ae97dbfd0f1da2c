# peer/remesh: import and validation, procedural shapes, surface distances, the pipeline.
find_package(assimp REQUIRED)

membrane_test(remesh_import_test SOURCES import_test.cpp shapes_test.cpp LIBS membrane::remesh assimp::assimp LABELS unit)
membrane_test(remesh_distance_test SOURCES surface_distance_test.cpp LIBS membrane::remesh LABELS unit)
membrane_test(remesh_pipeline_test SOURCES sphere_map_test.cpp domain_embedding_test.cpp sphere_lookup_test.cpp remesh_test.cpp
  LIBS membrane::remesh LABELS unit)
