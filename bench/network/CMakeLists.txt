# bench/network (issue 11, section 5): peers on loopback, two net::TileExchange instances in one
# process over real UDP sockets on 127.0.0.1, the surface moved by a session's simulator
# (network_bench.hpp); whole peers (session::NetworkSession) in threads for coupling, sleeping
# and speedup (network_session_bench.hpp), the last against bench/stream's triad.
membrane_library(network_bench
  SOURCES src/network_bench.cpp src/network_session_bench.cpp
  PRIVATE_DEPS membrane::net membrane::session membrane::protocol membrane::geometry membrane::stream_triad
               nlohmann_json::nlohmann_json)
