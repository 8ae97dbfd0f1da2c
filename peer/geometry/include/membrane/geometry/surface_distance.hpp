#pragma once
// Distances between two triangle surfaces, sampled on both: the error figures of every
// re-meshing report (symmetric Hausdorff and RMS, relative to the bounding-box diagonal).

#include <cstddef>
#include <cstdint>

#include "membrane/geometry/surface.hpp"

namespace membrane::geometry {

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
SurfaceDistance surfaceDistance(const SurfaceMesh& a, const SurfaceMesh& b, std::size_t samplesPerSide = 100000,
                                std::uint32_t seed = 1);

}  // namespace membrane::geometry
