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
//
// Those are close to conformal or barycentric maps: a limb still gets a tiny cap of the
// sphere, and a long thin one may be squeezed below double precision. Where the map they give
// stretches more than `stretchedShare` of the surface by more than `stretchAbove`, or where
// they fail, the coarse-to-fine stretch-minimizing map (stretch_map.cpp, after Praun and
// Hoppe 2003) is made and the better of the two kept; SphereMap::path says which ran.

#include <cstddef>
#include <functional>
#include <optional>
#include <string_view>
#include <vector>

#include "membrane/geometry/surface.hpp"

namespace membrane::remesh {

enum class SphereMapPath { Projection, Relaxation, Tutte, Stretch };
std::string_view toString(SphereMapPath path);  // "projection", "relaxation", "tutte", "stretch"

/// The coarse-to-fine stretch-minimizing map.
struct StretchMapOptions {
  double growth = 1.2;        // every vertex optimized again each time the count grows by this
  int stageSweeps = 2;        // sweeps over every vertex then
  int finalSweeps = 6;        // at the full mesh
  int insertIterations = 10;  // descent steps of a vertex just put back (and again after its ring's)
  // Weight of the inverse stretch (1/G^2 + 1/g^2, against faces far bigger on the sphere than
  // on the surface), which Praun and Hoppe add. Off: on the real meshes and limbs at level 7,
  // 0.1 and 1 each made the Hausdorff distance worse on most (handle excepted).
  double inverseStretch = 0;
  /// Called after each sweep over every vertex with the share of the input's vertices put back
  /// so far (0 .. 1); the refinement is nearly all of the map's time.
  std::function<void(double fraction)> progress;
};

struct SphereMapOptions {
  int maxRelaxationSweeps = 500;  // for the paper's relaxation before falling back
  int reweightings = 20;          // stretch-reducing re-solves of the fallback's Tutte map
  // When the map the paths above gives stretches faces by more than stretchAbove (a limb
  // squeezed into a small cap: hundreds to millions) and they hold more than stretchedShare
  // of the surface's area, the stretch-minimizing map is made too and the one with the better
  // L2 stretch kept. Infinity: never. The share keeps out slivers of the input: the affine map
  // between a sliver on the sphere and one on the surface shears by hundreds where their third
  // corners are not at the same place along them, on an area no grid node sees (2.6e-9 of an
  // uneven blob's; the fast maps of hand(32) and CGAL's retinal stretch 5.6e-5 and 3e-4 of
  // theirs by more than 100, the issue-3 shapes none).
  double stretchAbove = 100;
  double stretchedShare = 1e-6;
  StretchMapOptions stretch;
  /// Called with the share of the work done (0 .. 1): 0 at the start, then the stretch map's
  /// progress where it runs.
  std::function<void(double fraction)> progress;
};

struct SphereMap {
  std::vector<geometry::Vec3> points;  // unit vectors, one per vertex of the input
  SphereMapPath path = SphereMapPath::Projection;
  int sweeps = 0;                     // relaxation sweeps, or the Tutte map's accepted reweightings
  std::size_t foldedTriangles = 0;    // always 0 on return; kept for the report
};

/// mesh must be closed genus 0 (closedGenusZeroFault == nullopt). runtime_error if the Tutte
/// fallback leaves a folded triangle and the stretch-minimizing map fails too (reported rather
/// than hidden).
SphereMap mapToSphere(const geometry::SurfaceMesh& mesh, const SphereMapOptions& options = {});

/// How far a map from the sphere onto a surface is from an isometry (Sander, Snyder, Gortler,
/// Hoppe, "Texture mapping progressive meshes", 2001): per triangle, the singular values
/// G >= g of the Jacobian of the affine map from its parameter triangle to its surface
/// triangle, with the domain scaled to the surface's total area. The parameter triangle is the
/// spherical one laid flat (detail::layFlat) at its spherical area. A limb squeezed into a
/// small patch of the sphere stretches by the ratio of its lengths on the surface and on the
/// sphere.
struct MapStretch {
  double l2Efficiency = 0;  // 1 / L2^2, L2^2 the surface-area-weighted mean of (G^2 + g^2) / 2; 1 for an isometry
  double maxStretch = 0;    // the largest G; +infinity where a parameter triangle is not positive
  double stretchedShare = 0;  // the share of the surface's area on faces with G > shareAbove (or not positive)
  double degree = 0;        // the signed spherical area of the parameter triangles over 4 pi: 1 for a one-to-one map onto the sphere
};
/// parameter: one direction per vertex of mesh (normalized here).
MapStretch measureStretch(const geometry::SurfaceMesh& mesh, const std::vector<geometry::Vec3>& parameter, double shareAbove = 100);

/// The coarse-to-fine stretch-minimizing map: one point per vertex of mesh (closed genus 0),
/// every triangle positive and degree 1; nullopt when the mesh could not be simplified to a
/// tetrahedron or a vertex found no place (the caller falls back).
std::optional<std::vector<geometry::Vec3>> stretchMinimizingMap(const geometry::SurfaceMesh& mesh, const StretchMapOptions& options = {});

namespace detail {

/// A triangle of the parameter sphere laid flat, as the stretch sees it: the flat triangle
/// whose sides are the spherical triangle's arcs, (0, 0), (x1, 0), (x2, y2) with y2 > 0, at
/// `area`, the spherical triangle's area (the stretch scales it to that).
///
/// IMPORTANT: not the flat triangle through the three points. Where the three lie near one
/// great circle, the spherical triangle is a thin band, but the chord triangle's plane passes
/// near the centre and the chord triangle is fat: CGAL's handle had faces with chord area 8,000
/// times their spherical area, and a stretch measured on chords missed them (level-7 Hausdorff
/// 0.019 of the diagonal; 0.005 with arcs). Arcs nearly meet the triangle inequality there, so
/// the band stays a sliver; small triangles come out as their chord triangles to second order.
/// (Projecting the corners onto the plane tangent at their centroid also keeps bands thin, but
/// is undefined for the coarse levels' big faces, where a corner lies 90 degrees away.)
struct FlatTriangle {
  double x1 = 0, x2 = 0, y2 = 0;
  double area = 0;
};

/// Corners: unit vectors. nullopt where the spherical triangle is not positive (or not finite)
/// or is degenerate.
std::optional<FlatTriangle> layFlat(const geometry::Vec3& p0, const geometry::Vec3& p1, const geometry::Vec3& p2);
/// The same with the arc from p1 to p2 given (arcBetween(p1, p2)): a vertex moving against a
/// fixed ring keeps it.
std::optional<FlatTriangle> layFlat(const geometry::Vec3& p0, const geometry::Vec3& p1, const geometry::Vec3& p2, double arc12);

/// The great-circle distance between unit vectors, to rounding.
double arcBetween(const geometry::Vec3& a, const geometry::Vec3& b);

}  // namespace detail

/// Spherical triangles whose orientation det(a, b, c) is not positive.
std::size_t countFolded(const std::vector<protocol::Triangle>& triangles, const std::vector<geometry::Vec3>& onSphere);

}  // namespace membrane::remesh
