#pragma once
// The paper's lookup (issue 3, section 4 (b)): the parameterised input mesh is rasterised in
// the (theta, phi) chart of the sphere, each triangle drawn with its 3D positions as float
// vertex colours, so that GL's linear (Gouraud) interpolation in the chart stands for the
// barycentric interpolation; every grid node then reads the buffer at its own (theta, phi),
// bilinearly. Same contract as remesh::lookupExact (remesh::LookupFunction).
//
// Chart: phi = atan2(y, x) in [-pi, pi] across the columns, theta = acos(z) in [0, pi] up the
// rows; pixel (i, j) holds the point at its centre, phi = -pi + (i + 1/2) dphi,
// theta = (j + 1/2) dtheta. The chart is wrong in two places, handled so:
// - the seam phi = +-pi: each triangle's phi are unwrapped relative to its first vertex, and a
//   triangle reaching past +-pi is drawn again shifted by -+2pi; sampling wraps around in phi;
// - the poles: a pole is a whole line of the chart (theta = 0 or pi), so a triangle around it
//   has no image as three points, and near it the chart is far from linear. There are two
//   charts, the second of the rotated point (y, z, x), whose poles (+-x) lie on the first's
//   equator and whose equator holds the first's poles; each node reads the chart where it is
//   farther from the poles (the first when |z| <= |x|, so always at least 45 degrees away).
//   A triangle around a chart's pole is drawn there as a fan from the pole line, one quad per
//   edge, with the pole's value from its barycentric coordinates in the triangle, so the
//   chart is covered up to its poles (coarse inputs, whose triangles reach past 45 degrees,
//   need that). An edge passing within 1e-6 rad of a pole bounds no quad; a node whose pixels
//   are not all covered in its chart then reads the other one (RasterLookupStats::fallbacks).
// - long triangles: the chart is linear only over small ones, so every edge over 0.1 rad (a
//   stretch-minimizing map lays some faces as long slivers) is cut at its midpoint on the
//   sphere, and its triangles with it (in two, three or four), again until none is; the cut
//   depends on the edge alone, so neighbours agree and the chart has no cracks. Each new
//   corner takes the value where the ray through it meets the input's flat triangle (the
//   exact lookup's interpolation).
// Error: the interpolation is linear in the chart, not barycentric in the triangle's plane,
// which differs by O(h^2) for triangles of size h away from the poles; sampling adds
// O(h * pixel) where the bilinear stencil straddles an edge (bilinear reproduces linear inside
// a triangle). Colours are float32 relative to the input's bounding-box centre (OSMesa's float
// buffer is unclamped float32 once vertex clamping is off): about 1e-7 of the box size.

#include <array>
#include <cstddef>
#include <memory>
#include <vector>

#include "membrane/geometry/grid_field.hpp"
#include "membrane/geometry/surface.hpp"
#include "membrane/remesh/sphere_lookup.hpp"

namespace membrane::render {

class OffscreenContext;

struct RasterLookupOptions {
  int width = 2048;   // pixels along phi, over [-pi, pi]
  int height = 1024;  // pixels along theta, over [0, pi]: square pixels at width = 2 * height
};

/// What the last lookup of a RasterLookup did, for reports and tests.
struct RasterLookupStats {
  int passes = 0;                                 // charts drawn: 2, or 3 when chart 1 left nodes uncovered
  std::array<std::size_t, 2> nodesFromChart{};    // distinct grid nodes read from each chart
  std::size_t fallbacks = 0;         // nodes not fully covered in their preferred chart
  std::size_t partiallyCovered = 0;  // nodes fully covered in neither: read from the covered pixels only
  std::size_t poleFans = 0;          // triangles drawn as fans around a chart's pole (both charts)
  std::size_t leftOut = 0;           // triangles left out of a chart (a degenerate phi span)
  std::size_t tessellated = 0;       // triangles (and pieces) cut because an edge is over 0.1 rad (both charts)
};

/// input: the mesh with its 3D positions; onSphere: its vertices on the sphere (directions;
/// normalised here); gridOnSphere: the grid nodes on the sphere (3 components). Returns the 3D
/// position of every grid node, duplicates in sync. invalid_argument for mismatched sizes, a
/// bad triangle index, non-finite or zero input, a raster under 4 x 2 pixels; runtime_error if
/// OSMesa fails or a node is covered in neither chart (a mesh with holes on the sphere).
geometry::GridField lookupRaster(const geometry::SurfaceMesh& input, const std::vector<geometry::Vec3>& onSphere,
                                 const geometry::GridField& gridOnSphere, const RasterLookupOptions& options);
/// The same with the default raster (2048 x 1024).
geometry::GridField lookupRaster(const geometry::SurfaceMesh& input, const std::vector<geometry::Vec3>& onSphere,
                                 const geometry::GridField& gridOnSphere);

/// The stateful form: keeps its float context between lookups. Creating the context (ours and
/// llvmpipe's float buffers, 16 bytes per pixel each) costs more than a lookup itself: at
/// 2048 x 1024 about 0.2 s, against under 0.1 s for a 4K-face input.
/// IMPORTANT: use one object from one thread at a time (its GL context).
class RasterLookup {
 public:
  explicit RasterLookup(RasterLookupOptions options = {});
  ~RasterLookup();
  RasterLookup(RasterLookup&&) noexcept;
  RasterLookup& operator=(RasterLookup&&) noexcept;

  const RasterLookupOptions& options() const { return options_; }
  const RasterLookupStats& stats() const { return stats_; }
  geometry::GridField operator()(const geometry::SurfaceMesh& input, const std::vector<geometry::Vec3>& onSphere,
                                 const geometry::GridField& gridOnSphere);

 private:
  RasterLookupOptions options_;
  RasterLookupStats stats_;
  std::unique_ptr<OffscreenContext> context_;  // made at the first lookup
};

/// lookupRaster as a remesh::LookupFunction (the name alone is overloaded, so it does not
/// convert to std::function by itself). Copies of the function share one RasterLookup, so one
/// context: call them from one thread at a time.
remesh::LookupFunction rasterLookupFunction(RasterLookupOptions options = {});

}  // namespace membrane::render
