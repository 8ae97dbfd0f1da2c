#pragma once
// Surfaces the physics tests share.
#include "membrane/geometry/butterfly.hpp"
#include "membrane/geometry/sphere.hpp"

namespace membrane::physics::test_surfaces {

/// Not a sphere, so no symmetry hides a wrong weight and no eigenvalue is degenerate by
/// symmetry: the level-3 sphere stretched, then subdivided to `level` (>= 3).
inline geometry::GridField lumpySurface(int level) {
  geometry::GridField coarse = geometry::spherePositions(3);
  for (std::size_t i = 0; i < coarse.values().size(); i += 3) {
    coarse.values()[i] *= 1.6;
    coarse.values()[i + 1] *= 0.7;
    coarse.values()[i + 2] *= 1.0 + 0.2 * coarse.values()[i];
  }
  return geometry::subdivideTo(coarse, level);
}

}  // namespace membrane::physics::test_surfaces
