#pragma once
// The closed triangle mesh of a grid surface (distinct nodes and the 4N^2 triangles), vertex
// normals, and the measures the tests and benchmarks print about it.

#include <array>
#include <span>
#include <vector>

#include "membrane/geometry/grid_field.hpp"
#include "membrane/geometry/vec3.hpp"

namespace membrane::geometry {

struct SurfaceMesh {
  std::vector<Vec3> vertices;              // one per distinct node, in DistinctId order
  std::vector<protocol::Triangle> triangles;
  std::vector<Vec3> normals;               // per vertex; empty unless asked for
};

/// positions: 3 components. withNormals adds vertexNormals().
SurfaceMesh toSurfaceMesh(const GridField& positions, bool withNormals = false);

/// Area-weighted vertex normals (sum of the cross products around each node's ring),
/// unit length, on every grid node with duplicates in sync. runtime_error if a node's ring
/// has zero area.
GridField vertexNormals(const GridField& positions);

/// Figures of a surface around the tetrahedron's four vertices and over the whole mesh.
struct CornerFigures {
  double maxCornerEdgeAngle = 0;  // largest angle (rad) between the normals of the two faces on a corner edge
  double maxCornerSpread = 0;     // largest angle between any two face normals around a corner
  double shortestCornerEdge = 0;  // shortest edge incident to a corner
  double shortestEdge = 0;        // shortest edge of the whole mesh
};
CornerFigures cornerFigures(const GridField& positions);

/// rest + x along the normals: x holds one displacement per distinct node (a simulation's state),
/// rest and normals are fields of one grid (3 components); duplicates stay in sync.
/// invalid_argument when the sizes do not match.
GridField displacedAlongNormals(const GridField& rest, const GridField& normals, std::span<const double> x);

/// Signed volume enclosed by the surface (positive when the triangles face outward).
double signedVolume(const GridField& positions);

}  // namespace membrane::geometry
