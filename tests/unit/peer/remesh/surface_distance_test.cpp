// Sampled distances between triangle surfaces: the closest point on a triangle and the tree
// against brute force, and the Hausdorff / RMS figures on spheres whose answer is known.
#include "membrane/remesh/surface_distance.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <ctime>
#include <iostream>
#include <limits>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

namespace membrane::remesh {

using namespace geometry;


namespace {

using detail::closestPointOnTriangle;

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 add(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec3 scaled(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }
Vec3 unit(const Vec3& a) { return scaled(a, 1 / norm(a)); }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
// The point wa a + wb b + wc c.
Vec3 combine(const Vec3& a, const Vec3& b, const Vec3& c, double wa, double wb, double wc) {
  return {wa * a[0] + wb * b[0] + wc * c[0], wa * a[1] + wb * b[1] + wc * c[1], wa * a[2] + wb * b[2] + wc * c[2]};
}

// The icosahedron subdivided `level` times (each triangle into four), vertices on the sphere
// of radius r: 20 * 4^level triangles.
SurfaceMesh icosphere(int level, double r = 1) {
  const double g = (1 + std::sqrt(5.0)) / 2;
  SurfaceMesh m;
  m.vertices = {{-1, g, 0}, {1, g, 0}, {-1, -g, 0}, {1, -g, 0}, {0, -1, g}, {0, 1, g},
                {0, -1, -g}, {0, 1, -g}, {g, 0, -1}, {g, 0, 1}, {-g, 0, -1}, {-g, 0, 1}};
  m.triangles = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                 {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                 {3, 8, 9},  {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (auto& v : m.vertices) v = unit(v);
  for (int l = 0; l < level; ++l) {
    std::unordered_map<std::uint64_t, std::uint32_t> midpoints;
    auto midpoint = [&](std::uint32_t i, std::uint32_t j) {
      const std::uint64_t key = (std::uint64_t(std::min(i, j)) << 32) | std::max(i, j);
      const auto [it, inserted] = midpoints.try_emplace(key, std::uint32_t(m.vertices.size()));
      if (inserted) m.vertices.push_back(unit(scaled(add(m.vertices[i], m.vertices[j]), 0.5)));
      return it->second;
    };
    std::vector<protocol::Triangle> finer;
    finer.reserve(4 * m.triangles.size());
    for (const auto& t : m.triangles) {
      const std::uint32_t ab = midpoint(t[0], t[1]), bc = midpoint(t[1], t[2]), ca = midpoint(t[2], t[0]);
      finer.push_back({t[0], ab, ca});
      finer.push_back({t[1], bc, ab});
      finer.push_back({t[2], ca, bc});
      finer.push_back({ab, bc, ca});
    }
    m.triangles = std::move(finer);
  }
  for (auto& v : m.vertices) v = scaled(v, r);
  return m;
}

SurfaceMesh transformed(SurfaceMesh m, const Vec3& scale, const Vec3& shift) {
  for (auto& v : m.vertices) v = {v[0] * scale[0] + shift[0], v[1] * scale[1] + shift[1], v[2] * scale[2] + shift[2]};
  return m;
}

// Chordal error of a sphere tessellation with vertices on radius r: every point of the mesh
// lies in the shell [r - error, r], since each triangle is no nearer the centre than its plane.
double chordalError(const SurfaceMesh& m, double r) {
  double nearest = std::numeric_limits<double>::infinity();
  for (const auto& t : m.triangles) {
    const Vec3 &a = m.vertices[t[0]], &b = m.vertices[t[1]], &c = m.vertices[t[2]];
    nearest = std::min(nearest, std::abs(dot(unit(cross(sub(b, a), sub(c, a))), a)));
  }
  return r - nearest;
}

// Brute force: the triangle sampled on a barycentric grid of n + 1 points per side; every point
// of the triangle is within maxEdge / n of a grid point.
double gridDistance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, int n, Vec3* nearest = nullptr) {
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= n; ++i)
    for (int j = 0; i + j <= n; ++j) {
      const Vec3 g = combine(a, b, c, double(n - i - j) / n, double(i) / n, double(j) / n);
      const double d = norm(sub(p, g));
      if (d < best) {
        best = d;
        if (nearest) *nearest = g;
      }
    }
  return best;
}

double maxEdge(const Vec3& a, const Vec3& b, const Vec3& c) {
  return std::max({norm(sub(b, a)), norm(sub(c, b)), norm(sub(a, c))});
}

// An independent exact answer for well-shaped triangles: the plane projection when it falls
// inside (barycentrics from the 2x2 normal equations), else the nearest of the three edges.
double exactDistance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 u = sub(b, a), v = sub(c, a), w = sub(p, a);
  const double uu = dot(u, u), uv = dot(u, v), vv = dot(v, v), wu = dot(w, u), wv = dot(w, v);
  const double det = uu * vv - uv * uv;
  const double s = (vv * wu - uv * wv) / det, t = (uu * wv - uv * wu) / det;
  if (s >= 0 && t >= 0 && s + t <= 1) return norm(sub(p, add(a, add(scaled(u, s), scaled(v, t)))));
  auto segment = [&](const Vec3& x, const Vec3& y) {
    const Vec3 e = sub(y, x);
    const double k = std::clamp(dot(sub(p, x), e) / dot(e, e), 0.0, 1.0);
    return norm(sub(p, add(x, scaled(e, k))));
  };
  return std::min({segment(a, b), segment(b, c), segment(c, a)});
}

Vec3 randomPoint(std::mt19937& random, double extent) {
  std::uniform_real_distribution<double> u(-extent, extent);
  return {u(random), u(random), u(random)};
}

// Triangles of every shape: well-shaped, slivers (a corner 1e-7 off the opposite edge),
// needles (two corners 1e-7 apart), and exact degenerates (collinear, a repeated corner).
std::array<Vec3, 3> randomTriangle(std::mt19937& random, int kind) {
  const Vec3 a = randomPoint(random, 1), b = randomPoint(random, 1);
  std::uniform_real_distribution<double> u(0, 1);
  const double lambda = u(random);
  const Vec3 onAb = add(a, scaled(sub(b, a), lambda));
  switch (kind % 5) {
    case 0: return {a, b, randomPoint(random, 1)};
    case 1: return {a, b, add(onAb, scaled(randomPoint(random, 1), 1e-7))};
    case 2: return {a, b, add(a, scaled(randomPoint(random, 1), 1e-7))};
    case 3: return {a, b, onAb};
    default: return {a, b, lambda < 0.5 ? a : b};
  }
}

// --- closest point on a triangle -------------------------------------------------------------

TEST(ClosestPointOnTriangle, AgreesWithBarycentricGridOnEveryShape) {
  std::mt19937 random(7);
  constexpr int kGrid = 160;
  for (int trial = 0; trial < 2500; ++trial) {
    const auto [a, b, c] = randomTriangle(random, trial);
    const Vec3 p = randomPoint(random, trial % 3 == 0 ? 0.3 : 2.5);
    const Vec3 q = closestPointOnTriangle(p, a, b, c);
    const double d = norm(sub(p, q));
    const double spacing = maxEdge(a, b, c) / kGrid;
    ASSERT_TRUE(std::isfinite(d)) << "trial " << trial;
    // q is a point of the triangle, no grid point is nearer, and the grid is within its spacing.
    EXPECT_LE(gridDistance(q, a, b, c, kGrid), spacing) << "trial " << trial;
    const double grid = gridDistance(p, a, b, c, kGrid);
    EXPECT_LE(d, grid + 1e-12) << "trial " << trial;
    EXPECT_GE(d, grid - spacing) << "trial " << trial;
    if (trial % 5 == 0) {
      EXPECT_NEAR(d, exactDistance(p, a, b, c), 1e-12) << "trial " << trial;
    }
  }
}

TEST(ClosestPointOnTriangle, PointsOfTheTriangleAreOnIt) {
  // A point of the triangle is its own closest point: to rounding on well-shaped triangles, and
  // within the documented 1e-8 longest edges on slivers (where the edges stand in).
  std::mt19937 random(5);
  std::uniform_real_distribution<double> u(0, 1);
  double worstRelative[5] = {0, 0, 0, 0, 0};
  for (int trial = 0; trial < 20000; ++trial) {
    const auto [a, b, c] = randomTriangle(random, trial);
    const double s = std::sqrt(u(random)), r = u(random);
    const Vec3 p = combine(a, b, c, 1 - s, s * (1 - r), s * r);
    const double d = norm(sub(p, closestPointOnTriangle(p, a, b, c)));
    worstRelative[trial % 5] = std::max(worstRelative[trial % 5], d / maxEdge(a, b, c));
  }
  EXPECT_LT(worstRelative[0], 1e-14);  // well-shaped
  for (int kind = 1; kind < 5; ++kind) EXPECT_LT(worstRelative[kind], 1e-8) << "kind " << kind;
}

TEST(ClosestPointOnTriangle, EveryVoronoiRegionGivesItsFeature) {
  std::mt19937 random(11);
  std::uniform_real_distribution<double> u(0.05, 0.95), height(-2, 2), out(0.01, 2);
  for (int trial = 0; trial < 1000; ++trial) {
    const Vec3 t0 = randomPoint(random, 1), t1 = randomPoint(random, 1), t2 = randomPoint(random, 1);
    const Vec3 n = unit(cross(sub(t1, t0), sub(t2, t0)));
    const std::array<Vec3, 3> corner{t0, t1, t2};
    for (int k = 0; k < 3; ++k) {
      const Vec3 &a = corner[std::size_t(k)], &b = corner[std::size_t((k + 1) % 3)], &c = corner[std::size_t((k + 2) % 3)];
      // Vertex region of a: in the plane, against both edges from a; anywhere along the normal.
      const Vec3 away = unit(scaled(add(unit(sub(b, a)), unit(sub(c, a))), -1));
      const Vec3 pv = add(a, add(scaled(away, out(random)), scaled(n, height(random))));
      const Vec3 qv = closestPointOnTriangle(pv, t0, t1, t2);
      EXPECT_LT(norm(sub(qv, a)), 1e-12) << "vertex " << k << ", trial " << trial;
      // Edge region of ab: out of the edge, away from c.
      Vec3 outward = unit(cross(sub(b, a), n));
      if (dot(outward, sub(c, a)) > 0) outward = scaled(outward, -1);
      const Vec3 m = add(a, scaled(sub(b, a), u(random)));
      const Vec3 pe = add(m, add(scaled(outward, out(random)), scaled(n, height(random))));
      const Vec3 qe = closestPointOnTriangle(pe, t0, t1, t2);
      EXPECT_LT(norm(sub(qe, m)), 1e-12) << "edge " << k << ", trial " << trial;
    }
    // Face region: straight above (or below) an interior point.
    const double s = u(random), r = u(random);
    const Vec3 x = combine(t0, t1, t2, 1 - std::sqrt(s), std::sqrt(s) * (1 - r), std::sqrt(s) * r);
    const double h = height(random);
    const Vec3 qf = closestPointOnTriangle(add(x, scaled(n, h)), t0, t1, t2);
    EXPECT_LT(norm(sub(qf, x)), 1e-12) << "face, trial " << trial;
  }
}

TEST(ClosestPointOnTriangle, DegenerateTrianglesGiveTheirSegmentOrPoint) {
  const Vec3 a{0, 0, 0}, b{2, 0, 0};
  // Collinear: the nearest point of the segment [a, b].
  Vec3 q = closestPointOnTriangle({1.5, 3, 0}, a, b, {1, 0, 0});
  EXPECT_NEAR(q[0], 1.5, 1e-15);
  EXPECT_NEAR(norm(sub(q, {1.5, 0, 0})), 0, 1e-15);
  // A repeated corner in every position.
  for (const auto& t : {std::array<Vec3, 3>{a, a, b}, {a, b, a}, {b, a, a}, {a, b, b}}) {
    q = closestPointOnTriangle({-1, 1, 0}, t[0], t[1], t[2]);
    EXPECT_LT(norm(sub(q, a)), 1e-15);
    q = closestPointOnTriangle({0.5, -1, 1}, t[0], t[1], t[2]);
    EXPECT_LT(norm(sub(q, {0.5, 0, 0})), 1e-15);
  }
  // One point.
  q = closestPointOnTriangle({1, 2, 3}, b, b, b);
  EXPECT_EQ(q, b);
}

// --- the tree --------------------------------------------------------------------------------

TEST(SurfaceDistanceTree, NearestEqualsBruteForce) {
  std::mt19937 random(3);
  std::vector<SurfaceMesh> meshes;
  meshes.push_back(icosphere(3));
  meshes.push_back(transformed(icosphere(2), {3, 0.2, 1}, {0.5, -1, 2}));
  SurfaceMesh soup;  // overlapping triangles of every shape
  for (int t = 0; t < 700; ++t) {
    const auto corners = randomTriangle(random, t);
    const auto first = std::uint32_t(soup.vertices.size());
    for (const auto& v : corners) soup.vertices.push_back(v);
    soup.triangles.push_back({first, first + 1, first + 2});
  }
  meshes.push_back(soup);
  for (int n = 1; n <= 9; n += 4) {  // fewer triangles than, and around, one leaf
    SurfaceMesh small;
    small.vertices = soup.vertices;
    small.triangles.assign(soup.triangles.begin(), soup.triangles.begin() + n);
    meshes.push_back(small);
  }
  for (std::size_t k = 0; k < meshes.size(); ++k) {
    const SurfaceMesh& m = meshes[k];
    std::vector<Vec3> points;
    for (int i = 0; i < 1500; ++i) points.push_back(randomPoint(random, i % 10 == 0 ? 100 : 3));
    for (std::size_t v = 0; v < m.vertices.size() && v < 200; ++v) points.push_back(m.vertices[v]);
    const std::vector<double> tree = detail::distancesToSurface(m, points);
    ASSERT_EQ(tree.size(), points.size());
    for (std::size_t i = 0; i < points.size(); ++i) {
      double brute = std::numeric_limits<double>::infinity();
      for (const auto& t : m.triangles) {
        const Vec3 q = closestPointOnTriangle(points[i], m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]);
        brute = std::min(brute, norm(sub(points[i], q)));
      }
      // The same per-triangle values; the tree only skips boxes that cannot hold the minimum.
      ASSERT_DOUBLE_EQ(tree[i], brute) << "mesh " << k << ", point " << i;
    }
  }
}

// --- the figures -----------------------------------------------------------------------------

TEST(SurfaceDistance, IdenticalMeshesAreZeroApart) {
  const SurfaceMesh m = transformed(icosphere(4), {1.3, 0.7, 1}, {0.25, 0, -0.5});
  const SurfaceDistance d = surfaceDistance(m, m, 20000);
  EXPECT_LT(d.hausdorff, 1e-15);
  EXPECT_LT(d.rms, 1e-15);
  EXPECT_EQ(d.samples, 2 * (m.vertices.size() + 20000));
  EXPECT_GT(d.diagonal, 0);
}

TEST(SurfaceDistance, ConcentricSpheresAreTheirRadiiApart) {
  // Each tessellation lies in the shell [r - chordal error, r], so every sample-to-surface
  // distance, and with it the Hausdorff and RMS figures, is 0.1 within the larger error.
  const SurfaceMesh inner = icosphere(6, 1.0), outer = icosphere(6, 1.1);
  const double bound = std::max(chordalError(inner, 1.0), chordalError(outer, 1.1));
  EXPECT_LT(bound, 0.1 * 0.01);
  const SurfaceDistance d = surfaceDistance(inner, outer, 50000);
  EXPECT_LE(std::abs(d.hausdorff - 0.1), bound);
  EXPECT_LE(std::abs(d.rms - 0.1), bound);
  EXPECT_NEAR(d.diagonal, 2 * std::sqrt(3.0), 1e-12);  // (±1, 0, 0) and the like are vertices
}

TEST(SurfaceDistance, TranslatedCopyIsAtMostTheShiftApart) {
  // The exact unit sphere and its copy shifted by t are |t| apart. Tessellated: every point x
  // has x + t on the copy, so h <= |t|; and the copy lies in the unit ball around t, so each
  // vertex v of `a` is at least |v - t| - 1 from it.
  const SurfaceMesh a = icosphere(5);
  for (const Vec3& t : {Vec3{0.05, 0, 0}, Vec3{0.03, -0.02, 0.04}, Vec3{0, 0, 0.4}}) {
    const SurfaceMesh b = transformed(a, {1, 1, 1}, t);
    double lower = 0;
    for (const Vec3& v : a.vertices) lower = std::max(lower, norm(sub(v, t)) - 1);
    const SurfaceDistance d = surfaceDistance(a, b, 30000);
    EXPECT_LE(d.hausdorff, norm(t) + 1e-12);
    EXPECT_GE(d.hausdorff, lower - 1e-12);
    EXPECT_GT(lower, 0.995 * norm(t));
    EXPECT_LT(d.rms, d.hausdorff);
  }
}

TEST(SurfaceDistance, SwappingTheMeshesGivesTheSameFigures) {
  // Each side's samples depend only on its mesh and the seed, so a<->b measures the same
  // samples against the same surfaces: equal bit for bit, only the diagonal (of `a`) differs.
  const SurfaceMesh a = icosphere(4), b = transformed(icosphere(3), {1.2, 0.9, 1}, {0.02, 0, 0});
  const SurfaceDistance ab = surfaceDistance(a, b, 20000, 5), ba = surfaceDistance(b, a, 20000, 5);
  EXPECT_EQ(ab.hausdorff, ba.hausdorff);
  EXPECT_EQ(ab.rms, ba.rms);
  EXPECT_EQ(ab.samples, ba.samples);
  EXPECT_NEAR(ba.diagonal / ab.diagonal, std::sqrt(1.2 * 1.2 + 0.9 * 0.9 + 1) / std::sqrt(3.0), 0.02);
  // Another seed draws other points: close, not equal.
  const SurfaceDistance other = surfaceDistance(a, b, 20000, 6);
  EXPECT_NE(other.rms, ab.rms);
  EXPECT_NEAR(other.hausdorff, ab.hausdorff, 0.05 * ab.hausdorff);
  EXPECT_NEAR(other.rms, ab.rms, 0.02 * ab.rms);
}

TEST(SurfaceDistance, MoreSamplesNeverLowerTheHausdorffDistance) {
  // The first n random samples are the same for every count >= n, so the maximum only grows.
  const SurfaceMesh a = icosphere(3), b = transformed(icosphere(4), {1.1, 1, 0.95}, {0, 0.01, 0});
  const SurfaceDistance vertices = surfaceDistance(a, b, 0);
  EXPECT_EQ(vertices.samples, a.vertices.size() + b.vertices.size());
  double previous = vertices.hausdorff;
  for (std::size_t n : {100, 1000, 10000, 50000}) {
    const SurfaceDistance d = surfaceDistance(a, b, n);
    EXPECT_GE(d.hausdorff, previous) << n << " samples";
    EXPECT_EQ(d.samples, a.vertices.size() + b.vertices.size() + 2 * n);
    previous = d.hausdorff;
  }
}

TEST(SurfaceDistance, ScalingScalesTheDistancesNotTheRelativeFigures) {
  const SurfaceMesh a = icosphere(4), b = transformed(icosphere(4), {1.05, 1, 0.97}, {0.01, 0, 0});
  const SurfaceDistance d = surfaceDistance(a, b, 30000);
  const SurfaceDistance big = surfaceDistance(transformed(a, {1000, 1000, 1000}, {0, 0, 0}),
                                              transformed(b, {1000, 1000, 1000}, {0, 0, 0}), 30000);
  EXPECT_EQ(big.samples, d.samples);
  EXPECT_NEAR(big.hausdorff / (1000 * d.hausdorff), 1, 1e-12);
  EXPECT_NEAR(big.rms / (1000 * d.rms), 1, 1e-12);
  EXPECT_NEAR(big.diagonal / (1000 * d.diagonal), 1, 1e-12);
  EXPECT_NEAR(big.relativeHausdorff() / d.relativeHausdorff(), 1, 1e-12);
  EXPECT_NEAR(big.relativeRms() / d.relativeRms(), 1, 1e-12);
}

TEST(SurfaceDistance, UnusedVerticesAreNotSamples) {
  SurfaceMesh a = icosphere(2);
  const SurfaceDistance d = surfaceDistance(a, a, 1000);
  a.vertices.push_back({50, 50, 50});  // far away, in no triangle
  const SurfaceDistance e = surfaceDistance(a, a, 1000);
  EXPECT_EQ(e.samples, d.samples);
  EXPECT_EQ(e.hausdorff, d.hausdorff);
  EXPECT_EQ(e.diagonal, d.diagonal);
}

TEST(SurfaceDistance, MalformedMeshesAreRejected) {
  const SurfaceMesh good = icosphere(1);
  SurfaceMesh noTriangles;
  EXPECT_THROW(surfaceDistance(noTriangles, good), std::invalid_argument);
  EXPECT_THROW(surfaceDistance(good, noTriangles), std::invalid_argument);
  noTriangles.vertices = good.vertices;  // vertices alone are not a surface
  EXPECT_THROW(surfaceDistance(good, noTriangles), std::invalid_argument);
  SurfaceMesh badIndex = good;
  badIndex.triangles.back()[2] = std::uint32_t(good.vertices.size());
  EXPECT_THROW(surfaceDistance(badIndex, good), std::invalid_argument);
  SurfaceMesh notFinite = good;
  notFinite.vertices[3][1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(surfaceDistance(good, notFinite), std::invalid_argument);
}

TEST(SurfaceDistance, ZeroAreaSurfaceKeepsItsVertices) {
  SurfaceMesh flat;
  flat.vertices = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  flat.triangles = {{0, 1, 2}};
  const SurfaceDistance d = surfaceDistance(flat, flat, 100);
  EXPECT_EQ(d.samples, 6u);
  EXPECT_EQ(d.hausdorff, 0);
}

TEST(SurfaceDistance, LargeSpheresTiming) {
  // The size of a re-meshing report: two 327,680-triangle spheres, 100K samples a side.
  const SurfaceMesh inner = icosphere(7, 1.0), outer = icosphere(7, 1.1);
  // Wall and processor time: on a shared machine the two part.
  const auto start = std::chrono::steady_clock::now();
  const std::clock_t cpuStart = std::clock();
  const SurfaceDistance d = surfaceDistance(inner, outer, 100000);
  const double cpuSeconds = double(std::clock() - cpuStart) / CLOCKS_PER_SEC;
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  RecordProperty("triangles_per_side", std::to_string(inner.triangles.size()));
  RecordProperty("samples", std::to_string(d.samples));
  RecordProperty("seconds", std::to_string(seconds));
  RecordProperty("cpu_seconds", std::to_string(cpuSeconds));
  std::cout << "surfaceDistance: " << inner.triangles.size() << " triangles a side, " << d.samples << " samples, "
            << seconds << " s wall, " << cpuSeconds << " s cpu\n";
  const double bound = std::max(chordalError(inner, 1.0), chordalError(outer, 1.1));
  EXPECT_LE(std::abs(d.hausdorff - 0.1), bound);
  EXPECT_EQ(d.samples, inner.vertices.size() + outer.vertices.size() + 200000);
}

}  // namespace
}  // namespace membrane::remesh
