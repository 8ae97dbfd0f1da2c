# server/cli: the membrane-coordinator command (main.cpp only calls the library).
find_package(CLI11 REQUIRED)
membrane_library(coordinator_cli
  SOURCES src/coordinator_command.cpp
  PUBLIC_DEPS membrane::http
  PRIVATE_DEPS CLI11::CLI11)
add_executable(membrane-coordinator src/main.cpp)
target_link_libraries(membrane-coordinator PRIVATE membrane::coordinator_cli membrane::options)
install(TARGETS membrane-coordinator RUNTIME)  # docker/: the run image takes what cmake --install puts in its prefix
