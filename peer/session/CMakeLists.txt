# peer/session: composes what a scene needs (local_session.hpp): the surface from geometry or
# remesh, the simulator from physics; later the UDP exchange and rendering on demand. The one
# place that ties the parts of a peer together.
membrane_library(session
  SOURCES src/local_session.cpp src/region.cpp
  PUBLIC_DEPS membrane::geometry membrane::physics membrane::protocol
  PRIVATE_DEPS membrane::remesh)
