find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# CHOLMOD (SuiteSparse 5 on Debian 12) has no CMake package: find the header and libraries.
# BLAS comes through the system's alternative (OpenBLAS once libopenblas0-serial is installed).
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig REQUIRED)
add_library(membrane_cholmod INTERFACE)
target_include_directories(membrane_cholmod SYSTEM INTERFACE ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(membrane_cholmod INTERFACE ${CHOLMOD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY})

membrane_library(physics
  SOURCES
    src/membrane_operator.cpp
    src/membrane_model.cpp
    src/sweep_kernels_baseline.cpp
    src/sweep_kernels_avx2.cpp
    src/nystrom_kernels_baseline.cpp
    src/nystrom_kernels_avx2.cpp
    src/stage_kernels_baseline.cpp
    src/stage_kernels_avx2.cpp
    src/node_domain.cpp
    src/integrators.cpp
    src/nystrom_integrators.cpp
    src/implicit_integrators.cpp
    src/sparse_cholesky.cpp
    src/modes.cpp
    src/poke_loads.cpp
    src/simulator.cpp
  PUBLIC_DEPS membrane::geometry Eigen3::Eigen
  PRIVATE_DEPS membrane_cholmod)
# The hot loops (the sweep, the second-order methods' passes, the embedded pairs' stage loops):
# -O3 for both builds of each, and AVX2 (without FMA, so the bits match the baseline) for the
# second, which runs only on CPUs that have it.
set_source_files_properties(src/sweep_kernels_baseline.cpp src/nystrom_kernels_baseline.cpp src/stage_kernels_baseline.cpp
                            PROPERTIES COMPILE_OPTIONS "-O3")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set_source_files_properties(src/sweep_kernels_avx2.cpp src/nystrom_kernels_avx2.cpp src/stage_kernels_avx2.cpp
                              PROPERTIES COMPILE_OPTIONS "-O3;-mavx2")
endif()
