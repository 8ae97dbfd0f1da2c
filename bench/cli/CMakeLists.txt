# bench/cli: membrane-bench, every benchmark of bench/ as a subcommand (main.cpp only calls
# the library). The parse and dispatch are membrane-peer's (membrane/cli/subcommands.hpp).
membrane_library(bench_cli
  SOURCES src/bench_command.cpp
  PUBLIC_DEPS membrane::cli  # the exit statuses (membrane/cli/exit_status.hpp)
  PRIVATE_DEPS membrane::subdivide_bench membrane::remesh_bench membrane::physics_bench
               membrane::partition_bench membrane::network_bench
               $<$<BOOL:${MEMBRANE_WITH_RENDER}>:membrane::render_bench>)
if(MEMBRANE_WITH_RENDER)
  target_compile_definitions(membrane_bench_cli PRIVATE MEMBRANE_WITH_RENDER)
endif()

add_executable(membrane-bench src/main.cpp)
target_link_libraries(membrane-bench PRIVATE membrane::bench_cli membrane::options)
