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

}  // namespace membrane::geometry
