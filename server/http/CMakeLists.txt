# server/http: Boost.Beast sockets over server/api.
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
membrane_library(http
  SOURCES src/server.cpp
  PUBLIC_DEPS membrane::api Boost::headers Threads::Threads)
