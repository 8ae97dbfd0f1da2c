#include "membrane/render/offscreen_context.hpp"

#include <GL/gl.h>
#include <GL/osmesa.h>

#include <algorithm>
#include <atomic>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace membrane::render {

std::atomic<std::uint64_t> OffscreenContext::contextsCreated_{0};

namespace {

std::string sizeText(int width, int height) { return std::to_string(width) + " x " + std::to_string(height); }

const char* formatText(PixelFormat format) {
  return format == PixelFormat::RgbaFloat32 ? "float (RGBA, GL_FLOAT)" : "RGBA8 (RGBA, GL_UNSIGNED_BYTE)";
}

// glClampColor is GL 3.0 (ARB_color_buffer_float): reach it through OSMesa rather than rely on
// gl.h declaring it.
using ClampColorFunction = void (*)(GLenum target, GLenum clamp);

ClampColorFunction clampColorFunction() {
  OSMESAproc proc = OSMesaGetProcAddress("glClampColor");
  if (proc == nullptr) proc = OSMesaGetProcAddress("glClampColorARB");
  // OSMESAproc is void (*)(): a generic function pointer, converted back to the real type.
  return reinterpret_cast<ClampColorFunction>(proc);
}

}  // namespace

struct OffscreenContext::Impl {
  int width = 0;
  int height = 0;
  PixelFormat format = PixelFormat::Rgba8;
  OSMesaContext context = nullptr;
  std::vector<float> floats;
  std::vector<std::uint8_t> bytes;

  ~Impl() {
    if (context == nullptr) return;
    if (OSMesaGetCurrentContext() == context) OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0);
    OSMesaDestroyContext(context);
  }

  void* buffer() { return format == PixelFormat::RgbaFloat32 ? static_cast<void*>(floats.data()) : bytes.data(); }

  void makeCurrent() {
    if (OSMesaGetCurrentContext() == context) {
      // One context, one buffer: current already means bound to ours.
      return;
    }
    const GLenum type = format == PixelFormat::RgbaFloat32 ? GL_FLOAT : GL_UNSIGNED_BYTE;
    if (OSMesaMakeCurrent(context, buffer(), type, width, height) != GL_TRUE) {
      throw std::runtime_error(std::string("OSMesa: cannot bind a ") + formatText(format) + " buffer of " +
                               sizeText(width, height) + " pixels");
    }
  }
};

OffscreenContext::OffscreenContext(int width, int height, PixelFormat format, DepthBuffer depth) : impl_(std::make_unique<Impl>()) {
  if (width < 1 || height < 1) {
    throw std::invalid_argument("an off-screen context needs at least 1 x 1 pixels, not " + sizeText(width, height));
  }
  const int largest = maxSize();
  if (width > largest || height > largest) {
    throw std::runtime_error("OSMesa: a buffer of " + sizeText(width, height) + " pixels exceeds the largest, " +
                             sizeText(largest, largest));
  }
  Impl& d = *impl_;
  d.width = width;
  d.height = height;
  d.format = format;
  const std::size_t values = 4 * std::size_t(width) * std::size_t(height);
  if (format == PixelFormat::RgbaFloat32) {
    d.floats.assign(values, 0.0f);
  } else {
    d.bytes.assign(values, 0);
  }

  const int depthBits = depth == DepthBuffer::Depth24 ? 24 : 0;
  const int attributes[] = {OSMESA_FORMAT,     OSMESA_RGBA, OSMESA_DEPTH_BITS, depthBits, OSMESA_STENCIL_BITS, 0,
                            OSMESA_ACCUM_BITS, 0,           OSMESA_PROFILE,    OSMESA_COMPAT_PROFILE, 0};
  d.context = OSMesaCreateContextAttribs(attributes, nullptr);
  if (d.context == nullptr) {
    throw std::runtime_error(std::string("OSMesa: cannot create a ") +
                             (format == PixelFormat::RgbaFloat32 ? "float" : "RGBA8") +
                             " context (compatibility profile)");
  }
  ++contextsCreated_;
  d.makeCurrent();

  if (format == PixelFormat::RgbaFloat32) {
    GLint type = 0;
    OSMesaGetIntegerv(OSMESA_TYPE, &type);
    GLint redBits = 0;
    glGetIntegerv(GL_RED_BITS, &redBits);
    if (type != GL_FLOAT || redBits != 32) {
      throw std::runtime_error("OSMesa: cannot create a float context: got a " + std::to_string(redBits) +
                               "-bit colour buffer");
    }
    // IMPORTANT: a compatibility context clamps vertex colours to [0, 1] by default
    // (GL_CLAMP_VERTEX_COLOR = GL_TRUE); positions as colours need that off, and fragment
    // clamping off too (its default, GL_FIXED_ONLY, already leaves float buffers alone).
    const ClampColorFunction clampColor = clampColorFunction();
    if (clampColor == nullptr) {
      throw std::runtime_error("OSMesa: no glClampColor; float colours would be clamped to [0, 1]");
    }
    clampColor(GL_CLAMP_VERTEX_COLOR, GL_FALSE);
    clampColor(GL_CLAMP_FRAGMENT_COLOR, GL_FALSE);
    clampColor(GL_CLAMP_READ_COLOR, GL_FALSE);
    GLint vertexClamp = GL_TRUE;
    glGetIntegerv(GL_CLAMP_VERTEX_COLOR, &vertexClamp);
    if (vertexClamp != GL_FALSE) throw std::runtime_error("OSMesa: cannot turn off vertex colour clamping");
  }

  glViewport(0, 0, width, height);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_BLEND);
  glDisable(GL_CULL_FACE);
  glDisable(GL_LIGHTING);
  glDisable(GL_DITHER);
  glShadeModel(GL_SMOOTH);
  if (glGetError() != GL_NO_ERROR) throw std::runtime_error("OSMesa: GL error while setting up the context");
}

OffscreenContext::~OffscreenContext() = default;
OffscreenContext::OffscreenContext(OffscreenContext&&) noexcept = default;
OffscreenContext& OffscreenContext::operator=(OffscreenContext&&) noexcept = default;

int OffscreenContext::width() const { return impl_->width; }
int OffscreenContext::height() const { return impl_->height; }
PixelFormat OffscreenContext::format() const { return impl_->format; }

void OffscreenContext::makeCurrent() { impl_->makeCurrent(); }

void OffscreenContext::clear(const std::array<float, 4>& rgba) {
  impl_->makeCurrent();
  glClearColor(rgba[0], rgba[1], rgba[2], rgba[3]);
  glClear(GL_COLOR_BUFFER_BIT);
}

void OffscreenContext::drawTriangles(const Window2D& window, std::span<const float> xy, std::span<const float> rgba) {
  if (xy.size() % 6 != 0 || rgba.size() != 2 * xy.size()) {
    throw std::invalid_argument("drawTriangles: need 2 coordinates and 4 colour values per vertex, 3 vertices per "
                                "triangle; got " + std::to_string(xy.size()) + " coordinates and " +
                                std::to_string(rgba.size()) + " colour values");
  }
  if (!(window.right != window.left) || !(window.top != window.bottom)) {
    throw std::invalid_argument("drawTriangles: the window has zero width or height");
  }
  impl_->makeCurrent();
  glMatrixMode(GL_PROJECTION);
  glLoadIdentity();
  glOrtho(window.left, window.right, window.bottom, window.top, -1.0, 1.0);
  glMatrixMode(GL_MODELVIEW);
  glLoadIdentity();
  if (xy.empty()) return;

  glEnableClientState(GL_VERTEX_ARRAY);
  glEnableClientState(GL_COLOR_ARRAY);
  glVertexPointer(2, GL_FLOAT, 0, xy.data());
  glColorPointer(4, GL_FLOAT, 0, rgba.data());
  // Client arrays are read during the call; draw in batches that GLsizei surely holds.
  constexpr std::size_t kBatchVertices = 3 * (std::size_t(1) << 20);
  const std::size_t vertices = xy.size() / 2;
  for (std::size_t first = 0; first < vertices; first += kBatchVertices) {
    const std::size_t count = std::min(kBatchVertices, vertices - first);
    glDrawArrays(GL_TRIANGLES, GLint(first), GLsizei(count));
  }
  glDisableClientState(GL_COLOR_ARRAY);
  glDisableClientState(GL_VERTEX_ARRAY);
  if (const GLenum error = glGetError(); error != GL_NO_ERROR) {
    throw std::runtime_error("OSMesa: GL error " + std::to_string(error) + " while drawing triangles");
  }
}

void OffscreenContext::finish() {
  impl_->makeCurrent();
  glFinish();
}

std::span<const float> OffscreenContext::floatPixels() const {
  if (impl_->format != PixelFormat::RgbaFloat32) throw std::logic_error("floatPixels() of an RGBA8 context");
  return impl_->floats;
}

std::span<const std::uint8_t> OffscreenContext::bytePixels() const {
  if (impl_->format != PixelFormat::Rgba8) throw std::logic_error("bytePixels() of a float context");
  return impl_->bytes;
}

int OffscreenContext::maxSize() {
  GLint width = 0;
  GLint height = 0;
  OSMesaGetIntegerv(OSMESA_MAX_WIDTH, &width);
  OSMesaGetIntegerv(OSMESA_MAX_HEIGHT, &height);
  return std::min(width, height);
}

}  // namespace membrane::render
