find_package(assimp REQUIRED)

membrane_library(geometry
  SOURCES
    src/grid_field.cpp
    src/sphere.cpp
    src/butterfly.cpp
    src/surface.cpp
    src/mesh_export.cpp
  PUBLIC_DEPS membrane::protocol
  PRIVATE_DEPS assimp::assimp)
# The butterfly passes are the hot loop of this part.
set_source_files_properties(src/butterfly.cpp PROPERTIES COMPILE_OPTIONS "-O3")
