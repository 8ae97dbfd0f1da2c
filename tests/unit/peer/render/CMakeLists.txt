membrane_test(render_test
  SOURCES offscreen_context_test.cpp raster_lookup_test.cpp surface_renderer_test.cpp
  LIBS membrane::render
  LABELS unit)
