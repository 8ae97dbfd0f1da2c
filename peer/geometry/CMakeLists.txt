find_package(assimp REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

membrane_library(geometry
  SOURCES
    src/grid_field.cpp
    src/sphere.cpp
    src/butterfly.cpp
    src/surface.cpp
    src/mesh_export.cpp
    src/import.cpp
    src/shapes.cpp
    src/surface_distance.cpp
    src/sphere_map.cpp
    src/domain_embedding.cpp
    src/sphere_lookup.cpp
    src/remesh.cpp
  PUBLIC_DEPS membrane::protocol
  PRIVATE_DEPS assimp::assimp Eigen3::Eigen)
# The butterfly passes are the hot loop of this part.
set_source_files_properties(src/butterfly.cpp PROPERTIES COMPILE_OPTIONS "-O3")
