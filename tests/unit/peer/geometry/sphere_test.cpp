// The regular sphere: the tetrahedron's grid, centrally projected.
#include "membrane/geometry/sphere.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "membrane/geometry/butterfly.hpp"
#include "membrane/geometry/surface.hpp"

namespace membrane::geometry {
namespace {

class SphereLevel : public ::testing::TestWithParam<int> {};

TEST_P(SphereLevel, OnTheUnitSphereWithDuplicatesEqual) {
  const GridField s = spherePositions(GetParam());
  EXPECT_EQ(s.maxDuplicateMismatch(), 0.0);
  const auto v = s.values();
  for (std::size_t i = 0; i < v.size(); i += 3) ASSERT_NEAR(std::sqrt(v[i] * v[i] + v[i + 1] * v[i + 1] + v[i + 2] * v[i + 2]), 1.0, 1e-15);
}

TEST_P(SphereLevel, FacesPointOutward) {
  const GridField s = spherePositions(GetParam());
  const auto& g = s.grid();
  for (protocol::FaceId f = 0; f < g.triangleCount(); ++f) {
    const auto t = g.triangle(f);
    const double* a = s.at(t[0]);
    const double* b = s.at(t[1]);
    const double* c = s.at(t[2]);
    const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const double w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const double n[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
    const double centroidDotN = (a[0] + b[0] + c[0]) * n[0] + (a[1] + b[1] + c[1]) * n[1] + (a[2] + b[2] + c[2]) * n[2];
    ASSERT_GT(centroidDotN, 0) << "face " << f << " faces inward";
  }
}

TEST_P(SphereLevel, FlatTetrahedronKeepsEachFacePlanar) {
  // Every node of the flat tetrahedron lies on the plane of its face: |p . n_face| = 1/3 for
  // the unit-circumradius regular tetrahedron, so |p| >= 1/3 and the four faces' planes hold it.
  const GridField t = tetrahedronPositions(GetParam());
  const auto corners = tetrahedronCorners();
  const auto v = t.values();
  for (std::size_t i = 0; i < v.size(); i += 3) {
    // On the face opposite corner k, p . corner_k = -1/3.
    int onFaces = 0;
    for (const auto& k : corners)
      if (std::abs(v[i] * k[0] + v[i + 1] * k[1] + v[i + 2] * k[2] + 1.0 / 3.0) < 1e-14) ++onFaces;
    ASSERT_GE(onFaces, 1) << "grid value " << i / 3 << " is on no face of the tetrahedron";
  }
}

INSTANTIATE_TEST_SUITE_P(Levels1To9, SphereLevel, ::testing::Range(1, 10));

TEST(Sphere, VolumeApproachesTheBall) {
  double previousError = INFINITY;
  for (int level = 1; level <= 8; ++level) {
    const double volume = signedVolume(spherePositions(level));
    EXPECT_GT(volume, 0);
    const double error = std::numbers::pi * 4.0 / 3.0 - volume;
    EXPECT_GT(error, 0);  // inscribed polyhedron
    EXPECT_LT(error, previousError);
    previousError = error;
  }
}

}  // namespace
}  // namespace membrane::geometry

namespace membrane::geometry {
namespace {

// Butterfly subdivision interpolates: the coarse nodes keep their places, so restricting a
// subdivided surface back to its level gives it back bit for bit.
TEST(RestrictTo, UndoesSubdivision) {
  const GridField coarse = spherePositions(3);
  const GridField fine = subdivideTo(coarse, 6);
  const GridField back = restrictTo(fine, 3);
  ASSERT_EQ(back.level(), 3);
  for (std::size_t i = 0; i < coarse.values().size(); ++i) ASSERT_EQ(back.values()[i], coarse.values()[i]) << i;
  EXPECT_EQ(back.maxDuplicateMismatch(), 0.0);
  EXPECT_THROW(restrictTo(fine, 7), std::invalid_argument);
}

// The refined-and-projected sphere: on the unit sphere, and its triangles more even than the
// central projection's (ratio of the largest to the smallest triangle area).
TEST(SubdividedSphere, IsOnTheSphereAndMoreEven) {
  auto areaSpread = [](const GridField& f) {
    double lo = 1e300, hi = 0;
    for (protocol::FaceId face = 0; face < f.grid().triangleCount(); ++face) {
      const auto t = f.grid().faceNodes(face);
      const double* a = f.at(t[0]);
      const double* b = f.at(t[1]);
      const double* c = f.at(t[2]);
      const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
      const double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
      const double area = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      lo = std::min(lo, area);
      hi = std::max(hi, area);
    }
    return hi / lo;
  };
  const GridField refined = subdividedSpherePositions(6, 2);
  const GridField central = spherePositions(6);
  for (std::size_t i = 0; i < refined.values().size(); i += 3) {
    const double* p = refined.values().data() + i;
    ASSERT_NEAR(std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]), 1.0, 1e-14);
  }
  EXPECT_EQ(refined.maxDuplicateMismatch(), 0.0);
  std::printf("  area ratio largest/smallest: refined %.2f, central %.2f\n", areaSpread(refined), areaSpread(central));
  EXPECT_LT(areaSpread(refined), areaSpread(central));
  EXPECT_THROW(subdividedSpherePositions(3, 4), std::invalid_argument);
}

}  // namespace
}  // namespace membrane::geometry
