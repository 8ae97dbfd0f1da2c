# peer/cli: the membrane-peer command. main.cpp only parses arguments; the commands are a library
# so tests run the same code users do.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)

membrane_library(cli
  SOURCES src/sphere_command.cpp src/remesh_command.cpp src/shape_command.cpp src/simulate_command.cpp src/commands.cpp
  PUBLIC_DEPS membrane::geometry membrane::physics
  PRIVATE_DEPS CLI11::CLI11 nlohmann_json::nlohmann_json)
if(MEMBRANE_WITH_RENDER)
  target_link_libraries(membrane_cli PRIVATE membrane::render)
  target_compile_definitions(membrane_cli PRIVATE MEMBRANE_WITH_RENDER=1)
endif()
if(MEMBRANE_WITH_BENCH)
  target_link_libraries(membrane_cli PRIVATE membrane::bench membrane::remesh_bench membrane::physics_bench)
  target_compile_definitions(membrane_cli PRIVATE MEMBRANE_WITH_BENCH=1)
endif()

add_executable(membrane-peer src/main.cpp)
target_link_libraries(membrane-peer PRIVATE membrane::cli membrane::options)
