# peer/control: the peer's client of the coordinator (REST calls and the control WebSocket, on
# Boost.Beast). Uses protocol/ only; nothing of server/.
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
membrane_library(control
  SOURCES
    src/coordinator_client.cpp
    src/control_channel.cpp
    src/reconnecting_socket.cpp
    src/frame_channel.cpp
  PUBLIC_DEPS membrane::protocol nlohmann_json::nlohmann_json
  PRIVATE_DEPS Boost::headers Threads::Threads)  # Beast stays behind the headers (pimpl)
# IMPORTANT: Beast's string_view is std::string_view, as in server/api (which sets it PUBLIC). The
# switch changes the types of Beast's inline functions, so every translation unit of a program must
# agree on it (a test linking both without it crashed in basic_fields: an ODR violation).
target_compile_definitions(membrane_control PUBLIC BOOST_BEAST_USE_STD_STRING_VIEW=1)
