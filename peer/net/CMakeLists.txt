# peer/net: the UDP transport (opaque datagrams, polled by the simulation loop), the fault
# injector tests and the bench put in front of it, the per-sender rate limit, and the tile
# exchange over them (packets from protocol/, tiles and values in, replicas out; nothing of physics).
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
membrane_library(net
  SOURCES
    src/udp_socket.cpp
    src/fault_injector.cpp
    src/tile_exchange.cpp
    src/rate_limit.cpp
  PUBLIC_DEPS membrane::protocol Boost::headers Threads::Threads)
