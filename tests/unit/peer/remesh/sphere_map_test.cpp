// Mesh to sphere: one-to-one maps of closed genus-0 meshes, by projection, relaxation or the
// Tutte fallback.
#include "membrane/remesh/sphere_map.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "membrane/remesh/import.hpp"
#include "membrane/remesh/shapes.hpp"

namespace membrane::remesh {

using namespace geometry;

namespace {

void expectOneToOne(const SurfaceMesh& mesh, const SphereMap& map) {
  ASSERT_EQ(map.points.size(), mesh.vertices.size());
  EXPECT_EQ(map.foldedTriangles, 0u);
  EXPECT_EQ(countFolded(mesh.triangles, map.points), 0u);
  for (const Vec3& p : map.points) ASSERT_NEAR(p[0] * p[0] + p[1] * p[1] + p[2] * p[2], 1.0, 1e-12);
  // No folds and every triangle positive: the spherical areas add up to the whole sphere
  // exactly once, so the map covers it one to one.
  double total = 0;
  for (const auto& t : mesh.triangles) {
    const Vec3 &a = map.points[t[0]], &b = map.points[t[1]], &c = map.points[t[2]];
    const double d = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0]);
    total += 2 * std::atan2(d, 1 + (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) + (b[0] * c[0] + b[1] * c[1] + b[2] * c[2]) +
                                   (c[0] * a[0] + c[1] * a[1] + c[2] * a[2]));
  }
  EXPECT_NEAR(total, 4 * M_PI, 1e-6);
}

TEST(SphereMap, ConvexShapesNeedOnlyProjection) {
  const SurfaceMesh e = ellipsoid(10, 1, 1, 4);
  const SphereMap map = mapToSphere(e);
  EXPECT_EQ(map.path, SphereMapPath::Projection);
  expectOneToOne(e, map);
}

TEST(SphereMap, StarShapedBlobWithDeepConcavities) {
  const SurfaceMesh blob = starBlob(0.5, 4, 7);
  const SphereMap map = mapToSphere(blob);
  expectOneToOne(blob, map);
  std::printf("blob: path %s after %d sweeps\n", std::string(toString(map.path)).c_str(), map.sweeps);
}

TEST(SphereMap, RelaxationUntanglesALocalFold) {
  // One vertex of a sphere dragged sideways past its ring: seen from the centre the surface
  // folds over there, and the paper's relaxation puts it back among its neighbours.
  SurfaceMesh mesh = ellipsoid(1, 1, 1, 3);
  Vec3& v = mesh.vertices[0];
  const Vec3 side = std::abs(v[2]) < 0.9 ? Vec3{-v[1], v[0], 0} : Vec3{0, -v[2], v[1]};
  const double s = 0.25 / std::sqrt(side[0] * side[0] + side[1] * side[1] + side[2] * side[2]);
  for (int k = 0; k < 3; ++k) v[std::size_t(k)] += s * side[std::size_t(k)];
  std::vector<Vec3> projected = mesh.vertices;  // centred at the origin already
  for (Vec3& p : projected) {
    const double l = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    for (double& x : p) x /= l;
  }
  ASSERT_GT(countFolded(mesh.triangles, projected), 0u) << "the drag must fold the projection";
  const SphereMap map = mapToSphere(mesh);
  EXPECT_EQ(map.path, SphereMapPath::Relaxation);
  EXPECT_GE(map.sweeps, 1);
  expectOneToOne(mesh, map);
}

TEST(SphereMap, ShapesThatAreNotStarShapedStillMapOneToOne) {
  const SurfaceMesh tube = bentTube(48, 16);
  ASSERT_FALSE(closedGenusZeroFault(tube).has_value());
  const SphereMap map = mapToSphere(tube);
  EXPECT_NE(map.path, SphereMapPath::Projection) << "the C shape should fold under central projection";
  expectOneToOne(tube, map);
  std::printf("bent tube: path %s after %d sweeps\n", std::string(toString(map.path)).c_str(), map.sweeps);
}

TEST(SphereMap, TutteFallbackAloneIsOneToOne) {
  // No relaxation allowed: the fallback must do it on its own, for every shape (and no
  // stretch-minimizing map after it, which would take the squeezed ones).
  SphereMapOptions options;
  options.maxRelaxationSweeps = 0;
  options.stretchAbove = std::numeric_limits<double>::infinity();
  for (const SurfaceMesh& mesh : {bentTube(40, 12), uneven(starBlob(0.5, 3, 3), 0.3, 5), uneven(ellipsoid(4, 1, 0.5, 3), 0.3, 9)}) {
    const SphereMap map = mapToSphere(mesh, options);
    if (map.path == SphereMapPath::Projection) continue;
    EXPECT_EQ(map.path, SphereMapPath::Tutte);
    expectOneToOne(mesh, map);
  }
}

TEST(SphereMap, UnevenTriangulationOfANonStarShape) {
  // Slivers next to the cut make the stereographic lift fold; the fallback must still end
  // one to one (other cap sizes and cut vertices, local repair).
  const SurfaceMesh mesh = uneven(bentTube(48, 30), 0.3, 1);
  SphereMapOptions options;
  options.stretchAbove = std::numeric_limits<double>::infinity();  // the fallback alone
  const SphereMap map = mapToSphere(mesh, options);
  EXPECT_EQ(map.path, SphereMapPath::Tutte);
  expectOneToOne(mesh, map);
}

// The stretch-minimizing map on a sphere, whose best map is known: central projection, an
// isometry of every face (efficiency 1). Coarse to fine from a tetrahedron, it must get there.
TEST(StretchMap, FindsTheIsometryOfASphere) {
  SurfaceMesh sphere = ellipsoid(1, 1, 1, 3);
  for (Vec3& p : sphere.vertices) p = 2.5 * p;  // the map does not care about the size
  StretchMapOptions options;
  std::vector<double> reported;
  options.progress = [&](double fraction) { reported.push_back(fraction); };
  const auto points = stretchMinimizingMap(sphere, options);
  // Progress after each sweep over every vertex: rising, and done at the end.
  ASSERT_GE(reported.size(), 10u);
  EXPECT_TRUE(std::is_sorted(reported.begin(), reported.end()));
  EXPECT_GT(reported.front(), 0.0);
  EXPECT_EQ(reported.back(), 1.0);
  ASSERT_TRUE(points.has_value());
  SphereMap map;
  map.points = *points;
  expectOneToOne(sphere, map);
  const MapStretch s = measureStretch(sphere, *points);
  EXPECT_GE(s.l2Efficiency, 0.99);
  EXPECT_LE(s.maxStretch, 1.1);
  EXPECT_NEAR(s.degree, 1.0, 1e-9);
  RecordProperty("sphere_efficiency", std::to_string(s.l2Efficiency));
}

// Limbs: the fast paths squeeze each into a cap (the largest stretch in the hundreds or far
// more), so the stretch map is made and kept: one to one, with a better L2 stretch and a far
// smaller largest stretch. The dumbbell's bar the Tutte fallback cannot even keep apart in
// double precision: there the stretch map is all there is, even when asked for the fast paths.
TEST(StretchMap, TakesOverWhereTheFastPathsSqueezeALimb) {
  SphereMapOptions fastOnly;
  fastOnly.stretchAbove = std::numeric_limits<double>::infinity();
  for (const SurfaceMesh& mesh : {armedStar(8, 48), hand(32), dumbbell(6, 0.15, 200, 16)}) {
    const SphereMap map = mapToSphere(mesh);
    EXPECT_EQ(map.path, SphereMapPath::Stretch);
    expectOneToOne(mesh, map);
    const MapStretch stretch = measureStretch(mesh, map.points);
    const SphereMap fast = mapToSphere(mesh, fastOnly);
    const MapStretch before = measureStretch(mesh, fast.points);
    EXPECT_GT(stretch.l2Efficiency, 0.05);
    if (fast.path != SphereMapPath::Stretch) {
      EXPECT_GT(before.maxStretch, 100.0);
      EXPECT_GT(before.stretchedShare, SphereMapOptions{}.stretchedShare);
      EXPECT_GT(stretch.l2Efficiency, before.l2Efficiency);
      EXPECT_LT(stretch.maxStretch, 0.5 * before.maxStretch);
    }
    std::printf("%zu faces: stretch map efficiency %.3g, largest stretch %.3g; fast path %s: %.3g, %.3g\n", mesh.triangles.size(),
                stretch.l2Efficiency, stretch.maxStretch, std::string(toString(fast.path)).c_str(), before.l2Efficiency, before.maxStretch);
  }
}

// A map the fast paths make well is left alone (no stretch map: the issue-3 shapes and their
// time targets keep their paths), and so is one that shears only the slivers of an uneven
// triangulation (largest stretch 553 there, on 2.6e-9 of the area).
TEST(StretchMap, IsNotTriedWhereTheFastMapStretchesLittle) {
  for (const SurfaceMesh& mesh : {ellipsoid(10, 1, 1, 3), bentTube(48, 30), starBlob(0.5, 3), uneven(starBlob(0.3, 4, 3), 0.3, 3)}) {
    EXPECT_NE(mapToSphere(mesh).path, SphereMapPath::Stretch);
  }
}

TEST(SphereMap, UnevenTriangulations) {
  for (const std::uint32_t seed : {1u, 2u, 3u}) {
    const SurfaceMesh mesh = uneven(starBlob(0.3, 3, seed), 0.4, seed);
    const SphereMap map = mapToSphere(mesh);
    expectOneToOne(mesh, map);
  }
}

}  // namespace
}  // namespace membrane::remesh

namespace membrane::remesh {
namespace {

// One triangle stretched by 2 along x: singular values 2 and 1, areas 1 (surface) and 1/2
// (domain). Scaled to equal areas (k = sqrt 2): L2^2 = (2 + 1/2) / 2 = 1.25, efficiency 0.8,
// largest stretch 2 / sqrt 2. The domain is a tiny triangle of the sphere near its pole (side
// 1e-4), which lies flat to 1e-8.
TEST(MapStretch, OneTriangleStretchedAlongOneAxis) {
  SurfaceMesh mesh;
  mesh.vertices = {{0, 0, 0}, {2, 0, 0}, {0, 1, 0}};
  mesh.triangles = {{0, 1, 2}};
  const double h = 1e-4;
  const MapStretch s = measureStretch(mesh, {{0, 0, 1}, {h, 0, 1}, {0, h, 1}});
  EXPECT_NEAR(s.l2Efficiency, 0.8, 1e-7);
  EXPECT_NEAR(s.maxStretch, std::sqrt(2.0), 1e-7);
  // The same turned elsewhere on the sphere (x -> y -> z -> x) changes nothing.
  const MapStretch turned = measureStretch(mesh, {{1, 0, 0}, {1, h, 0}, {1, 0, h}});
  EXPECT_NEAR(turned.l2Efficiency, s.l2Efficiency, 1e-12);
  EXPECT_NEAR(turned.maxStretch, s.maxStretch, 1e-12);
}

// A triangle of the sphere laid flat: its sides are its arcs and its area the spherical one
// (both to rounding, on either side of the sizes where series take over from libm), and small
// ones are their chord triangles to second order in their size.
TEST(LayFlat, SidesAreArcsAndSmallTrianglesTheirChordTriangles) {
  const auto arc = [](const Vec3& u, const Vec3& v) { return std::atan2(norm(cross(u, v)), dot(u, v)); };
  for (const double h : {1.0, 0.4, 0.3, 0.25, 0.1, 0.01, 0.001}) {
    const Vec3 a = unit(Vec3{0, 0, 1}), b = unit(Vec3{h, 0, 1}), c = unit(Vec3{0.3 * h, h, 1});
    const auto flat = detail::layFlat(a, b, c);
    ASSERT_TRUE(flat) << h;
    EXPECT_NEAR(flat->x1 / arc(a, b), 1.0, 1e-14) << h;
    EXPECT_NEAR(std::hypot(flat->x2, flat->y2) / arc(a, c), 1.0, 1e-14) << h;
    EXPECT_NEAR(std::hypot(flat->x1 - flat->x2, flat->y2) / arc(b, c), 1.0, 1e-14) << h;
    EXPECT_NEAR(flat->area / sphericalArea(a, b, c), 1.0, 1e-14) << h;
    EXPECT_GT(flat->y2, 0.0);
    if (h > 0.1) continue;
    const double chordBase = norm(b - a), chordArea = 0.5 * norm(cross(b - a, c - a));
    EXPECT_NEAR(flat->x1 / chordBase, 1.0, h * h) << h;
    EXPECT_NEAR(0.5 * flat->x1 * flat->y2 / chordArea, 1.0, h * h) << h;
    EXPECT_NEAR(flat->area / chordArea, 1.0, h * h) << h;
  }
  // Clockwise seen from outside: none.
  EXPECT_FALSE(detail::layFlat({0, 0, 1}, {0, 1, 0}, {1, 0, 0}));
  EXPECT_TRUE(detail::layFlat({0, 0, 1}, {1, 0, 0}, {0, 1, 0}));
}

// Three points near one great circle, 115 degrees from end to end, one of them 0.234 rad from
// an end (a face of CGAL's handle under the map of the last session): the spherical triangle
// is a thin band. The flat triangle through the points is fat, 400 times its spherical area
// here, because the band's chord plane passes near the centre; laid flat it stays a band.
TEST(LayFlat, ABandAlongAGreatCircleStaysASliver) {
  const double lift = 1e-3;
  const auto onCircle = [&](double longitude, double up) { return unit(Vec3{std::cos(longitude), std::sin(longitude), up}); };
  const Vec3 a = onCircle(0, 0), b = onCircle(0.234, -lift), c = onCircle(2.008, 0);
  const auto flat = detail::layFlat(a, b, c);
  ASSERT_TRUE(flat);
  const double chordArea = 0.5 * norm(cross(b - a, c - a));
  EXPECT_GT(chordArea / flat->area, 100.0);
  EXPECT_LT(flat->y2 / flat->x1, 0.1);
  EXPECT_GT(chordArea / (0.5 * flat->x1 * flat->y2), 50.0);
  std::printf("  band: chord area / spherical %.0f, laid flat: height / base %.2e, flat area / spherical %.3f\n", chordArea / flat->area,
              flat->y2 / flat->x1, 0.5 * flat->x1 * flat->y2 / flat->area);
}

// A sphere mapped onto itself (its vertices as the parameter points) at any size: an isometry
// but for the flat faces' own curvature error, which falls with the faces' size h; degree 1,
// mirrored -1.
TEST(MapStretch, ASphereOntoItselfIsAnIsometryOfDegreeOne) {
  double lastGap = 0, lastOver = 0;
  for (const int level : {2, 3, 4}) {
    SurfaceMesh sphere = ellipsoid(1, 1, 1, level);
    const std::vector<Vec3> onSphere = sphere.vertices;
    for (Vec3& p : sphere.vertices) p = 3.0 * p;
    const MapStretch s = measureStretch(sphere, onSphere);
    // The largest stretch is 1 + O(h^2), the efficiency 1 - O(h^4) (quadratic in the
    // stretch's deviation); h halves from one level to the next.
    const double gap = 1 - s.l2Efficiency, over = s.maxStretch - 1;
    EXPECT_GT(gap, 0.0);
    EXPECT_LT(gap, 1e-5);
    EXPECT_GT(over, 0.0);
    EXPECT_LT(over, 0.002);
    if (lastGap > 0) {
      EXPECT_NEAR(lastGap / gap, 16.0, 3.0) << "level " << level;
      EXPECT_NEAR(lastOver / over, 4.0, 0.5) << "level " << level;
    }
    lastGap = gap;
    lastOver = over;
    EXPECT_EQ(s.stretchedShare, 0.0);
    EXPECT_NEAR(s.degree, 1.0, 1e-12);
  }
  SurfaceMesh sphere = ellipsoid(1, 1, 1, 3);
  const std::vector<Vec3> onSphere = sphere.vertices;
  std::vector<Vec3> mirrored = onSphere;
  for (Vec3& p : mirrored) p[0] = -p[0];
  EXPECT_NEAR(measureStretch(sphere, mirrored).degree, -1.0, 1e-12);
}

// A long ellipsoid projected onto the sphere: its ends are squeezed into small caps.
TEST(MapStretch, ALongEllipsoidsProjectionStretches) {
  const SurfaceMesh e = ellipsoid(10, 1, 1, 4);
  const SphereMap map = mapToSphere(e);
  const MapStretch s = measureStretch(e, map.points);
  EXPECT_NEAR(s.degree, 1.0, 1e-9);
  EXPECT_LT(s.l2Efficiency, 0.9);
  EXPECT_GT(s.maxStretch, 2.0);
  std::printf("  ellipsoid(10, 1, 1) by %s: L2 efficiency %.3f, largest stretch %.2f\n", std::string(toString(map.path)).c_str(),
              s.l2Efficiency, s.maxStretch);
}

}  // namespace
}  // namespace membrane::remesh
