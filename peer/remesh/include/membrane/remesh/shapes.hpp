#pragma once
// Procedural closed genus-0 surfaces: the inputs of the re-meshing tests and benchmarks, and
// shapes a user can try without a file. Every shape is a closed, consistently oriented
// (outward) triangle mesh.

#include <cstdint>
#include <functional>

#include "membrane/geometry/surface.hpp"

namespace membrane::remesh {

/// An ellipsoid with semi-axes (a, b, c), as a UV-free geodesic sphere subdivided `level`
/// times (20 * 4^level faces) and scaled.
geometry::SurfaceMesh ellipsoid(double a, double b, double c, int level);
/// A star-shaped blob: the geodesic sphere with radius 1 + depth * (smooth bumps), deep
/// concavities for depth near 0.5.
geometry::SurfaceMesh starBlob(double depth, int level, std::uint32_t seed = 1);
/// A shape that is not star-shaped about any point: a tube bent into a "C" (three quarters
/// of a torus) with round caps. `segments` around the bend, `sides` around the tube.
geometry::SurfaceMesh bentTube(int segments, int sides);
/// A limb the sphere map squeezes: two unit balls joined by a bar of radius `barRadius` and
/// length `barLength` between them, a surface of revolution about z (the bar's joins smoothed
/// by an 8-norm of the two profiles). `rings` latitude steps, spaced evenly along the profile's
/// arc length, `sides` around.
geometry::SurfaceMesh dumbbell(double barLength, double barRadius, int rings, int sides);
/// The surface {f = 0} of a function negative inside, by marching tetrahedra on `cells` cubes
/// per axis over the box [low, high] (each cube cut into the six Kuhn tetrahedra, so the cuts
/// of neighbouring cubes agree): a closed, outward mesh whose vertices lie on the grid's edges,
/// one per edge the surface crosses. Grid values within 1e-3 of a cell of zero are moved off
/// it, so no vertex lands on a grid point and no triangle is degenerate. f must be negative
/// nowhere on the box's boundary; invalid_argument if it is, or for fewer than 4 cells.
geometry::SurfaceMesh implicitSurface(const std::function<double(const geometry::Vec3&)>& f, const geometry::Vec3& low,
                                      const geometry::Vec3& high, int cells);
/// Limbs that sphere maps squeeze, as implicit surfaces (smooth unions of capsules, marched on
/// `cells` per axis): a central ball of radius 0.5 with `arms` arms of radius 0.12 reaching
/// 2 from the centre, along the cube's diagonals for 8 (spread evenly otherwise, 1..12)...
geometry::SurfaceMesh armedStar(int arms, int cells);
/// ... and a hand: an ellipsoidal palm (0.9 x 1 x 0.3) with four fingers of radius 0.1 to 0.12
/// and a thumb, each 1 to 1.5 long, apart from each other.
geometry::SurfaceMesh hand(int cells);
/// Moves each vertex by up to `amount` of its shortest edge along its surface at random and
/// splits a random share of triangles, so triangle sizes vary by orders of magnitude.
geometry::SurfaceMesh uneven(const geometry::SurfaceMesh& mesh, double amount, std::uint32_t seed = 1);

}  // namespace membrane::remesh
