#pragma once
// SurfaceRenderer: frames of a grid surface for observers (issue 12, section 1). Phong shading
// in GLSL (per-fragment: the normal interpolated across each triangle, one white light at the
// eye's upper left plus ambient), vertex normals recomputed from the surface every frame, each
// owner's tiles tinted in its own colour when the view asks (the paper's Figure 1.1c), hidden
// surfaces removed with a depth buffer, drawn into an OSMesa buffer and encoded as JPEG.
//
// The level drawn is chosen from the view: the coarsest at which a triangle's edge spans at most
// RendererOptions::edgePixels on the screen (butterfly subdivision above the surface's level, up
// to maxLevel; exact restriction below it). bench render measures what that choice costs
// (psnr_db against the surface's own level) and gains (fps).
//
// One GL context serves every view: it grows to the largest view asked for, and each frame
// draws into its lower-left corner (glViewport and a scissored clear), which the JPEG encoder
// reads at the buffer's stride. The context is made on the first render(), never before: a peer
// nobody observes makes none.
//
// IMPORTANT: like OffscreenContext, use one renderer from one thread at a time.

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "membrane/geometry/grid_field.hpp"
#include "membrane/protocol/corner_rule.hpp"
#include "membrane/protocol/frame.hpp"

namespace membrane::render {

/// Where the camera orbits: the rest surface's bounding box's centre and the largest distance of
/// a node from it, fixed for a session so a poke does not move the camera.
struct Bounds {
  std::array<double, 3> centre{0, 0, 0};
  double radius = 1;
  double edgeScale = 2.7;  // mean edge length times 2^level: an edge of level L is about edgeScale / 2^L
};
/// invalid_argument for an empty or non-finite surface.
Bounds boundsOf(const geometry::GridField& positions);

/// The partition overlay: an owner index (0 = nobody, 1.. = one colour each) for every grid node
/// of `level` (the physics level), row-major like a GridField.
struct Tint {
  int level = 1;
  std::span<const std::uint16_t> owner;
};

/// A tint colour for owner k (k >= 1; 0 is the untinted surface colour).
std::array<float, 3> ownerColour(std::uint16_t owner);

/// Phong: the lighting per fragment (the product's). Gouraud: the same lighting per vertex,
/// interpolated (bench render's baseline: what a plain VBO with fixed-function lighting draws).
enum class Shading { Phong, Gouraud };

struct RendererOptions {
  double edgePixels = 12;  // the level drawn: the coarsest whose edges span at most this on screen (bench render: psnr_db)
  int maxLevel = 9;         // never subdivide past this level (the scene's levels.render)
  std::optional<int> fixedLevel;  // draw this level whatever the view (benches, tests)
  protocol::CornerRule corner = protocol::CornerRule::Zorin;  // subdivision above the surface's level
  Shading shading = Shading::Phong;
};

/// What one render() produced.
struct Frame {
  std::vector<std::byte> jpeg;
  int levelDrawn = 0;
  std::uint64_t triangles = 0;
  double drawMs = 0;    // surface preparation (level, normals, upload) and GL drawing
  double encodeMs = 0;  // JPEG
};

/// A point of the surface under a pixel: a face of the level drawn and barycentric weights of its
/// three nodes (TetraGrid's order), what a Poke names.
struct SurfacePoint {
  int level = 1;
  protocol::FaceId face = 0;
  std::array<double, 3> barycentric{};
  double depth = 0;  // distance from the eye, bounding radii
};

class SurfaceRenderer {
 public:
  explicit SurfaceRenderer(Bounds bounds, RendererOptions options = {});
  ~SurfaceRenderer();
  SurfaceRenderer(const SurfaceRenderer&) = delete;
  SurfaceRenderer& operator=(const SurfaceRenderer&) = delete;

  /// The level drawn for a view of a surface at `surfaceLevel`.
  int chooseLevel(const protocol::View& view, int surfaceLevel) const;

  /// Draws positions (the deformed surface, 3 components, any level) as the view says and
  /// encodes it. invalid_argument for a view outside protocol/frame.hpp's limits (nothing
  /// changes) or a tint of a level above the surface's; runtime_error when GL or the encoder fails.
  Frame render(const geometry::GridField& positions, const protocol::View& view, const std::optional<Tint>& tint = {});

  /// The last frame's pixels (what the JPEG encodes): RGBA, bottom row first.
  /// Empty before the first render().
  std::span<const std::uint8_t> lastPixels() const;
  int lastWidth() const { return lastWidth_; }
  int lastHeight() const { return lastHeight_; }
  std::size_t lastStrideBytes() const;

  /// The surface point under pixel (x, y) of a view, x from the left and y from the top, on
  /// positions at the level render() draws for that view (a ray cast against its front faces):
  /// nullopt when the ray misses. invalid_argument for a pixel outside the view or a bad view.
  std::optional<SurfacePoint> pick(const geometry::GridField& positions, const protocol::View& view, double x, double y) const;

  /// Whether a GL context exists (made by the first render()).
  bool hasContext() const;

 private:
  struct Gl;
  Bounds bounds_;
  RendererOptions options_;
  std::unique_ptr<Gl> gl_;
  int lastWidth_ = 0;
  int lastHeight_ = 0;
};

}  // namespace membrane::render
