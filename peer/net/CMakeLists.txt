# peer/net: the UDP transport (opaque datagrams, polled by the simulation loop) and the fault
# injector tests and the bench put in front of it. Knows nothing of packets' contents.
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
membrane_library(net
  SOURCES
    src/udp_socket.cpp
    src/fault_injector.cpp
  PUBLIC_DEPS membrane::protocol Boost::headers Threads::Threads)
