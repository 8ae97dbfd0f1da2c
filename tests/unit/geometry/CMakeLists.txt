find_package(assimp REQUIRED)

membrane_test(geometry_test
  SOURCES sphere_test.cpp butterfly_test.cpp surface_test.cpp mesh_export_test.cpp
  LIBS membrane::geometry assimp::assimp
  LABELS unit)

if(MEMBRANE_WITH_BENCH AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists_reference.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists_reference.cmake)
endif()
