# peer/geometry: grid fields, the regular sphere, butterfly subdivision, surfaces, export.
# Uses protocol/ only (and assimp, privately, to write meshes).
find_package(assimp REQUIRED)

membrane_library(geometry
  SOURCES
    src/grid_field.cpp
    src/sphere.cpp
    src/butterfly.cpp
    src/butterfly_kernels_baseline.cpp
    src/butterfly_kernels_avx2.cpp
    src/surface.cpp
    src/mesh_export.cpp
  PUBLIC_DEPS membrane::protocol
  PRIVATE_DEPS assimp::assimp)
# The butterfly passes are the hot loop of this part: -O3 for both builds of them, and AVX2
# with FMA for the second, which Subdivider runs only on CPUs that have both. -ffp-contract=off
# holds: the kernels fuse only products by powers of two, by hand, and the bits match the
# baseline's.
set_source_files_properties(src/butterfly_kernels_baseline.cpp PROPERTIES COMPILE_OPTIONS "-O3")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set_source_files_properties(src/butterfly_kernels_avx2.cpp PROPERTIES COMPILE_OPTIONS "-O3;-mavx2;-mfma")
endif()
