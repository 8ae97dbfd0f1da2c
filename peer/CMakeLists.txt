# peer/: everything that computes. One folder (and library target) per concern.
add_subdirectory(geometry)
add_subdirectory(physics)
if(MEMBRANE_WITH_RENDER)
  add_subdirectory(render)  # OSMesa; a compute-only peer builds without it
endif()
