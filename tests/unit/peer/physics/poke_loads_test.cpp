// Pokes as nodal forces: locating a poke's point across levels (the same point of the
// tetrahedron's net, on border and seam faces too), conservation of the force, the kernel's
// support and shape against a brute-force scan, seams crossed, the square pulse in time, and
// the errors.
#include "membrane/physics/poke_loads.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "membrane/geometry/sphere.hpp"
#include "membrane/geometry/vec3.hpp"
#include "membrane/physics/membrane_operator.hpp"

namespace membrane::physics {
namespace {

using geometry::GridField;
using geometry::Vec3;
using geometry::operator-;
using protocol::DistinctId;
using protocol::FaceId;
using protocol::Poke;
using protocol::TetraGrid;

struct LatticePoint {
  double r = 0, c = 0;
};

// The point of a face at given weights in the lattice coordinates of its own grid.
LatticePoint latticePoint(int level, const GridPoint& at) {
  const auto nodes = TetraGrid(level).faceNodes(at.face);
  LatticePoint p;
  for (std::size_t k = 0; k < 3; ++k) {
    p.r += at.barycentric[k] * nodes[k].r;
    p.c += at.barycentric[k] * nodes[k].c;
  }
  return p;
}

// The point on a surface, read at the face's own grid nodes.
Vec3 pointOn(const GridField& surface, const GridPoint& at) {
  const auto nodes = surface.grid().faceNodes(at.face);
  Vec3 x{};
  for (std::size_t k = 0; k < 3; ++k) {
    const double* p = surface.at(nodes[k]);
    for (std::size_t j = 0; j < 3; ++j) x[j] += at.barycentric[k] * p[j];
  }
  return x;
}

FaceId faceOf(int n, int r, int c, int half) { return FaceId(2 * (r * 2 * n + c) + half); }

// Inside, on an edge, or at a vertex of the face, in turn.
std::array<double, 3> randomWeights(std::mt19937_64& rng) {
  std::exponential_distribution<double> e;
  std::uniform_int_distribution<int> kind(0, 3), which(0, 2);
  std::array<double, 3> b{e(rng), e(rng), e(rng)};
  switch (kind(rng)) {
    case 1: b[std::size_t(which(rng))] = 0; break;  // an edge
    case 2: b = {0, 0, 0}; b[std::size_t(which(rng))] = 1; break;  // a vertex
    default: break;
  }
  const double sum = b[0] + b[1] + b[2];
  return {b[0] / sum, b[1] / sum, b[2] / sum};
}

// Faces along the four sides of the strip (rows 0 and N-1, columns 0 and 2N-1, both halves)
// and a few inside.
std::vector<FaceId> borderAndInnerFaces(int level, std::mt19937_64& rng, std::size_t inner) {
  const int n = 1 << level;
  std::vector<FaceId> faces;
  const int step = std::max(1, n / 4);
  for (int half = 0; half < 2; ++half) {
    for (int c = 0; c < 2 * n; c += step) {
      faces.push_back(faceOf(n, 0, c, half));
      faces.push_back(faceOf(n, n - 1, c, half));
    }
    faces.push_back(faceOf(n, 0, 2 * n - 1, half));
    faces.push_back(faceOf(n, n - 1, 2 * n - 1, half));
    for (int r = 0; r < n; r += step) {
      faces.push_back(faceOf(n, r, 0, half));
      faces.push_back(faceOf(n, r, 2 * n - 1, half));
    }
  }
  std::uniform_int_distribution<FaceId> any(0, FaceId(4 * n * n - 1));
  for (std::size_t i = 0; i < inner; ++i) faces.push_back(any(rng));
  return faces;
}

Poke pokeAt(int level, FaceId face, std::array<double, 3> b, double radius = 0, double force = 1) {
  Poke p;
  p.level = level;
  p.face = face;
  p.barycentric = b;
  p.radius = radius;
  p.forceNewtons = force;
  return p;
}

double weightSum(const std::vector<std::pair<DistinctId, double>>& weights) {
  double sum = 0;
  for (const auto& w : weights) sum += w.second;
  return sum;
}

TEST(Locate, OnItsOwnLevelIsThePokeItself) {
  std::mt19937_64 rng(1);
  for (int level = 1; level <= 9; ++level) {
    for (const FaceId face : borderAndInnerFaces(level, rng, 20)) {
      const Poke p = pokeAt(level, face, randomWeights(rng));
      const GridPoint at = locate(p, level);
      ASSERT_EQ(at.face, face);
      for (std::size_t k = 0; k < 3; ++k) ASSERT_NEAR(at.barycentric[k], p.barycentric[k], 1e-15);
    }
  }
}

TEST(Locate, KeepsTheLatticePointOnEveryLevel) {
  std::mt19937_64 rng(2);
  for (int from = 1; from <= 9; ++from) {
    const std::vector<FaceId> faces = borderAndInnerFaces(from, rng, 40);
    for (const FaceId face : faces) {
      const Poke p = pokeAt(from, face, randomWeights(rng));
      const LatticePoint original = latticePoint(from, {face, p.barycentric});
      for (int to = 1; to <= 9; ++to) {
        const GridPoint at = locate(p, to);
        const TetraGrid grid(to);
        ASSERT_LT(at.face, grid.triangleCount());
        double sum = 0;
        for (const double w : at.barycentric) {
          ASSERT_GE(w, 0.0);
          sum += w;
        }
        ASSERT_NEAR(sum, 1.0, 1e-14);
        const LatticePoint q = latticePoint(to, at);
        const double back = std::ldexp(1.0, from - to);  // exact
        const double tolerance = 1e-12 * (1 << from);
        ASSERT_NEAR(q.r * back, original.r, tolerance) << "level " << from << " face " << face << " to " << to;
        ASSERT_NEAR(q.c * back, original.c, tolerance) << "level " << from << " face " << face << " to " << to;
      }
    }
  }
}

TEST(Locate, KeepsThePointOnTheFlatTetrahedron) {
  // The flat tetrahedron is linear on each of its faces at every level, so the located point
  // is the same point in space: an independent check of the face and weights found.
  std::mt19937_64 rng(3);
  std::vector<GridField> flat;
  for (int level = 1; level <= 7; ++level) flat.push_back(geometry::tetrahedronPositions(level));
  for (int from = 1; from <= 7; ++from) {
    for (const FaceId face : borderAndInnerFaces(from, rng, 8)) {
      const Poke p = pokeAt(from, face, randomWeights(rng));
      const Vec3 x = pointOn(flat[std::size_t(from - 1)], {face, p.barycentric});
      for (int to = 1; to <= 7; ++to) {
        const Vec3 y = pointOn(flat[std::size_t(to - 1)], locate(p, to));
        ASSERT_LE(geometry::norm(y - x), 1e-13) << "level " << from << " face " << face << " to " << to;
      }
    }
  }
}

TEST(Locate, RejectsAnInvalidPokeOrLevel) {
  Poke p = pokeAt(3, 4 * 64, {1.0 / 3, 1.0 / 3, 1.0 / 3});
  try {
    locate(p, 5);
    FAIL() << "expected invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("poke.face", 0), 0u) << e.what();
  }
  p.face = 0;
  EXPECT_THROW(locate(p, 0), std::invalid_argument);
  EXPECT_THROW(locate(p, protocol::kMaxLevel + 1), std::invalid_argument);
}

TEST(PokeLoads, ForcesSumToTheForceForEveryRadius) {
  std::mt19937_64 rng(4);
  const int level = 5;
  const GridField sphere = geometry::spherePositions(level);
  const double spacing = 2.0 / (1 << level);  // about the edge length on the unit sphere
  for (const double radius : {0.0, 1e-3 * spacing, 0.7 * spacing, 3 * spacing, 0.5, 1.5, 2.5}) {
    PokeLoads loads(sphere);
    std::uniform_int_distribution<FaceId> any(0, FaceId(sphere.grid().triangleCount() - 1));
    for (int i = 0; i < 10; ++i) {
      // Pokes given on other levels too, so their points are anywhere in a physics face.
      const int from = 3 + i % 5;
      std::uniform_int_distribution<FaceId> face(0, FaceId(TetraGrid(from).triangleCount() - 1));
      loads.add(pokeAt(from, face(rng), randomWeights(rng), radius, 0.25 + i));
    }
    std::vector<double> f(sphere.grid().distinctNodeCount(), 0.0);
    for (std::size_t i = 0; i < loads.size(); ++i) {
      EXPECT_NEAR(weightSum(loads.weights(i)), 1.0, 1e-12) << "radius " << radius;
      ASSERT_TRUE(std::is_sorted(loads.weights(i).begin(), loads.weights(i).end()));
      for (std::size_t k = 1; k < loads.weights(i).size(); ++k) {
        ASSERT_LT(loads.weights(i)[k - 1].first, loads.weights(i)[k].first);  // each node once
      }
      for (const auto& w : loads.weights(i)) ASSERT_GT(w.second, 0.0);
    }
    ASSERT_TRUE(loads.forcesAt(0.5, f));
    double total = 0;
    for (const double x : f) total += x;
    const double expected = 10 * 0.25 + 45;
    EXPECT_NEAR(total, expected, 1e-12 * expected) << "radius " << radius;
    if (radius >= 2.5) {  // the whole sphere lies inside
      for (std::size_t i = 0; i < loads.size(); ++i) EXPECT_EQ(loads.weights(i).size(), f.size());
    }
  }
}

TEST(PokeLoads, ARadiusBelowTheMeshIsAPointForceOnTheFace) {
  const int level = 5;
  const GridField sphere = geometry::spherePositions(level);
  const TetraGrid& grid = sphere.grid();
  for (const double radius : {0.0, 1e-4}) {
    for (const FaceId face : {FaceId(0), FaceId(1), FaceId(777), FaceId(grid.triangleCount() - 1)}) {
      const std::array<double, 3> b{0.2, 0.3, 0.5};
      PokeLoads loads(sphere);
      loads.add(pokeAt(level, face, b, radius));
      const protocol::Triangle t = grid.triangle(face);
      const auto& w = loads.weights(0);
      ASSERT_EQ(w.size(), 3u);
      for (std::size_t k = 0; k < 3; ++k) {
        const auto it = std::find_if(w.begin(), w.end(), [&](const auto& e) { return e.first == t[k]; });
        ASSERT_NE(it, w.end());
        EXPECT_NEAR(it->second, b[k], 1e-15);
      }
    }
  }
}

// The kernel's support is exactly the nodes a brute-force scan finds within the radius, and
// its shape is (1 - (d/r)^2)^2 times the node's area.
void expectTheKernelOnExactlyTheNodesWithin(const GridField& rest, const std::vector<double>& area,
                                            const Poke& poke, const std::string& what) {
  PokeLoads loads(rest);
  loads.add(poke);
  const auto& weights = loads.weights(0);
  const Vec3 x = pointOn(rest, locate(poke, rest.level()));
  const double r2 = poke.radius * poke.radius;
  // Brute force over every distinct node.
  std::set<DistinctId> within;
  for (DistinctId i = 0; i < rest.grid().distinctNodeCount(); ++i) {
    const Vec3 d = geometry::load(rest, i) - x;
    if (geometry::dot(d, d) < r2) within.insert(i);
  }
  ASSERT_FALSE(within.empty()) << what;
  std::set<DistinctId> found;
  for (const auto& w : weights) found.insert(w.first);
  EXPECT_EQ(found, within) << what;

  // w_i / (area_i (1 - (d/r)^2)^2) is the same for every node; so w_i / area_i falls with d.
  std::vector<std::pair<double, double>> byDistance;  // (d, w / area)
  double ratio = -1;
  for (const auto& [i, w] : weights) {
    const Vec3 d = geometry::load(rest, i) - x;
    const double q = geometry::dot(d, d) / r2;
    ASSERT_LT(q, 1.0) << what;
    const double kernel = (1 - q) * (1 - q) * area[i];
    if (ratio < 0) ratio = w / kernel;
    EXPECT_NEAR(w / kernel, ratio, 1e-12 * ratio) << what;
    byDistance.emplace_back(std::sqrt(q), w / area[i]);
  }
  std::sort(byDistance.begin(), byDistance.end());
  for (std::size_t k = 1; k < byDistance.size(); ++k) {
    EXPECT_LE(byDistance[k].second, byDistance[k - 1].second * (1 + 1e-12)) << what;
  }
}

TEST(PokeLoads, TheKernelCoversExactlyTheNodesWithinTheRadius) {
  std::mt19937_64 rng(5);
  for (int level = 3; level <= 7; ++level) {
    const GridField sphere = geometry::spherePositions(level);
    const std::vector<double> area = lumpedMass(sphere, 1.0);
    const double spacing = 2.0 / (1 << level);
    std::uniform_int_distribution<FaceId> any(0, FaceId(sphere.grid().triangleCount() - 1));
    for (const double radius : {1.5 * spacing, 4 * spacing, 0.6}) {
      for (int i = 0; i < 3; ++i) {
        const Poke p = pokeAt(level, any(rng), randomWeights(rng), radius);
        expectTheKernelOnExactlyTheNodesWithin(sphere, area, p,
                                               "level " + std::to_string(level) + " face " + std::to_string(p.face) +
                                                   " radius " + std::to_string(radius));
      }
    }
  }
}

TEST(PokeLoads, FindsTheNearestNodeWhenItIsNotTheFaces) {
  // A sphere stretched eightfold has obtuse triangles, where the node nearest a point need not
  // be a node of the face holding it. A radius just past the nearest node must still find it.
  GridField stretched = geometry::spherePositions(4);
  for (std::size_t i = 0; i < stretched.values().size(); i += 3) stretched.values()[i] *= 8;
  const std::vector<double> area = lumpedMass(stretched, 1.0);
  std::mt19937_64 rng(6);
  std::uniform_int_distribution<FaceId> any(0, FaceId(stretched.grid().triangleCount() - 1));
  std::exponential_distribution<double> e;
  int elsewhere = 0;
  for (int i = 0; i < 300; ++i) {
    Poke p = pokeAt(4, any(rng), {e(rng), e(rng), e(rng)});
    const double sum = p.barycentric[0] + p.barycentric[1] + p.barycentric[2];
    for (double& b : p.barycentric) b /= sum;
    const GridPoint at = locate(p, 4);
    const Vec3 x = pointOn(stretched, at);
    double nearest = INFINITY;
    DistinctId nearestId = 0;
    for (DistinctId j = 0; j < stretched.grid().distinctNodeCount(); ++j) {
      const double d = geometry::norm(geometry::load(stretched, j) - x);
      if (d < nearest) nearest = d, nearestId = j;
    }
    const protocol::Triangle t = stretched.grid().triangle(at.face);
    if (std::find(t.begin(), t.end(), nearestId) != t.end()) continue;
    ++elsewhere;
    p.radius = 1.001 * nearest;
    expectTheKernelOnExactlyTheNodesWithin(stretched, area, p, "face " + std::to_string(p.face));
  }
  EXPECT_GT(elsewhere, 0);  // the case arose
  for (const double radius : {0.8, 1.5, 4.0}) {
    for (int i = 0; i < 10; ++i) {
      const Poke p = pokeAt(4, any(rng), randomWeights(rng), radius);
      expectTheKernelOnExactlyTheNodesWithin(stretched, area, p,
                                             "face " + std::to_string(p.face) + " radius " + std::to_string(radius));
    }
  }
}

TEST(PokeLoads, PokesOnTheSeamsSpreadToBothSides) {
  // Every fold of the strip (columns 0 = 2N, the bottom and top rows at their middles) joins
  // nodes of columns below N to nodes of columns above N: a poke there must reach both.
  for (int level = 3; level <= 7; ++level) {
    const GridField sphere = geometry::spherePositions(level);
    const TetraGrid& grid = sphere.grid();
    const std::vector<double> area = lumpedMass(sphere, 1.0);
    const int n = grid.n();
    const double radius = 5.0 / n;
    const int mid = n / 2, quarter = n / 4;
    struct Seam {
      const char* name;
      FaceId face;
      std::array<double, 3> b;
    };
    const std::vector<Seam> seams = {
        {"column 0", faceOf(n, mid, 0, 0), {0.5, 0, 0.5}},                 // edge (mid,0)-(mid+1,0)
        {"column 2N", faceOf(n, mid, 2 * n - 1, 1), {0.5, 0.5, 0}},        // edge (mid,2N)-(mid+1,2N)
        {"row 0", faceOf(n, 0, quarter, 0), {0.5, 0.5, 0}},                // edge (0,q)-(0,q+1)
        {"row 0 far half", faceOf(n, 0, n + quarter, 0), {0.3, 0.7, 0}},   // its mirror image
        {"row N", faceOf(n, n - 1, quarter, 1), {0, 0.5, 0.5}},            // edge (N,q+1)-(N,q)
        {"row N far half", faceOf(n, n - 1, n + quarter, 1), {0, 0.6, 0.4}},
        {"corner (0,0)", faceOf(n, 0, 0, 0), {1, 0, 0}},
        {"corner (N,2N)", faceOf(n, n - 1, 2 * n - 1, 1), {0, 1, 0}},
        {"vertex (0,N)", faceOf(n, 0, n, 0), {1, 0, 0}},
        {"vertex (N,N)", faceOf(n, n - 1, n - 1, 1), {0, 1, 0}},
        {"near column 0", faceOf(n, mid, 0, 1), {0.2, 0.2, 0.6}},         // inside, next to the seam
    };
    for (const Seam& seam : seams) {
      const Poke p = pokeAt(level, seam.face, seam.b, radius);
      const std::string what = std::string(seam.name) + " at level " + std::to_string(level);
      expectTheKernelOnExactlyTheNodesWithin(sphere, area, p, what);
      PokeLoads loads(sphere);
      loads.add(p);
      bool below = false, above = false;
      for (const auto& w : loads.weights(0)) {
        const protocol::GridNode q = grid.canonicalNode(w.first);
        below = below || (q.c > 0 && q.c < n);
        above = above || q.c > n;
      }
      EXPECT_TRUE(below && above) << what;
    }
  }
}

TEST(PokeLoads, ASquarePulseInTime) {
  const GridField sphere = geometry::spherePositions(3);
  Poke a = pokeAt(3, 10, {0.2, 0.3, 0.5}, 0.4, 2.0);
  a.onsetSeconds = 1.0;
  a.durationSeconds = 0.5;
  Poke b = pokeAt(3, 200, {1, 0, 0}, 0, -0.5);
  b.onsetSeconds = 1.25;
  b.durationSeconds = 1.0;
  const std::vector<Poke> pokes{a, b};
  const PokeLoads loads(sphere, pokes);
  std::vector<double> f(sphere.grid().distinctNodeCount());
  const auto total = [&](double t) {
    std::fill(f.begin(), f.end(), 7.0);  // forcesAt zeroes f first
    const bool active = loads.forcesAt(t, f);
    double sum = 0;
    for (const double x : f) sum += x;
    return std::pair{active, sum};
  };
  EXPECT_EQ(total(0.0), std::pair(false, 0.0));
  EXPECT_EQ(total(std::nextafter(1.0, 0.0)), std::pair(false, 0.0));
  EXPECT_TRUE(total(1.0).first);
  EXPECT_NEAR(total(1.0).second, 2.0, 1e-12);
  EXPECT_NEAR(total(1.3).second, 1.5, 1e-12);
  EXPECT_NEAR(total(std::nextafter(1.5, 0.0)).second, 1.5, 1e-12);
  EXPECT_TRUE(total(1.5).first);
  EXPECT_NEAR(total(1.5).second, -0.5, 1e-12);  // a stops at onset + duration
  EXPECT_NEAR(total(2.0).second, -0.5, 1e-12);
  EXPECT_EQ(total(2.25), std::pair(false, 0.0));
  EXPECT_EQ(total(100.0), std::pair(false, 0.0));

  std::vector<double> wrong(f.size() + 1);
  EXPECT_THROW(loads.forcesAt(1.0, wrong), std::invalid_argument);
}

TEST(PokeLoads, NextChangeWalksTheOnsetsAndEndsInOrder) {
  const GridField sphere = geometry::spherePositions(3);
  PokeLoads loads(sphere);
  EXPECT_EQ(loads.nextChange(0.0), std::nullopt);
  const auto timed = [](double onset, double duration) {
    Poke p = pokeAt(3, 5, {1.0 / 3, 1.0 / 3, 1.0 / 3});
    p.onsetSeconds = onset;
    p.durationSeconds = duration;
    return p;
  };
  loads.add(timed(3, 1));
  loads.add(timed(0, 1));
  loads.add(timed(0.5, 2));
  std::vector<double> times;
  double t = -1;
  while (const auto next = loads.nextChange(t)) {
    ASSERT_GT(*next, t);
    times.push_back(*next);
    t = *next;
  }
  EXPECT_EQ(times, (std::vector<double>{0, 0.5, 1, 2.5, 3, 4}));
  EXPECT_EQ(loads.nextChange(0.75), 1.0);
  EXPECT_EQ(loads.nextChange(4.0), std::nullopt);
}

void expectMessageStartsWith(const std::function<void()>& call, const std::string& prefix) {
  try {
    call();
    ADD_FAILURE() << "expected invalid_argument starting with " << prefix;
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind(prefix, 0), 0u) << e.what();
  }
}

TEST(PokeLoads, RejectsInvalidPokesByIndexAndField) {
  const GridField sphere = geometry::spherePositions(3);
  std::vector<Poke> pokes(3, pokeAt(3, 0, {1.0 / 3, 1.0 / 3, 1.0 / 3}));
  pokes[2].face = 4 * 64;
  expectMessageStartsWith([&] { const PokeLoads loads(sphere, pokes); }, "poke[2].face: ");
  pokes[2].face = 0;
  pokes[1].barycentric = {0.5, 0.5, 0.5};
  expectMessageStartsWith([&] { const PokeLoads loads(sphere, pokes); }, "poke[1].barycentric: ");
  pokes[1].barycentric = {1, 0, 0};

  PokeLoads loads(sphere, pokes);
  Poke bad = pokes[0];
  bad.radius = -1;
  expectMessageStartsWith([&] { loads.add(bad); }, "poke[3].radius_m: ");
  bad = pokes[0];
  bad.durationSeconds = 0;
  expectMessageStartsWith([&] { loads.add(bad); }, "poke[3].duration_s: ");
  bad = pokes[0];
  bad.level = 0;
  expectMessageStartsWith([&] { loads.add(bad); }, "poke[3].level: ");
  EXPECT_EQ(loads.size(), 3u);  // nothing half-added

  EXPECT_THROW(PokeLoads{GridField(3, 1)}, std::invalid_argument);  // not positions
}

TEST(PokeLoads, KeepsItsOwnCopyOfTheRestSurface) {
  auto rest = std::make_unique<GridField>(geometry::spherePositions(4));
  PokeLoads loads(*rest);
  const std::size_t nodes = rest->grid().distinctNodeCount();
  rest.reset();
  loads.add(pokeAt(4, 100, {0.1, 0.2, 0.7}, 0.3, 1.0));
  std::vector<double> f(nodes);
  ASSERT_TRUE(loads.forcesAt(0.0, f));
  double sum = 0;
  for (const double x : f) sum += x;
  EXPECT_NEAR(sum, 1.0, 1e-12);
}

}  // namespace
}  // namespace membrane::physics
