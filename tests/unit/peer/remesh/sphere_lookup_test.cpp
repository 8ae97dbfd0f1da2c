// The exact lookup: point location on the sphere and barycentric interpolation.
#include "membrane/remesh/sphere_lookup.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "membrane/geometry/sphere.hpp"

namespace membrane::remesh {

using namespace geometry;

namespace {

double det3(const Vec3& a, const Vec3& b, const Vec3& c) {
  return a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0]);
}

TEST(SphericalTriangleIndex, FindsTheContainingTriangleOfRandomPoints) {
  const SurfaceMesh mesh = toSurfaceMesh(spherePositions(5));
  const SphericalTriangleIndex index(mesh.vertices, mesh.triangles);
  std::mt19937 rng(11);
  std::normal_distribution<double> g;
  for (int i = 0; i < 20000; ++i) {
    const Vec3 p{g(rng), g(rng), g(rng)};
    const auto hit = index.locate(p);
    ASSERT_TRUE(hit.has_value());
    const auto& t = mesh.triangles[hit->triangle];
    const Vec3 &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
    ASSERT_GE(det3(a, b, p), -1e-15);
    ASSERT_GE(det3(b, c, p), -1e-15);
    ASSERT_GE(det3(c, a, p), -1e-15);
    const auto& w = hit->barycentric;
    ASSERT_NEAR(w[0] + w[1] + w[2], 1.0, 1e-12);
    for (const double x : w) ASSERT_GE(x, -1e-12);
    // The interpolated point lies on the ray through p.
    const Vec3 q{w[0] * a[0] + w[1] * b[0] + w[2] * c[0], w[0] * a[1] + w[1] * b[1] + w[2] * c[1], w[0] * a[2] + w[1] * b[2] + w[2] * c[2]};
    const Vec3 x{q[1] * p[2] - q[2] * p[1], q[2] * p[0] - q[0] * p[2], q[0] * p[1] - q[1] * p[0]};
    ASSERT_NEAR(std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]), 0.0, 1e-12 * std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]));
  }
  EXPECT_FALSE(index.locate({0, 0, 0}).has_value());
  EXPECT_FALSE(index.locate({NAN, 0, 1}).has_value());
}

TEST(LookupExact, InputNodesComeBackAtTheirOwnPositions) {
  // The level-4 grid's nodes are level-6 nodes: each lands on a vertex of the input.
  const SurfaceMesh input = toSurfaceMesh(spherePositions(6));
  const GridField grid = spherePositions(4);
  const GridField out = lookupExact(input, input.vertices, grid);
  EXPECT_EQ(out.maxDuplicateMismatch(), 0.0);
  for (std::size_t i = 0; i < out.values().size(); ++i) ASSERT_NEAR(out.values()[i], grid.values()[i], 1e-12);
}

TEST(LookupExact, InterpolatesAnAffineFieldExactly) {
  // positions = A s + t of the sphere points s: the lookup must give A q + t where q is the
  // point of the containing flat triangle on the ray through the grid node.
  const SurfaceMesh sphere = toSurfaceMesh(spherePositions(5));
  const double A[3][3] = {{2.0, 0.3, 0.0}, {-0.4, 1.0, 0.2}, {0.1, 0.0, 0.5}};
  const Vec3 t{1.0, -2.0, 3.0};
  SurfaceMesh input = sphere;
  for (Vec3& v : input.vertices) {
    const Vec3 s = v;
    for (int a = 0; a < 3; ++a) v[std::size_t(a)] = t[std::size_t(a)] + A[a][0] * s[0] + A[a][1] * s[1] + A[a][2] * s[2];
  }
  const GridField grid = spherePositions(7);
  const GridField out = lookupExact(input, sphere.vertices, grid);
  // Invert the affine map and check the preimage is on the node's ray.
  const double detA = A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
                      A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
  ASSERT_NE(detA, 0);
  for (std::size_t i = 0; i < grid.grid().gridNodeCount(); ++i) {
    const double* g = grid.values().data() + 3 * i;
    const double* o = out.values().data() + 3 * i;
    const Vec3 y{o[0] - t[0], o[1] - t[1], o[2] - t[2]};
    // q = A^-1 y by Cramer's rule.
    Vec3 q{};
    for (int col = 0; col < 3; ++col) {
      double M[3][3];
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) M[r][c] = c == col ? y[std::size_t(r)] : A[r][c];
      q[std::size_t(col)] = (M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
                             M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0])) / detA;
    }
    const double len = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
    ASSERT_GT(len, 0.9);  // inscribed flat triangles of a fine sphere
    ASSERT_LE(len, 1.0 + 1e-12);
    for (int k = 0; k < 3; ++k) ASSERT_NEAR(q[std::size_t(k)] / len, g[k], 1e-10) << "node " << i;
  }
}

TEST(LookupExact, RejectsMismatchedInputs) {
  const SurfaceMesh input = toSurfaceMesh(spherePositions(3));
  std::vector<Vec3> tooFew(input.vertices.begin(), input.vertices.end() - 1);
  EXPECT_THROW(lookupExact(input, tooFew, spherePositions(3)), std::invalid_argument);
}

}  // namespace
}  // namespace membrane::remesh
