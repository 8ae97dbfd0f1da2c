#pragma once
// peer/remesh: the re-meshing pipeline (DESIGN.md, "Geometry pipeline") and its stages: import
// and validation (import.hpp), mesh to sphere (sphere_map.hpp), domain to sphere
// (domain_embedding.hpp), the exact lookup (sphere_lookup.hpp), the error figures
// (surface_distance.hpp) and procedural inputs (shapes.hpp). Uses peer/geometry (grid fields,
// meshes, the sphere, subdivision); knows nothing of physics, the network or rendering.
//
// This header: a validated closed genus-0 mesh onto the tetrahedral grid at one level: mesh to
// sphere -> domain to sphere -> lookup. Import, writing and the choice of lookup are the
// caller's (the raster lookup lives in peer/render, which remesh does not know).

#include <functional>
#include <string>
#include <string_view>

#include "membrane/geometry/grid_field.hpp"
#include "membrane/geometry/surface.hpp"
#include "membrane/remesh/domain_embedding.hpp"
#include "membrane/remesh/sphere_lookup.hpp"
#include "membrane/remesh/sphere_map.hpp"

namespace membrane::remesh {

struct RemeshOptions {
  int level = 6;
  SphereMapOptions sphere;
  DomainEmbeddingOptions domain;
  LookupFunction lookup = lookupExact;
  /// Called at the start of each stage with its name and the share of the work done so far.
  std::function<void(std::string_view stage, double fraction)> progress;
};

struct RemeshStageSeconds {
  double meshToSphere = 0;
  double domainToSphere = 0;
  double lookup = 0;
};

struct RemeshResult {
  geometry::GridField positions;          // the grid's 3D positions, duplicates in sync
  geometry::GridField gridOnSphere;       // where each grid node sits on the parameter sphere
  SphereMap sphereMap;          // the input's vertices on the sphere, and the path taken
  DomainEmbeddingReport domain;
  RemeshStageSeconds seconds;
};

/// invalid_argument when the input is not a closed genus-0 mesh (closedGenusZeroFault) or the
/// level is out of range.
RemeshResult remesh(const geometry::SurfaceMesh& input, const RemeshOptions& options);

/// Standard deviation over mean of the grid triangles' 3D areas.
double areaUniformity(const geometry::GridField& positions);

/// The length of the grid's shortest edge in 3D: squeezed regions make tiny triangles, and an
/// explicit integrator's stable step shrinks with it.
double shortestEdge(const geometry::GridField& positions);

}  // namespace membrane::remesh
