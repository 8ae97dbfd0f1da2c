# The re-meshing benchmark (issue 3, section 6): remesh::remesh on procedural inputs against
# the targets (time, error, folds), the level and fidelity sweeps, and the exact lookup against
# the paper's raster one when rendering is built.
membrane_library(remesh_bench
  SOURCES src/remesh_bench.cpp
  PUBLIC_DEPS membrane::remesh
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
if(MEMBRANE_WITH_RENDER)
  target_link_libraries(membrane_remesh_bench PRIVATE membrane::render)
  target_compile_definitions(membrane_remesh_bench PRIVATE MEMBRANE_WITH_RENDER=1)
endif()
