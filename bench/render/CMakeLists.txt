# bench/render (issue 12, section 5): frames rendered off-screen and encoded, on one core, against
# the plain Gouraud drawing of the full level in the same run (render_bench.hpp).
membrane_library(render_bench
  SOURCES src/render_bench.cpp
  PRIVATE_DEPS membrane::render membrane::geometry membrane::protocol nlohmann_json::nlohmann_json)
