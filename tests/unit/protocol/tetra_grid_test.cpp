// The grid's facts (DESIGN.md, "The tetrahedral grid"), proved at every level the tests use.
#include "membrane/protocol/tetra_grid.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <numeric>
#include <set>
#include <stdexcept>
#include <vector>

namespace membrane::protocol {
namespace {

class EveryLevel : public ::testing::TestWithParam<int> {};

// Union-find over grid nodes with only the three identifications DESIGN.md lists: an
// independent construction of the distinct nodes to check fold() against.
std::vector<std::size_t> classesFromDesignRules(const TetraGrid& g) {
  std::vector<std::size_t> parent(g.gridNodeCount());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](std::size_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  auto unite = [&](GridNode a, GridNode b) { parent[find(g.index(a))] = find(g.index(b)); };
  const int n = g.n();
  for (int r = 0; r <= n; ++r) unite({r, 0}, {r, 2 * n});
  for (int k = 0; k <= n; ++k) {
    unite({n, n - k}, {n, n + k});
    unite({0, n - k}, {0, n + k});
  }
  std::vector<std::size_t> cls(g.gridNodeCount());
  for (std::size_t i = 0; i < cls.size(); ++i) cls[i] = find(i);
  return cls;
}

TEST_P(EveryLevel, DimensionsAndCounts) {
  const TetraGrid g(GetParam());
  const std::size_t n = std::size_t(1) << GetParam();
  EXPECT_EQ(g.n(), int(n));
  EXPECT_EQ(g.rows(), int(n + 1));
  EXPECT_EQ(g.cols(), int(2 * n + 1));
  EXPECT_EQ(g.gridNodeCount(), (n + 1) * (2 * n + 1));
  EXPECT_EQ(g.distinctNodeCount(), 2 * n * n + 2);
  EXPECT_EQ(g.triangleCount(), 4 * n * n);
  EXPECT_EQ(g.edgeCount(), 6 * n * n);
  EXPECT_EQ(g.duplicates().size(), 3 * n - 1);
}

TEST_P(EveryLevel, IndexRoundTrip) {
  const TetraGrid g(GetParam());
  for (std::size_t i = 0; i < g.gridNodeCount(); ++i) ASSERT_EQ(g.index(g.node(i)), i);
}

TEST_P(EveryLevel, FoldAgreesWithTheDesignIdentifications) {
  const TetraGrid g(GetParam());
  const auto cls = classesFromDesignRules(g);
  std::set<std::size_t> classes(cls.begin(), cls.end());
  EXPECT_EQ(classes.size(), g.distinctNodeCount());
  // Same class <=> same distinct id; class -> id is a bijection.
  std::map<std::size_t, DistinctId> idOfClass;
  std::set<DistinctId> ids;
  for (std::size_t i = 0; i < g.gridNodeCount(); ++i) {
    const GridNode p = g.node(i);
    const DistinctId id = g.distinctId(p);
    ASSERT_LT(id, g.distinctNodeCount());
    auto [it, inserted] = idOfClass.emplace(cls[i], id);
    ASSERT_EQ(it->second, id) << "node (" << p.r << ", " << p.c << ")";
    ids.insert(id);
    const GridNode q = g.canonical(p);
    ASSERT_TRUE(g.isCanonical(q));
    ASSERT_EQ(g.fold(q), q);
    ASSERT_EQ(g.canonicalNode(id), q);
  }
  EXPECT_EQ(ids.size(), g.distinctNodeCount());
}

TEST_P(EveryLevel, FoldIsPeriodicAndHalfTurnSymmetric) {
  const TetraGrid g(GetParam());
  const int n = g.n();
  for (int r = -n; r <= 2 * n; r += std::max(1, n / 8)) {
    for (int c = -n; c <= 3 * n; c += std::max(1, n / 8)) {
      const GridNode p{r, c};
      const GridNode q = g.fold(p);
      ASSERT_TRUE(g.isCanonical(q));
      EXPECT_EQ(g.fold({r + 2 * n, c}), q);
      EXPECT_EQ(g.fold({r, c - 2 * n}), q);
      EXPECT_EQ(g.fold({2 * n - r, 2 * n - c}), q);  // half-turn about (N, N)
      EXPECT_EQ(g.fold({-r, 2 * n - c}), q);         // half-turn about (0, N)
      EXPECT_EQ(g.fold({-r, -c}), q);                // half-turn about (0, 0)
    }
  }
}

// Closed, oriented, edge- and vertex-manifold; Euler characteristic 2. Sorted vectors, not
// maps: level 9 has three million directed edges.
TEST_P(EveryLevel, ClosedOrientedManifold) {
  const TetraGrid g(GetParam());
  const auto triangles = g.triangles();
  ASSERT_EQ(triangles.size(), g.triangleCount());
  auto key = [](DistinctId a, DistinctId b) { return (std::uint64_t(a) << 32) | b; };
  std::vector<std::uint64_t> directed;
  directed.reserve(3 * triangles.size());
  for (const auto& t : triangles) {
    ASSERT_NE(t[0], t[1]);
    ASSERT_NE(t[1], t[2]);
    ASSERT_NE(t[2], t[0]);
    for (int i = 0; i < 3; ++i) directed.push_back(key(t[std::size_t(i)], t[std::size_t((i + 1) % 3)]));
  }
  std::sort(directed.begin(), directed.end());
  const auto repeated = std::adjacent_find(directed.begin(), directed.end());
  ASSERT_EQ(repeated, directed.end()) << "directed edge " << (*repeated >> 32) << " -> " << (*repeated & 0xffffffffu)
                                      << " appears twice: faces are not consistently oriented";
  std::size_t edges = 0;
  for (const std::uint64_t e : directed) {
    const DistinctId a = DistinctId(e >> 32), b = DistinctId(e & 0xffffffffu);
    ASSERT_TRUE(std::binary_search(directed.begin(), directed.end(), key(b, a))) << "edge " << a << " -> " << b << " is on a boundary";
    if (a < b) ++edges;
  }
  EXPECT_EQ(edges, g.edgeCount());
  const long euler = long(g.distinctNodeCount()) - long(edges) + long(triangles.size());
  EXPECT_EQ(euler, 2);

  // Vertex-manifold: around each vertex, following "next" from a face to the face across its
  // second edge visits all of the vertex's faces in one cycle.
  struct Corner {
    DistinctId v, a, b;
    bool operator<(const Corner& o) const { return v != o.v ? v < o.v : a < o.a; }
  };
  std::vector<Corner> corners;
  corners.reserve(3 * triangles.size());
  for (const auto& t : triangles)
    for (int i = 0; i < 3; ++i) corners.push_back({t[std::size_t(i)], t[std::size_t((i + 1) % 3)], t[std::size_t((i + 2) % 3)]});
  std::sort(corners.begin(), corners.end());
  std::size_t begin = 0;
  while (begin < corners.size()) {
    std::size_t end = begin;
    while (end < corners.size() && corners[end].v == corners[begin].v) ++end;
    const std::size_t fan = end - begin;
    DistinctId at = corners[begin].a;
    std::size_t steps = 0;
    do {
      const auto it = std::lower_bound(corners.begin() + long(begin), corners.begin() + long(end), Corner{corners[begin].v, at, 0});
      ASSERT_TRUE(it != corners.begin() + long(end) && it->a == at) << "vertex " << corners[begin].v << ": open fan";
      at = it->b;
      ++steps;
    } while (at != corners[begin].a && steps <= fan);
    ASSERT_EQ(steps, fan) << "the faces around vertex " << corners[begin].v << " form more than one fan";
    begin = end;
  }
}

TEST_P(EveryLevel, NeighboursAreTheCounterClockwiseRing) {
  const TetraGrid g(GetParam());
  std::vector<std::array<DistinctId, 3>> faces;
  for (const auto& t : g.triangles()) {
    // Each face in its three rotations, so (v, a, b) can be looked up from any vertex.
    faces.push_back({t[0], t[1], t[2]});
    faces.push_back({t[1], t[2], t[0]});
    faces.push_back({t[2], t[0], t[1]});
  }
  std::sort(faces.begin(), faces.end());
  int valence3 = 0;
  std::set<DistinctId> corners;
  for (const GridNode p : g.tetrahedronVertices()) corners.insert(g.distinctId(p));
  ASSERT_EQ(corners.size(), 4u);
  for (DistinctId v = 0; v < g.distinctNodeCount(); ++v) {
    const Neighbours ring = g.neighbours(v);
    ASSERT_TRUE(ring.count == 6 || ring.count == 3);
    if (ring.count == 3) {
      ++valence3;
      EXPECT_TRUE(corners.count(v)) << "vertex " << v << " has valence 3 but is not a tetrahedron vertex";
    }
    std::set<DistinctId> unique(ring.ids.begin(), ring.ids.begin() + ring.count);
    ASSERT_EQ(unique.size(), std::size_t(ring.count));
    ASSERT_FALSE(unique.count(v));
    for (int i = 0; i < ring.count; ++i) {
      const DistinctId a = ring.ids[std::size_t(i)];
      const DistinctId b = ring.ids[std::size_t((i + 1) % ring.count)];
      ASSERT_TRUE(std::binary_search(faces.begin(), faces.end(), std::array<DistinctId, 3>{v, a, b})) << "(" << v << ", " << a << ", " << b << ") is not a counter-clockwise face";
    }
  }
  EXPECT_EQ(valence3, 4);
}

TEST_P(EveryLevel, FacesAreTheCellsOfTheStrip) {
  const TetraGrid g(GetParam());
  for (FaceId f = 0; f < g.triangleCount(); f += 7) {
    const auto nodes = g.faceNodes(f);
    for (const auto& p : nodes) ASSERT_TRUE(g.contains(p));
    // Counter-clockwise in the plane: x = c + r/2, y = r sqrt(3)/2 (the factor does not change the sign).
    const double ax = nodes[1].c + nodes[1].r / 2.0 - (nodes[0].c + nodes[0].r / 2.0), ay = nodes[1].r - nodes[0].r;
    const double bx = nodes[2].c + nodes[2].r / 2.0 - (nodes[0].c + nodes[0].r / 2.0), by = nodes[2].r - nodes[0].r;
    ASSERT_GT(ax * by - ay * bx, 0);
  }
  EXPECT_THROW(g.faceNodes(FaceId(g.triangleCount())), std::out_of_range);
}

INSTANTIATE_TEST_SUITE_P(Levels1To9, EveryLevel, ::testing::Range(1, 10));

TEST(TetraGrid, RejectsLevelsOutsideOneToEleven) {
  EXPECT_THROW(TetraGrid(0), std::invalid_argument);
  EXPECT_THROW(TetraGrid(12), std::invalid_argument);
  EXPECT_THROW(TetraGrid(-3), std::invalid_argument);
  EXPECT_NO_THROW(TetraGrid(11));
  try {
    TetraGrid(12);
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("12"), std::string::npos) << e.what();
  }
}

TEST(TetraGrid, RejectsBadIds) {
  const TetraGrid g(3);
  EXPECT_THROW(g.canonicalNode(DistinctId(g.distinctNodeCount())), std::out_of_range);
  EXPECT_THROW(g.canonical({-1, 0}), std::out_of_range);
  EXPECT_THROW(g.canonical({0, 17}), std::out_of_range);
}

TEST(TetraGrid, LevelElevenWithoutTables) {
  // The largest level answers in O(1) per query, without building tables.
  const TetraGrid g(11);
  EXPECT_EQ(g.distinctNodeCount(), 2u * 2048 * 2048 + 2);
  const DistinctId last = DistinctId(g.distinctNodeCount() - 1);
  EXPECT_EQ(g.canonicalNode(last), (GridNode{2048, 2048}));
  EXPECT_EQ(g.distinctId(g.canonicalNode(last)), last);
  EXPECT_EQ(g.valence(last), 3);
}

}  // namespace
}  // namespace membrane::protocol
