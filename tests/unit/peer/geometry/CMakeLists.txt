# peer/geometry: the sphere, butterfly subdivision, surfaces, export; with the benchmarks'
# peer libraries, our butterfly against OpenMesh's (bench/reference).
find_package(assimp REQUIRED)

membrane_test(geometry_test
  SOURCES sphere_test.cpp butterfly_test.cpp butterfly_kernels_test.cpp surface_test.cpp mesh_export_test.cpp
  LIBS membrane::geometry assimp::assimp
  LABELS unit)
# butterfly_kernels_test compares both builds of the row passes (private to peer/geometry).
target_include_directories(geometry_test PRIVATE ${PROJECT_SOURCE_DIR}/peer/geometry/src)

if(MEMBRANE_WITH_BENCH)
  membrane_test(geometry_reference_test
    SOURCES butterfly_reference_test.cpp
    LIBS membrane::geometry membrane::openmesh_reference
    LABELS unit)
endif()
