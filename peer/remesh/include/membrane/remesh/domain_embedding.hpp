#pragma once
// Domain to sphere (DESIGN.md, "Geometry pipeline"; the paper's section 3): the tetrahedral
// grid placed on the unit sphere by a spring embedder. Central projection, scale-down, then
// springs on the grid's edges pull nodes together while a radial force
// f = k_r (1 - |x|) x / |x| pushes them back onto the sphere; each spring's stiffness is
// updated until the spherical triangles' areas match their targets. `fidelity` sets the
// trade-off of the paper: 0 makes every triangle's area equal, 1 makes each triangle's area
// follow the input's area density on the sphere (more grid where the input has more surface
// per solid angle), values between blend the two.

#include <functional>

#include "membrane/geometry/grid_field.hpp"
#include "membrane/geometry/surface.hpp"

namespace membrane::remesh {

struct DomainEmbeddingOptions {
  double fidelity = 0.0;      // 0 .. 1
  int maxIterations = 400;    // outer stiffness updates x inner relaxation
  double tolerance = 1e-3;    // stop when the largest relative area error falls below it
  // The springs work at min(level, 4): a few hundred sweeps reach every scale of that grid;
  // finer levels are its butterfly subdivision put back on the sphere.
};

struct DomainEmbeddingReport {
  int iterations = 0;
  double areaUniformity = 0;  // standard deviation / mean of the triangles' spherical areas
  double targetError = 0;     // largest |area / target - 1| at the spring level, at the end
  double targetRms = 0;       // root mean square of area / target - 1 there
  std::size_t foldedTriangles = 0;
};

/// density(p): the input's area per unit solid angle around unit vector p (only called when
/// fidelity > 0; may be empty otherwise). Positions are unit vectors, duplicates in sync.
geometry::GridField embedDomain(int level, const DomainEmbeddingOptions& options,
                      const std::function<double(const geometry::Vec3&)>& density = {}, DomainEmbeddingReport* report = nullptr);

}  // namespace membrane::remesh
