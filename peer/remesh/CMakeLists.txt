# peer/remesh: the re-meshing pipeline (DESIGN.md, "Geometry pipeline"): import and
# validation, the map to the sphere, the domain's embedding, the exact lookup, surface
# distances, procedural shapes. Uses peer/geometry (and assimp and Eigen, privately).
find_package(assimp REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

membrane_library(remesh
  SOURCES
    src/import.cpp
    src/file_checks.cpp
    src/contained.cpp
    src/shapes.cpp
    src/surface_distance.cpp
    src/sphere_map.cpp
    src/stretch_map.cpp
    src/domain_embedding.cpp
    src/sphere_lookup.cpp
    src/remesh.cpp
  PUBLIC_DEPS membrane::geometry
  PRIVATE_DEPS assimp::assimp Eigen3::Eigen)
