#pragma once
// Distances between two triangle surfaces, sampled on both: the error figures of every
// re-meshing report (symmetric Hausdorff and RMS, relative to the bounding-box diagonal).

#include <cstddef>
#include <cstdint>
#include <vector>

#include "membrane/geometry/surface.hpp"

namespace membrane::remesh {

struct SurfaceDistance {
  double hausdorff = 0;      // max over both directions of the largest sample-to-surface distance
  double rms = 0;            // root mean square over the samples of both directions
  double diagonal = 0;       // bounding-box diagonal of `a`, the scale of the relative figures
  double relativeHausdorff() const { return hausdorff / diagonal; }
  double relativeRms() const { return rms / diagonal; }
  std::size_t samples = 0;   // points used, both directions together
};

/// Samples every vertex and `samplesPerSide` area-weighted random points (fixed seed) on each
/// surface and measures their exact distance to the other surface (closest point on a
/// triangle, through a bounding-volume hierarchy). invalid_argument for an empty mesh.
SurfaceDistance surfaceDistance(const geometry::SurfaceMesh& a, const geometry::SurfaceMesh& b, std::size_t samplesPerSide = 100000,
                                std::uint32_t seed = 1);

namespace detail {
// The pieces of surfaceDistance, public so that tests check them on their own.

/// The point of triangle (a, b, c) nearest to p: to rounding on well-shaped triangles, to about
/// 2e-8 of the longest edge on slivers. Degenerate triangles (a repeated corner, collinear
/// corners) are allowed: the answer is then the nearest point of their edges.
geometry::Vec3 closestPointOnTriangle(const geometry::Vec3& p, const geometry::Vec3& a, const geometry::Vec3& b, const geometry::Vec3& c);

/// Euclidean distance from each point to the closest point of `surface`, through the
/// bounding-volume hierarchy that surfaceDistance uses. invalid_argument as surfaceDistance.
std::vector<double> distancesToSurface(const geometry::SurfaceMesh& surface, const std::vector<geometry::Vec3>& points);
}  // namespace detail

}  // namespace membrane::remesh
