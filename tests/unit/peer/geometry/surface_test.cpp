// The closed mesh of a grid surface, its normals and figures.
#include "membrane/geometry/surface.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "membrane/geometry/sphere.hpp"

namespace membrane::geometry {
namespace {

TEST(Surface, MeshHasOneVertexPerDistinctNode) {
  const GridField s = spherePositions(5);
  const SurfaceMesh m = toSurfaceMesh(s, true);
  EXPECT_EQ(m.vertices.size(), s.grid().distinctNodeCount());
  EXPECT_EQ(m.normals.size(), m.vertices.size());
  EXPECT_EQ(m.triangles.size(), s.grid().triangleCount());
  EXPECT_TRUE(toSurfaceMesh(s).normals.empty());
  EXPECT_THROW(toSurfaceMesh(GridField(3, 1)), std::invalid_argument);
}

TEST(Surface, SphereNormalsConvergeToThePosition) {
  // On the unit sphere the exact normal is the position; the area-weighted ring normal of
  // the projected grid approaches it as the level rises.
  double previous = INFINITY;
  for (int level = 3; level <= 8; ++level) {
    const GridField s = spherePositions(level);
    const GridField n = vertexNormals(s);
    EXPECT_EQ(n.maxDuplicateMismatch(), 0.0);
    double worst = 0;
    const auto p = s.values(), v = n.values();
    for (std::size_t i = 0; i < p.size(); i += 3) {
      ASSERT_NEAR(v[i] * v[i] + v[i + 1] * v[i + 1] + v[i + 2] * v[i + 2], 1.0, 1e-14);
      const double len = std::sqrt(p[i] * p[i] + p[i + 1] * p[i + 1] + p[i + 2] * p[i + 2]);
      const double cosine = (v[i] * p[i] + v[i + 1] * p[i + 1] + v[i + 2] * p[i + 2]) / len;
      worst = std::max(worst, std::acos(std::min(1.0, cosine)));
    }
    EXPECT_LT(worst, previous) << "level " << level;
    EXPECT_LT(worst, 0.2);
    previous = worst;
  }
}

TEST(Surface, DegenerateRingIsAnError) {
  GridField flat(2, 3);  // every node at the origin
  EXPECT_THROW(vertexNormals(flat), std::runtime_error);
}

TEST(Surface, CornerFiguresOfTheProjectedSphere) {
  const GridField s = spherePositions(4);
  const CornerFigures f = cornerFigures(s);
  EXPECT_GT(f.shortestEdge, 0);
  EXPECT_LE(f.shortestEdge, f.shortestCornerEdge);
  EXPECT_GT(f.maxCornerEdgeAngle, 0);
  EXPECT_LE(f.maxCornerEdgeAngle, f.maxCornerSpread);
  EXPECT_LT(f.maxCornerSpread, 1.0);
}

}  // namespace
}  // namespace membrane::geometry
