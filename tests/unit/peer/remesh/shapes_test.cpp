// Procedural shapes: closed, genus 0, outward, and the property each one is there to have.
#include "membrane/remesh/shapes.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <set>
#include <stdexcept>
#include <utility>
#include <vector>

#include "membrane/remesh/import.hpp"

namespace membrane::remesh {

using namespace geometry;

namespace {

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }

double volumeOf(const SurfaceMesh& m) {
  double v = 0;
  for (const auto& t : m.triangles) v += dot(m.vertices[t[0]], cross(m.vertices[t[1]], m.vertices[t[2]]));
  return v / 6;
}
Vec3 areaVector(const SurfaceMesh& m, const protocol::Triangle& t) {
  return cross(sub(m.vertices[t[1]], m.vertices[t[0]]), sub(m.vertices[t[2]], m.vertices[t[0]]));
}
double areaOf(const SurfaceMesh& m, const protocol::Triangle& t) { return norm(areaVector(m, t)) / 2; }

// V - E + F, counted here independently of the validation.
long long eulerCharacteristic(const SurfaceMesh& m) {
  std::set<std::pair<unsigned, unsigned>> edges;
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k) edges.insert(std::minmax(t[std::size_t(k)], t[std::size_t((k + 1) % 3)]));
  return (long long)m.vertices.size() - (long long)edges.size() + (long long)m.triangles.size();
}

void expectClosedOutwardGenusZero(const SurfaceMesh& m) {
  EXPECT_EQ(closedGenusZeroFault(m), std::nullopt);
  EXPECT_GT(volumeOf(m), 0);
  EXPECT_EQ(eulerCharacteristic(m), 2);
}

Vec3 areaCentroid(const SurfaceMesh& m) {
  Vec3 sum{0, 0, 0};
  double total = 0;
  for (const auto& t : m.triangles) {
    const double a = areaOf(m, t);
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < 3; ++j) sum[std::size_t(j)] += a * m.vertices[t[std::size_t(k)]][std::size_t(j)] / 3;
    total += a;
  }
  return {sum[0] / total, sum[1] / total, sum[2] / total};
}

// How often the ray origin + s direction (s > 0) crosses the surface (Moeller-Trumbore).
int crossings(const SurfaceMesh& m, const Vec3& origin, const Vec3& direction) {
  int count = 0;
  for (const auto& t : m.triangles) {
    const Vec3 e1 = sub(m.vertices[t[1]], m.vertices[t[0]]);
    const Vec3 e2 = sub(m.vertices[t[2]], m.vertices[t[0]]);
    const Vec3 p = cross(direction, e2);
    const double det = dot(e1, p);
    if (std::abs(det) < 1e-14) continue;
    const Vec3 s = sub(origin, m.vertices[t[0]]);
    const double u = dot(s, p) / det;
    if (u < 0 || u > 1) continue;
    const Vec3 q = cross(s, e1);
    const double v = dot(direction, q) / det;
    if (v < 0 || u + v > 1) continue;
    if (dot(e2, q) / det > 1e-12) ++count;
  }
  return count;
}

TEST(Shapes, EllipsoidHasTheGeodesicCounts) {
  for (int level = 0; level <= 5; ++level) {
    SCOPED_TRACE(level);
    const SurfaceMesh m = ellipsoid(3, 2, 1, level);
    const std::size_t n = std::size_t(1) << (2 * level);  // 4^level
    EXPECT_EQ(m.triangles.size(), 20 * n);
    EXPECT_EQ(m.vertices.size(), 10 * n + 2);
    expectClosedOutwardGenusZero(m);
  }
}

TEST(Shapes, EllipsoidVerticesLieOnTheEllipsoid) {
  const std::vector<Vec3> axes{{1, 1, 1}, {10, 1, 1}, {2, 3, 0.5}, {1, 1, 0.1}};
  for (const Vec3& abc : axes) {
    SCOPED_TRACE(testing::Message() << abc[0] << ":" << abc[1] << ":" << abc[2]);
    const SurfaceMesh m = ellipsoid(abc[0], abc[1], abc[2], 4);
    for (const Vec3& p : m.vertices) {
      const double x = p[0] / abc[0], y = p[1] / abc[1], z = p[2] / abc[2];
      ASSERT_NEAR(x * x + y * y + z * z, 1.0, 1e-12);
    }
    expectClosedOutwardGenusZero(m);
    // Inscribed polyhedron: a little less than the ellipsoid's volume.
    const double exact = 4.0 / 3.0 * std::numbers::pi * abc[0] * abc[1] * abc[2];
    EXPECT_LT(volumeOf(m), exact);
    EXPECT_GT(volumeOf(m), 0.99 * exact);
  }
}

TEST(Shapes, EllipsoidFacesPointOutward) {
  const SurfaceMesh m = ellipsoid(1, 1, 1, 3);
  for (const auto& t : m.triangles) EXPECT_GT(dot(areaVector(m, t), m.vertices[t[0]]), 0);
}

TEST(Shapes, StarBlobIsClosedAndStarShapedWithDeepConcavities) {
  for (const double depth : {0.0, 0.2, 0.5, 0.9}) {
    for (const int level : {1, 3, 5}) {
      for (const std::uint32_t seed : {1u, 7u, 12345u}) {
        SCOPED_TRACE(testing::Message() << "depth " << depth << " level " << level << " seed " << seed);
        const SurfaceMesh m = starBlob(depth, level, seed);
        EXPECT_EQ(m.triangles.size(), 20u << (2 * level));
        expectClosedOutwardGenusZero(m);
        // Star-shaped about the origin: every triangle faces away from it, so each ray from
        // the origin leaves through exactly one triangle.
        for (const auto& t : m.triangles) ASSERT_GT(dot(m.vertices[t[0]], cross(m.vertices[t[1]], m.vertices[t[2]])), 0);
        double lo = std::numeric_limits<double>::infinity(), hi = 0;
        for (const Vec3& p : m.vertices) {
          lo = std::min(lo, norm(p));
          hi = std::max(hi, norm(p));
        }
        EXPECT_GE(lo, 1 - 1.05 * depth - 1e-12);
        EXPECT_LE(hi, 1 + 1.05 * depth + 1e-12);
        if (level == 5) {  // fine enough to see the extremes of the bumps
          EXPECT_LT(lo, 1 - 0.9 * depth + 1e-12);
          EXPECT_GT(hi, 1 + 0.9 * depth - 1e-12);
        }
      }
    }
  }
  for (const auto& ray : std::vector<Vec3>{{1, 0.1, 0.2}, {-0.3, 1, 0.05}, {0.1, -0.2, -1}}) {
    EXPECT_EQ(crossings(starBlob(0.5, 4), {0, 0, 0}, ray), 1);
  }
}

TEST(Shapes, StarBlobIsReproducibleAndSeedsDiffer) {
  const SurfaceMesh a = starBlob(0.5, 3, 42), b = starBlob(0.5, 3, 42), c = starBlob(0.5, 3, 43);
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_NE(a.vertices, c.vertices);
  EXPECT_EQ(a.triangles, c.triangles);
  // Depth 0 is the unit geodesic sphere.
  EXPECT_EQ(starBlob(0, 3, 42).vertices, ellipsoid(1, 1, 1, 3).vertices);
}

TEST(Shapes, BentTubeIsAClosedGenusZeroSurface) {
  for (const auto& [segments, sides] : std::vector<std::pair<int, int>>{{3, 3}, {24, 8}, {48, 16}, {96, 24}}) {
    SCOPED_TRACE(testing::Message() << segments << " x " << sides);
    const SurfaceMesh m = bentTube(segments, sides);
    expectClosedOutwardGenusZero(m);
    for (const auto& t : m.triangles) ASSERT_GT(areaOf(m, t), 0);
    if (segments >= 48) {
      // A tube of radius 0.25 along 3/4 of the unit circle, plus two half balls.
      const double r = 0.25;
      const double exact = std::numbers::pi * r * r * 1.5 * std::numbers::pi + 4.0 / 3.0 * std::numbers::pi * r * r * r;
      EXPECT_NEAR(volumeOf(m), exact, 0.05 * exact);
    }
  }
}

// Two unit balls and a bar of radius 0.15 and length 6 between them: the volume of the balls
// and the bar (the 8-norm join adds little), and the bar's thickness at the middle.
TEST(Shapes, DumbbellIsAClosedGenusZeroSurfaceWithAThinBar) {
  for (const auto& [rings, sides] : std::vector<std::pair<int, int>>{{4, 3}, {80, 12}, {600, 48}}) {
    SCOPED_TRACE(testing::Message() << rings << " x " << sides);
    const SurfaceMesh m = dumbbell(6, 0.15, rings, sides);
    expectClosedOutwardGenusZero(m);
    for (const auto& t : m.triangles) ASSERT_GT(areaOf(m, t), 0);
    if (rings >= 600) {
      const double exact = 2 * 4.0 / 3.0 * std::numbers::pi + std::numbers::pi * 0.15 * 0.15 * 6;
      EXPECT_NEAR(volumeOf(m), exact, 0.02 * exact);
      double thinnest = 1;
      for (const Vec3& p : m.vertices)
        if (std::abs(p[2]) < 1) thinnest = std::min(thinnest, std::hypot(p[0], p[1]));
      EXPECT_NEAR(thinnest, 0.15, 1e-12);  // the vertices lie on the profile's circles
    }
  }
  EXPECT_THROW(dumbbell(6, 1.5, 80, 12), std::invalid_argument);
  EXPECT_THROW(dumbbell(6, 0.15, 3, 12), std::invalid_argument);
}

// Marching tetrahedra on a ball: closed and outward, its vertices on the sphere to the
// interpolation's accuracy, its volume within a percent; a surface that leaves the box is refused.
TEST(Shapes, ImplicitSurfaceOfABall) {
  const auto ball = [](const Vec3& p) { return std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]) - 1; };
  const SurfaceMesh m = implicitSurface(ball, {-1.3, -1.2, -1.25}, {1.2, 1.3, 1.25}, 48);
  expectClosedOutwardGenusZero(m);
  for (const auto& t : m.triangles) ASSERT_GT(areaOf(m, t), 0);
  for (const Vec3& p : m.vertices) ASSERT_NEAR(std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]), 1.0, 2e-3);
  EXPECT_NEAR(volumeOf(m), 4.0 / 3.0 * std::numbers::pi, 0.01 * 4.0 / 3.0 * std::numbers::pi);
  EXPECT_THROW(implicitSurface(ball, {-0.5, -2, -2}, {2, 2, 2}, 16), std::invalid_argument);
  EXPECT_THROW(implicitSurface(ball, {-2, -2, -2}, {2, 2, 2}, 3), std::invalid_argument);
}

// The limbs: closed genus-0 surfaces reaching as far as their arms and fingers do.
TEST(Shapes, ArmedStarAndHandAreClosedGenusZeroSurfacesWithLimbs) {
  const SurfaceMesh star = armedStar(8, 48);
  expectClosedOutwardGenusZero(star);
  double reach = 0;
  for (const Vec3& p : star.vertices) reach = std::max(reach, std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]));
  EXPECT_NEAR(reach, 2.12, 0.1);  // an arm's tip: 2 from the centre plus its radius, to a cell
  const SurfaceMesh h = hand(48);
  expectClosedOutwardGenusZero(h);
  double top = -1e9, right = -1e9;
  for (const Vec3& p : h.vertices) {
    top = std::max(top, p[1]);
    right = std::max(right, p[0]);
  }
  EXPECT_NEAR(top, 2.57, 0.1);    // the middle finger's tip
  EXPECT_NEAR(right, 1.82, 0.1);  // the thumb's
  EXPECT_THROW(armedStar(0, 48), std::invalid_argument);
}

TEST(Shapes, BentTubeIsNotStarShapedAboutItsCentroid) {
  const SurfaceMesh m = bentTube(48, 16);
  const Vec3 c = areaCentroid(m);
  // A ray from the centroid that crosses the surface more than once (into the tube and out).
  int most = 0;
  for (const Vec3& direction : std::vector<Vec3>{{-1, 0.013, 0.021}, {0.02, 1, 0.011}, {0.017, -1, 0.023}, {1, 0.019, 0.01}}) {
    most = std::max(most, crossings(m, c, direction));
  }
  EXPECT_GE(most, 2);
  // And a triangle whose outward normal points at the centroid.
  bool facesCentroid = false;
  for (const auto& t : m.triangles) facesCentroid = facesCentroid || dot(areaVector(m, t), sub(c, m.vertices[t[0]])) > 0;
  EXPECT_TRUE(facesCentroid);
}

TEST(Shapes, UnevenStaysClosedAndMakesSizesVary) {
  const std::vector<SurfaceMesh> bases{ellipsoid(1, 1, 1, 3), ellipsoid(10, 1, 1, 3), starBlob(0.5, 3), bentTube(32, 12)};
  for (std::size_t i = 0; i < bases.size(); ++i) {
    for (const double amount : {0.0, 0.3, 0.6}) {
      SCOPED_TRACE(testing::Message() << "base " << i << " amount " << amount);
      const SurfaceMesh m = uneven(bases[i], amount, 3);
      expectClosedOutwardGenusZero(m);
      EXPECT_GT(m.triangles.size(), 3 * bases[i].triangles.size());
      double smallest = std::numeric_limits<double>::infinity(), largest = 0;
      for (const auto& t : m.triangles) {
        smallest = std::min(smallest, areaOf(m, t));
        largest = std::max(largest, areaOf(m, t));
      }
      EXPECT_GT(smallest, 0);
      EXPECT_GT(largest / smallest, 100);
      SurfaceMesh copy = m;
      EXPECT_EQ(removeDegenerateTriangles(copy), 0u);
    }
  }
}

TEST(Shapes, UnevenJittersAlongTheSurface) {
  const SurfaceMesh base = ellipsoid(1, 1, 1, 4);
  const SurfaceMesh m = uneven(base, 0.4, 5);
  std::size_t moved = 0;
  for (std::size_t v = 0; v < base.vertices.size(); ++v) {
    const Vec3 d = sub(m.vertices[v], base.vertices[v]);
    moved += norm(d) > 0;
    // Tangential: the radius changes far less than the vertex moves (a radial move of s
    // would change it by s).
    EXPECT_LE(std::abs(norm(m.vertices[v]) - 1.0), 0.1 * norm(d) + 1e-12);
  }
  EXPECT_GT(moved, base.vertices.size() / 2);
}

TEST(Shapes, UnevenIsReproducible) {
  const SurfaceMesh base = starBlob(0.3, 3);
  const SurfaceMesh a = uneven(base, 0.3, 9), b = uneven(base, 0.3, 9), c = uneven(base, 0.3, 10);
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_NE(a.vertices, c.vertices);
}

TEST(Shapes, BadParametersAreRefused) {
  EXPECT_THROW(ellipsoid(0, 1, 1, 2), std::invalid_argument);
  EXPECT_THROW(ellipsoid(1, -1, 1, 2), std::invalid_argument);
  EXPECT_THROW(ellipsoid(1, 1, std::numeric_limits<double>::quiet_NaN(), 2), std::invalid_argument);
  EXPECT_THROW(ellipsoid(1, 1, 1, -1), std::invalid_argument);
  EXPECT_THROW(ellipsoid(1, 1, 1, 11), std::invalid_argument);
  EXPECT_THROW(starBlob(-0.1, 2), std::invalid_argument);
  EXPECT_THROW(starBlob(1.0, 2), std::invalid_argument);
  EXPECT_THROW(bentTube(2, 8), std::invalid_argument);
  EXPECT_THROW(bentTube(8, 2), std::invalid_argument);
  EXPECT_THROW(uneven(ellipsoid(1, 1, 1, 1), -0.1), std::invalid_argument);
  SurfaceMesh open = ellipsoid(1, 1, 1, 1);
  open.triangles.pop_back();
  EXPECT_THROW(uneven(open, 0.3), std::invalid_argument);
}

}  // namespace
}  // namespace membrane::remesh
