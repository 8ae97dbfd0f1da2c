# bench/render (issue 12, section 5): frames rendered off-screen and encoded, on one core, against
# the plain Gouraud drawing of the full level in the same run (render_bench.hpp); and the whole path,
# coordinator and peers as processes, observers and poke to pixels (render_system_bench.hpp).
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
membrane_library(render_bench
  SOURCES src/render_bench.cpp src/render_system_bench.cpp
  PRIVATE_DEPS membrane::render membrane::geometry membrane::protocol membrane::control Boost::headers Threads::Threads
               nlohmann_json::nlohmann_json)
# Beast's response parser (the /metrics scrape) and std::regex trip GCC 12's false
# maybe-uninitialized inside /usr/include under the asan preset's -O2 (as coordinator_e2e_test).
set_source_files_properties(src/render_system_bench.cpp PROPERTIES COMPILE_OPTIONS $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
