#pragma once
// Mesh to sphere (DESIGN.md, "Geometry pipeline"): a one-to-one map of a closed genus-0
// triangle mesh onto the unit sphere, the parameter domain the grid is looked up in.
//
// First the paper's way: centre at the area-weighted centroid, project centrally, then relax
// (each vertex to the mean of its neighbours, reprojected) until no spherical triangle is
// folded. Where that cannot untangle a shape (strongly non-star shapes), the fallback always
// gives a one-to-one map of a genus-0 input: cut out the triangle nearest the centroid, map
// the remaining disc to the plane with Tutte's barycentric embedding (convex boundary,
// positive weights: no foldover, by Tutte/Floater), lift it with inverse stereographic
// projection, and re-solve with weights divided by each vertex's area stretch (Yoshizawa,
// Belyaev, Seidel 2004) so that long parts are not squeezed into tiny caps.

#include <cstddef>
#include <string_view>
#include <vector>

#include "membrane/geometry/surface.hpp"

namespace membrane::remesh {

enum class SphereMapPath { Projection, Relaxation, Tutte };
std::string_view toString(SphereMapPath path);  // "projection", "relaxation", "tutte"

struct SphereMapOptions {
  int maxRelaxationSweeps = 500;  // for the paper's relaxation before falling back
  int reweightings = 20;          // stretch-reducing re-solves of the fallback's Tutte map
};

struct SphereMap {
  std::vector<geometry::Vec3> points;  // unit vectors, one per vertex of the input
  SphereMapPath path = SphereMapPath::Projection;
  int sweeps = 0;                     // relaxation sweeps, or the Tutte map's accepted reweightings
  std::size_t foldedTriangles = 0;    // always 0 on return; kept for the report
};

/// mesh must be closed genus 0 (closedGenusZeroFault == nullopt). runtime_error if even the
/// fallback leaves a folded triangle (a bug, reported rather than hidden).
SphereMap mapToSphere(const geometry::SurfaceMesh& mesh, const SphereMapOptions& options = {});

/// How far a map from a parameter domain onto a surface is from an isometry (Sander, Snyder,
/// Gortler, Hoppe, "Texture mapping progressive meshes", 2001): per triangle, the singular
/// values G >= g of the Jacobian of the affine map from its parameter triangle (the flat one
/// through its parameter points) to its surface triangle, with the domain scaled to the
/// surface's total area. A limb squeezed into a small patch of the sphere stretches by the
/// ratio of its lengths on the surface and on the sphere.
struct MapStretch {
  double l2Efficiency = 0;  // 1 / L2^2, L2^2 the surface-area-weighted mean of (G^2 + g^2) / 2; 1 for an isometry
  double maxStretch = 0;    // the largest G; +infinity where a parameter triangle has no area
  double degree = 0;        // the signed spherical area of the parameter triangles over 4 pi: 1 for a one-to-one map onto the sphere
};
/// parameter: one point per vertex of mesh (on the unit sphere for the degree to mean anything).
MapStretch measureStretch(const geometry::SurfaceMesh& mesh, const std::vector<geometry::Vec3>& parameter);

/// Spherical triangles whose orientation det(a, b, c) is not positive.
std::size_t countFolded(const std::vector<protocol::Triangle>& triangles, const std::vector<geometry::Vec3>& onSphere);

}  // namespace membrane::remesh
