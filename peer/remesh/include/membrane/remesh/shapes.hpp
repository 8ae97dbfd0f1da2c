#pragma once
// Procedural closed genus-0 surfaces: the inputs of the re-meshing tests and benchmarks, and
// shapes a user can try without a file. Every shape is a closed, consistently oriented
// (outward) triangle mesh.

#include <cstdint>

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
/// Moves each vertex by up to `amount` of its shortest edge along its surface at random and
/// splits a random share of triangles, so triangle sizes vary by orders of magnitude.
geometry::SurfaceMesh uneven(const geometry::SurfaceMesh& mesh, double amount, std::uint32_t seed = 1);

}  // namespace membrane::remesh
