#pragma once
// peer/render: off-screen OpenGL and what is drawn with it: the context below (OSMesa behind
// it: software rasterisation by llvmpipe, no display and no GPU needed, so it runs on headless
// CI), the paper's raster lookup of the re-meshing pipeline (raster_lookup.hpp), and later the
// frames a peer renders for observers. It may use peer/geometry and peer/remesh (the
// lookup's contract), and protocol/ through them; never physics or the network. OSMesa and
// GL stay private to this library: no public header here includes a GL header, and nothing
// outside links OSMesa.
//
// This header: OffscreenContext, one OSMesa context drawing into a buffer it owns.

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <span>

namespace membrane::render {

/// Colour buffer formats. Rgba8: 8 bits per channel, clamped to [0, 1] (frames).
/// RgbaFloat32: 32-bit float per channel, neither vertex nor fragment colours clamped, so
/// values outside [0, 1] come back at float precision (the raster lookup's positions).
enum class PixelFormat { Rgba8, RgbaFloat32 };

/// Whether the context has a depth buffer: the raster lookup draws flat triangles that must not
/// hide each other (None); frames of a closed surface need hidden surfaces removed (Depth24).
enum class DepthBuffer { None, Depth24 };

/// A rectangle of the plane mapped onto the whole buffer (an orthographic projection):
/// left..right across the columns, bottom..top up the rows.
struct Window2D {
  double left = 0;
  double right = 1;
  double bottom = 0;
  double top = 1;
};

/// An OSMesa context with its own colour buffer (a depth buffer if asked, no stencil), legacy
/// (compatibility-profile) GL. Rows are stored bottom to top (GL's convention), 4 channels
/// (R, G, B, A) per pixel, row-major: pixel (column i, row j) starts at 4 * (j * width + i).
///
/// IMPORTANT: a GL context is current on one thread at a time. Every member below makes this
/// context current on the calling thread first; code issuing its own GL calls inside
/// peer/render calls makeCurrent() before them. Use one context from one thread at a time.
class OffscreenContext {
 public:
  /// invalid_argument for a size below 1 pixel; runtime_error when OSMesa cannot create the
  /// context or bind a buffer of this size and format (the message says which).
  OffscreenContext(int width, int height, PixelFormat format, DepthBuffer depth = DepthBuffer::None);
  ~OffscreenContext();
  OffscreenContext(OffscreenContext&&) noexcept;
  OffscreenContext& operator=(OffscreenContext&&) noexcept;
  OffscreenContext(const OffscreenContext&) = delete;
  OffscreenContext& operator=(const OffscreenContext&) = delete;

  int width() const;
  int height() const;
  PixelFormat format() const;

  /// Binds this context and its buffer on the calling thread (cheap when already current).
  void makeCurrent();

  /// Fills the whole buffer with one colour (exact on a float buffer, any value).
  void clear(const std::array<float, 4>& rgba);

  /// Draws flat triangles in window coordinates with colours interpolated linearly across each
  /// (Gouraud shading), no depth test, no blending, no culling: later triangles overwrite.
  /// xy: 2 floats per vertex; rgba: 4 floats per vertex; 3 vertices per triangle.
  /// invalid_argument if the sizes do not match. A pixel is covered when its centre is inside a
  /// triangle; shared edges are covered exactly once (GL's rasterisation rules).
  void drawTriangles(const Window2D& window, std::span<const float> xy, std::span<const float> rgba);

  /// Waits until all drawing is done; the pixels below are valid after it.
  void finish();

  /// The colour buffer, 4 * width * height values. logic_error on a buffer of the other format.
  std::span<const float> floatPixels() const;
  std::span<const std::uint8_t> bytePixels() const;

  /// Largest width and height OSMesa accepts (llvmpipe's largest 2D texture).
  static int maxSize();

  /// GL contexts this process has created so far (any thread): what a peer with nothing to
  /// observe must leave at 0 (its summary reports it).
  static std::uint64_t contextsCreated() { return contextsCreated_.load(); }

 private:
  static std::atomic<std::uint64_t> contextsCreated_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace membrane::render
