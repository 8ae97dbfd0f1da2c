# peer/render: off-screen GL (OSMesa) and what is drawn with it. Uses peer/geometry, and
# peer/remesh for the raster lookup's contract (remesh::LookupFunction).
# OSMesa stays private: consumers see GL-free headers and link nothing of it themselves.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMesa REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(TurboJpeg REQUIRED IMPORTED_TARGET libturbojpeg)  # frames (Debian: libturbojpeg0-dev)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)  # the camera's matrices and the pick's ray
# libOSMesa exports the GL entry points itself (it links Mesa's libglapi), so osmesa.pc's
# -lOSMesa is the whole link line; GL/gl.h comes from libgl-dev, which libosmesa6-dev pulls in.
find_path(MEMBRANE_GL_INCLUDE_DIR GL/gl.h HINTS ${OSMesa_INCLUDE_DIRS} REQUIRED
  DOC "Directory holding GL/gl.h (Debian: libgl-dev)")

membrane_library(render
  SOURCES
    src/offscreen_context.cpp
    src/raster_lookup.cpp
    src/jpeg.cpp
    src/surface_renderer.cpp
  PUBLIC_DEPS membrane::geometry membrane::remesh
  PRIVATE_DEPS PkgConfig::OSMesa PkgConfig::TurboJpeg Eigen3::Eigen)
# System include: GL headers are not ours to keep warning-free.
target_include_directories(membrane_render SYSTEM PRIVATE ${MEMBRANE_GL_INCLUDE_DIR})
