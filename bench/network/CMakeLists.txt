# bench/network (issue 11, section 5): peers on loopback, two net::TileExchange instances in one
# process over real UDP sockets on 127.0.0.1, the surface moved by a session's simulator
# (network_bench.hpp).
membrane_library(network_bench
  SOURCES src/network_bench.cpp
  PRIVATE_DEPS membrane::net membrane::session membrane::protocol nlohmann_json::nlohmann_json)
