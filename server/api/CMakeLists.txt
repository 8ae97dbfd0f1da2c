# server/api: the coordinator's state and request handling (no sockets): the state, the route
# table and one file of handlers per resource (include/membrane/api/coordinator.hpp says which
# file holds what). The OpenAPI document is compiled in, so GET /api/v1/openapi.yaml serves
# exactly the file the tests check against.
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)

set(openapi_file ${CMAKE_CURRENT_SOURCE_DIR}/openapi.yaml)
set(openapi_cpp ${CMAKE_CURRENT_BINARY_DIR}/openapi_document.cpp)
add_custom_command(
  OUTPUT ${openapi_cpp}
  COMMAND ${CMAKE_COMMAND} -DINPUT=${openapi_file} -DOUTPUT=${openapi_cpp} -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_text.cmake
  DEPENDS ${openapi_file} ${CMAKE_CURRENT_SOURCE_DIR}/embed_text.cmake
  COMMENT "Embedding openapi.yaml")

membrane_library(api
  SOURCES
    src/coordinator.cpp src/websockets.cpp src/state.cpp src/auth.cpp src/views.cpp src/request_fields.cpp
    src/responses.cpp src/route_table.cpp
    src/sessions_routes.cpp src/geometry_routes.cpp src/peers_routes.cpp src/partition_routes.cpp
    src/pokes_routes.cpp src/frames.cpp src/events_routes.cpp src/metrics_routes.cpp src/static_routes.cpp
    src/request_target.cpp src/tokens.cpp ${openapi_cpp}
  PUBLIC_DEPS membrane::protocol Boost::headers
  PRIVATE_DEPS membrane::planner membrane::store nlohmann_json::nlohmann_json PkgConfig::SODIUM)
# Beast's string_view is std::string_view, as everywhere else in membrane (Beast's own switch).
target_compile_definitions(membrane_api PUBLIC BOOST_BEAST_USE_STD_STRING_VIEW=1)
# One file per resource reads well but compiles Beast and nlohmann-json once a file: build them
# as one translation unit (CMake's unity build; the sources keep their own anonymous namespaces
# apart by name), which takes a fifth of the CPU time. The embedded document stays apart.
set_target_properties(membrane_api PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
set_source_files_properties(${openapi_cpp} PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
