#pragma once
// The tetrahedron's grid centrally projected onto the unit sphere: the starting point of the
// domain parameterisation and the reference surface of the physics tests.

#include <array>

#include "membrane/geometry/grid_field.hpp"

namespace membrane::geometry {

/// Positions of the regular tetrahedron's vertices, in the order of
/// TetraGrid::tetrahedronVertices(): (N,N), (0,N), (N,0), (0,0). Unit length; faces are
/// counter-clockwise seen from outside.
std::array<std::array<double, 3>, 4> tetrahedronCorners();

/// Every grid node at its place on the flat tetrahedron (barycentric on its face).
GridField tetrahedronPositions(int level);
/// The same, centrally projected onto the unit sphere. Duplicates equal bit for bit.
GridField spherePositions(int level);
/// The unit sphere built as the paper's peers refine it: central projection at baseLevel, then
/// butterfly subdivision (Zorin's corner rule) with every node projected back onto the sphere
/// after each level, up to level. Its triangles are more even than the central projection's
/// (the largest frequency of the membrane on it is lower). invalid_argument unless
/// 1 <= baseLevel <= level <= kMaxLevel.
GridField subdividedSpherePositions(int level, int baseLevel = 2);

}  // namespace membrane::geometry
