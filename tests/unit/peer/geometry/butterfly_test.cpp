// Butterfly subdivision on the grid: interpolation, seams, linearity, convergence.
// Agreement with an independent implementation (OpenMesh) is butterfly_reference_test.cpp.
#include "membrane/geometry/butterfly.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>

#include "membrane/geometry/sphere.hpp"
#include "membrane/geometry/surface.hpp"

namespace membrane::geometry {
namespace {

using protocol::GridNode;

// A field with independent random values at the canonical nodes, duplicates in sync.
GridField randomField(int level, int components, unsigned seed) {
  GridField f(level, components);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (double& x : f.values()) x = u(rng);
  f.syncDuplicates();
  return f;
}

bool sameBits(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

struct Case {
  int level;
  CornerRule rule;
  friend void PrintTo(const Case& c, std::ostream* os) { *os << "level " << c.level << ", corner " << toString(c.rule); }
};
class EveryLevelAndRule : public ::testing::TestWithParam<Case> {};

TEST_P(EveryLevelAndRule, OldNodesUnchangedBitForBit) {
  const auto [level, rule] = GetParam();
  const GridField in = randomField(level, 3, 1000u + unsigned(level));
  const GridField out = subdivide(in, rule);
  const auto& g = in.grid();
  for (int r = 0; r <= g.n(); ++r)
    for (int c = 0; c <= 2 * g.n(); ++c)
      for (int k = 0; k < 3; ++k) ASSERT_TRUE(sameBits(out.at(GridNode{2 * r, 2 * c})[k], in.at(GridNode{r, c})[k])) << r << ", " << c;
}

TEST_P(EveryLevelAndRule, DuplicatesEqualAfterSubdivision) {
  const auto [level, rule] = GetParam();
  GridField in = randomField(level, 3, 2000u + unsigned(level));
  EXPECT_EQ(subdivide(in, rule).maxDuplicateMismatch(), 0.0);
  // Out-of-sync duplicates in the input are ignored: canonical values are what count.
  const GridField reference = subdivide(in, rule);
  for (const auto& [duplicate, canonical] : in.grid().duplicates()) in.values()[duplicate * 3] += 1.0;
  const GridField fromUnsynced = subdivide(in, rule);
  for (std::size_t i = 0; i < reference.values().size(); ++i) ASSERT_TRUE(sameBits(reference.values()[i], fromUnsynced.values()[i]));
}

TEST_P(EveryLevelAndRule, ComponentsAreIndependent) {
  // The 3-component pass equals three scalar passes, bit for bit (and 2 + 1, and 4 with a spare).
  const auto [level, rule] = GetParam();
  const GridField xyz = randomField(level, 3, 3000u + unsigned(level));
  const GridField out3 = subdivide(xyz, rule);
  GridField four(level, 4), two(level, 2);
  for (std::size_t i = 0; i < xyz.grid().gridNodeCount(); ++i) {
    for (int k = 0; k < 3; ++k) four.values()[i * 4 + std::size_t(k)] = xyz.values()[i * 3 + std::size_t(k)];
    four.values()[i * 4 + 3] = 0.5;
    for (int k = 0; k < 2; ++k) two.values()[i * 2 + std::size_t(k)] = xyz.values()[i * 3 + std::size_t(k)];
  }
  const GridField out4 = subdivide(four, rule);
  const GridField out2 = subdivide(two, rule);
  for (int k = 0; k < 3; ++k) {
    GridField scalar(level, 1);
    for (std::size_t i = 0; i < xyz.grid().gridNodeCount(); ++i) scalar.values()[i] = xyz.values()[i * 3 + std::size_t(k)];
    const GridField out1 = subdivide(scalar, rule);
    for (std::size_t i = 0; i < out1.values().size(); ++i) {
      ASSERT_TRUE(sameBits(out1.values()[i], out3.values()[i * 3 + std::size_t(k)])) << "component " << k << ", node " << i;
      ASSERT_TRUE(sameBits(out1.values()[i], out4.values()[i * 4 + std::size_t(k)]));
      if (k < 2) {
        ASSERT_TRUE(sameBits(out1.values()[i], out2.values()[i * 2 + std::size_t(k)]));
      }
    }
  }
  for (std::size_t i = 0; i < out4.grid().gridNodeCount(); ++i) ASSERT_NEAR(out4.values()[i * 4 + 3], 0.5, 1e-15);
}

TEST_P(EveryLevelAndRule, AffineInvariant) {
  // Weights sum to one and the scheme is linear: subdividing A p + t gives A S(p) + t.
  const auto [level, rule] = GetParam();
  const GridField p = randomField(level, 3, 4000u + unsigned(level));
  const double A[3][3] = {{0.8, -0.3, 0.1}, {0.2, 1.4, -0.5}, {-0.7, 0.05, 0.9}};
  const double t[3] = {3.0, -2.0, 0.25};
  GridField q(level, 3);
  for (std::size_t i = 0; i < p.grid().gridNodeCount(); ++i)
    for (int a = 0; a < 3; ++a) {
      double s = t[a];
      for (int b = 0; b < 3; ++b) s += A[a][b] * p.values()[i * 3 + std::size_t(b)];
      q.values()[i * 3 + std::size_t(a)] = s;
    }
  const GridField sp = subdivide(p, rule), sq = subdivide(q, rule);
  for (std::size_t i = 0; i < sp.grid().gridNodeCount(); ++i)
    for (int a = 0; a < 3; ++a) {
      double s = t[a];
      for (int b = 0; b < 3; ++b) s += A[a][b] * sp.values()[i * 3 + std::size_t(b)];
      ASSERT_NEAR(sq.values()[i * 3 + std::size_t(a)], s, 1e-12);
    }
}

std::vector<Case> allCases() {
  std::vector<Case> cases;
  for (int level = 1; level <= 8; ++level) {
    cases.push_back({level, CornerRule::Zorin});
    cases.push_back({level, CornerRule::Paper});
  }
  return cases;
}
INSTANTIATE_TEST_SUITE_P(Levels1To8, EveryLevelAndRule, ::testing::ValuesIn(allCases()),
                         [](const auto& info) {
                           return "level" + std::to_string(info.param.level) + "_" + std::string(toString(info.param.rule));
                         });

TEST(Butterfly, RulesDifferOnlyOnTheTwelveCornerEdges) {
  for (int level = 1; level <= 6; ++level) {
    const GridField in = randomField(level, 1, 5000u + unsigned(level));
    const GridField zorin = subdivide(in, CornerRule::Zorin), paper = subdivide(in, CornerRule::Paper);
    const auto& fine = zorin.grid();
    std::size_t differing = 0;
    for (protocol::DistinctId id = 0; id < fine.distinctNodeCount(); ++id) {
      const GridNode p = fine.canonicalNode(id);
      if (sameBits(zorin.at(p)[0], paper.at(p)[0])) continue;
      ++differing;
      // It must be the midpoint of an edge at a tetrahedron vertex: a fine neighbour of a corner.
      bool nextToCorner = false;
      for (const GridNode v : fine.tetrahedronVertices()) {
        const auto ring = fine.neighbours(fine.distinctId(v));
        for (int i = 0; i < ring.count; ++i) nextToCorner |= ring.ids[std::size_t(i)] == id;
      }
      EXPECT_TRUE(nextToCorner) << "level " << level << ": node (" << p.r << ", " << p.c << ") differs";
    }
    EXPECT_EQ(differing, 12u) << "level " << level;
  }
}

TEST(Butterfly, RejectsMismatchedFields) {
  Subdivider s(4, 3);
  GridField in(4, 3), wrongLevel(6, 3), wrongComponents(5, 1), out(5, 3);
  EXPECT_THROW(s.apply(in, wrongLevel), std::invalid_argument);
  EXPECT_THROW(s.apply(in, wrongComponents), std::invalid_argument);
  EXPECT_THROW(s.apply(wrongLevel, out), std::invalid_argument);
  EXPECT_THROW(Subdivider(protocol::kMaxLevel, 3), std::invalid_argument);
  EXPECT_THROW(protocol::parseCornerRule("loop"), std::invalid_argument);
  EXPECT_EQ(protocol::parseCornerRule("paper"), CornerRule::Paper);
  EXPECT_THROW(subdivideTo(in, 3), std::invalid_argument);
}

// Repeated subdivision of the sphere converges: the detail added at each level (largest
// distance of a new node from its edge's midpoint) shrinks at every step from level 3 to 9.
// Prints, per level and rule, the detail, the corner figures and the shortest edges.
TEST(Butterfly, RepeatedSubdivisionOfTheSphereConverges) {
  for (const CornerRule rule : {CornerRule::Zorin, CornerRule::Paper}) {
    GridField coarse = spherePositions(3);
    double previousDetail = INFINITY;
    double previousCornerEdge = cornerFigures(coarse).shortestCornerEdge;
    double previousAngle = cornerFigures(coarse).maxCornerEdgeAngle;
    std::printf("corner=%s level detail detail_ratio corner_edge_angle corner_spread shortest_edge corner_edge_ratio\n",
                std::string(toString(rule)).c_str());
    for (int level = 4; level <= 9; ++level) {
      GridField fine = subdivide(coarse, rule);
      const double detail = largestDetail(coarse, fine);
      const CornerFigures f = cornerFigures(fine);
      std::printf("corner=%s %5d %.3e %.3f %.4f %.4f %.3e %.3f\n", std::string(toString(rule)).c_str(), level, detail,
                  std::isinf(previousDetail) ? NAN : detail / previousDetail, f.maxCornerEdgeAngle, f.maxCornerSpread, f.shortestEdge,
                  f.shortestCornerEdge / previousCornerEdge);
      EXPECT_LT(detail, previousDetail) << "level " << level << ", corner rule " << toString(rule);
      const double edgeRatio = f.shortestCornerEdge / previousCornerEdge;
      if (rule == CornerRule::Zorin) {
        // Smooth at valence 3: the faces on a corner edge flatten out (the angle halves each
        // level) and corner edges halve like every other edge.
        EXPECT_LT(f.maxCornerEdgeAngle, previousAngle) << "level " << level;
        EXPECT_NEAR(edgeRatio, 0.5, 0.05) << "level " << level;
      } else {
        // The paper's duplicated edges: a crease grows at the corners and their edges shrink
        // about 0.3x a level, as measured when the default was chosen.
        EXPECT_GT(f.maxCornerEdgeAngle, previousAngle) << "level " << level;
        EXPECT_LT(edgeRatio, 0.4) << "level " << level;
      }
      previousAngle = f.maxCornerEdgeAngle;
      EXPECT_GT(signedVolume(fine), 0);
      previousDetail = detail;
      previousCornerEdge = f.shortestCornerEdge;
      coarse = std::move(fine);
    }
  }
}

}  // namespace
}  // namespace membrane::geometry
