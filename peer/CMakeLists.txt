# peer/: everything that computes. One folder (and library target) per concern; the arrows
# point one way: geometry <- remesh, geometry <- physics, render <- remesh (the raster lookup);
# net (UDP datagrams, fault injection) knows none of them; session composes them for a scene;
# cli over session.
add_subdirectory(geometry)
add_subdirectory(remesh)
add_subdirectory(physics)
add_subdirectory(net)
add_subdirectory(control)  # the coordinator's client (Beast): REST calls and the control WebSocket
if(MEMBRANE_WITH_RENDER)
  add_subdirectory(render)  # OSMesa; a compute-only peer builds without it
endif()
add_subdirectory(session)
add_subdirectory(cli)
