# peer/cli: the membrane-peer command. main.cpp only calls the library, so tests run the same
# code users do; subcommands.hpp (the one parse and dispatch) is membrane-bench's too. Links
# nothing of bench/.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)

membrane_library(cli
  SOURCES src/subcommands.cpp src/sphere_command.cpp src/remesh_command.cpp src/shape_command.cpp src/simulate_command.cpp
          src/peer_command.cpp src/commands.cpp
  PUBLIC_DEPS membrane::geometry membrane::net CLI11::CLI11
  PRIVATE_DEPS membrane::remesh membrane::physics membrane::session membrane::control nlohmann_json::nlohmann_json)
if(MEMBRANE_WITH_RENDER)
  target_link_libraries(membrane_cli PRIVATE membrane::render)
  target_compile_definitions(membrane_cli PRIVATE MEMBRANE_WITH_RENDER=1)
endif()

add_executable(membrane-peer src/main.cpp)
target_link_libraries(membrane-peer PRIVATE membrane::cli membrane::options)
# One translation unit (CMake's unity build): CLI11, header-only in Debian, compiles once.
set_target_properties(membrane_cli PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
install(TARGETS membrane-peer RUNTIME)  # docker/: the run image takes what cmake --install puts in its prefix
