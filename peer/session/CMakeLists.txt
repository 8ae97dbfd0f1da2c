# peer/session: composes what a scene needs: the surface from geometry or remesh and the
# simulator from physics (local_session.hpp, one peer), a peer's region under a plan
# (region.hpp), and the simulator restricted to it exchanging tiles over peer/net
# (network_session.hpp), and frames on demand for observers (frame_source.hpp, with
# MEMBRANE_WITH_RENDER). The one place that ties the parts of a peer together.
membrane_library(session
  SOURCES src/local_session.cpp src/region.cpp src/network_session.cpp
  PUBLIC_DEPS membrane::geometry membrane::physics membrane::protocol membrane::net
  PRIVATE_DEPS membrane::remesh)
if(MEMBRANE_WITH_RENDER)
  target_sources(membrane_session PRIVATE src/frame_source.cpp)
  target_link_libraries(membrane_session PRIVATE membrane::render)
endif()
