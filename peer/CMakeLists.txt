# peer/: everything that computes. One folder (and library target) per concern; the arrows
# point one way: geometry <- remesh, geometry <- physics, render <- remesh (the raster lookup);
# session composes them for a scene; cli over session.
add_subdirectory(geometry)
add_subdirectory(remesh)
add_subdirectory(physics)
if(MEMBRANE_WITH_RENDER)
  add_subdirectory(render)  # OSMesa; a compute-only peer builds without it
endif()
add_subdirectory(session)
add_subdirectory(cli)
