#pragma once
// The paper's lookup (issue 3, section 4 (b)): the parameterised input mesh is rasterised in
// the (theta, phi) chart of the sphere, each triangle drawn with its 3D positions as float
// vertex colours, so that GL's linear (Gouraud) interpolation in the chart stands for the
// barycentric interpolation; every grid node then reads the buffer at its own (theta, phi),
// bilinearly. Same contract as geometry::lookupExact (geometry::LookupFunction).
//
// Chart: phi = atan2(y, x) in [-pi, pi] across the columns, theta = acos(z) in [0, pi] up the
// rows; pixel (i, j) holds the point at its centre, phi = -pi + (i + 1/2) dphi,
// theta = (j + 1/2) dtheta. The chart is wrong in two places, handled so:
// - the seam phi = +-pi: each triangle's phi are unwrapped relative to its first vertex, and a
//   triangle reaching past +-pi is drawn again shifted by -+2pi; sampling wraps around in phi;
// - the poles: a triangle containing a pole has no consistent chart image. There are two
//   charts, the second of the rotated point (y, z, x), whose poles (+-x) lie on the first's
//   equator and whose equator holds the first's poles. A triangle containing a chart's pole is
//   left out of that chart, and each node reads the chart where it is farther from the poles
//   (the first when |z| <= |x|, so always at least 45 degrees away). A node whose pixels are
//   not all covered there (a triangle so large that it was left out) reads the other chart.
// Error: the interpolation is linear in the chart, not barycentric on the sphere, which differs
// by O(h^2) for triangles of size h away from the poles; sampling adds O(h * pixel) at
// triangle edges (bilinear reproduces linear inside a triangle). Colours are float32 relative
// to the input's bounding-box centre: about 1e-7 of the box size.

#include <memory>
#include <vector>

#include "membrane/geometry/grid_field.hpp"
#include "membrane/geometry/sphere_lookup.hpp"
#include "membrane/geometry/surface.hpp"

namespace membrane::render {

class OffscreenContext;

struct RasterLookupOptions {
  int width = 2048;   // pixels along phi, over [-pi, pi]
  int height = 1024;  // pixels along theta, over [0, pi]: square pixels at width = 2 * height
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

/// The stateful form: keeps its float context between lookups. Creating the context (the
/// buffers, several times the raster's 16 bytes per pixel) costs more than a lookup itself.
/// IMPORTANT: use one object from one thread at a time (its GL context).
class RasterLookup {
 public:
  explicit RasterLookup(RasterLookupOptions options = {});
  ~RasterLookup();
  RasterLookup(RasterLookup&&) noexcept;
  RasterLookup& operator=(RasterLookup&&) noexcept;

  const RasterLookupOptions& options() const { return options_; }
  geometry::GridField operator()(const geometry::SurfaceMesh& input, const std::vector<geometry::Vec3>& onSphere,
                                 const geometry::GridField& gridOnSphere);

 private:
  RasterLookupOptions options_;
  std::unique_ptr<OffscreenContext> context_;  // made at the first lookup
};

/// lookupRaster as a geometry::LookupFunction (the name alone is overloaded, so it does not
/// convert to std::function by itself). Copies of the function share one RasterLookup, so one
/// context: call them from one thread at a time.
geometry::LookupFunction rasterLookupFunction(RasterLookupOptions options = {});

}  // namespace membrane::render
