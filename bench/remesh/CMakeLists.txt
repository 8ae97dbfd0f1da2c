# The re-meshing benchmark (issue 3, section 6): remesh::remesh on procedural inputs against
# the targets (time, error, folds), the level and fidelity sweeps, and the exact lookup against
# the paper's raster one when rendering is built.
membrane_library(remesh_bench
  SOURCES src/remesh_bench.cpp
  PUBLIC_DEPS membrane::remesh
  PRIVATE_DEPS membrane::physics nlohmann_json::nlohmann_json)
if(MEMBRANE_WITH_RENDER)
  target_link_libraries(membrane_remesh_bench PRIVATE membrane::render)
  target_compile_definitions(membrane_remesh_bench PRIVATE MEMBRANE_WITH_RENDER=1)
endif()

# The real inputs (issue 13): CGAL's closed genus-0 demo meshes from Debian's libcgal-demo
# (.ci/deps installs it), extracted from its data archive when the build is configured.
set(MEMBRANE_CGAL_DATA /usr/share/doc/libcgal-demo/data.tar.gz CACHE FILEPATH "libcgal-demo's data archive (the re-meshing bench's real meshes)")
set(cgal_meshes hand handle bear_bis retinal fandisk_large spool diplodocus)
if(EXISTS ${MEMBRANE_CGAL_DATA})
  set(cgal_dir ${CMAKE_CURRENT_BINARY_DIR}/cgal)
  set(patterns)
  set(missing FALSE)
  foreach(name IN LISTS cgal_meshes)
    list(APPEND patterns data/meshes/${name}.off)
    if(NOT EXISTS ${cgal_dir}/data/meshes/${name}.off)
      set(missing TRUE)
    endif()
  endforeach()
  if(missing)
    file(ARCHIVE_EXTRACT INPUT ${MEMBRANE_CGAL_DATA} DESTINATION ${cgal_dir} PATTERNS ${patterns})
  endif()
  target_compile_definitions(membrane_remesh_bench PRIVATE MEMBRANE_CGAL_MESHES="${cgal_dir}/data/meshes")
else()
  message(STATUS "libcgal-demo not installed: the re-meshing bench runs without its real meshes")
endif()
