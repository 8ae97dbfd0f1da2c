find_package(assimp REQUIRED)

membrane_test(geometry_test
  SOURCES sphere_test.cpp butterfly_test.cpp surface_test.cpp mesh_export_test.cpp
  LIBS membrane::geometry assimp::assimp
  LABELS unit)

# Re-meshing: import and validation, procedural shapes, surface distances, the pipeline.
membrane_test(geometry_import_test SOURCES import_test.cpp shapes_test.cpp LIBS membrane::geometry assimp::assimp LABELS unit)
membrane_test(geometry_distance_test SOURCES surface_distance_test.cpp LIBS membrane::geometry LABELS unit)
membrane_test(geometry_remesh_test SOURCES sphere_map_test.cpp domain_embedding_test.cpp sphere_lookup_test.cpp remesh_test.cpp
  LIBS membrane::geometry LABELS unit)

if(MEMBRANE_WITH_BENCH AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists_reference.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists_reference.cmake)
endif()
