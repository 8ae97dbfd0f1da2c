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

// FNV-1a over a field's 64-bit words.
std::uint64_t bitsHash(const GridField& f) {
  std::uint64_t h = 1469598103934665603ull;
  for (const double x : f.values()) {
    const auto w = std::bit_cast<std::uint64_t>(x);
    for (int b = 0; b < 8; ++b) {
      h ^= (w >> (8 * b)) & 0xff;
      h *= 1099511628211ull;
    }
  }
  return h;
}

// The subdivision's every bit, as the padded-copy Subdivider gave them (recorded on
// 2026-12-25 from commit f5ab102, before the row buffers and streaming stores): a random field
// per level and component count, its duplicates out of sync, through both corner rules.
// Level 9's output with 2 to 4 components is larger than a 32 MiB last-level cache, so on
// such a machine it is written with streaming stores; the next test forces both ways.
TEST(Butterfly, EveryBitAsRecorded) {
  struct Recorded {
    int level, components;
    CornerRule rule;
    std::uint64_t hash;
  };
  const Recorded recorded[] = {
      {1, 1, CornerRule::Zorin, 0x6cff25e0c00d8197ull},
      {1, 1, CornerRule::Paper, 0xd1e2e07ad80c8bf6ull},
      {1, 2, CornerRule::Zorin, 0x727205ff399c9410ull},
      {1, 2, CornerRule::Paper, 0xe19b2db8d72c918eull},
      {1, 3, CornerRule::Zorin, 0x6d41b0e9a33ed455ull},
      {1, 3, CornerRule::Paper, 0x5df48b40a949673cull},
      {1, 4, CornerRule::Zorin, 0xeb0d612ae63f02a0ull},
      {1, 4, CornerRule::Paper, 0x956bf0ee191bef68ull},
      {2, 1, CornerRule::Zorin, 0x81e5cc82e0f029ccull},
      {2, 1, CornerRule::Paper, 0xfd9e886e1a996e94ull},
      {2, 2, CornerRule::Zorin, 0xe4b8dc144e096ef1ull},
      {2, 2, CornerRule::Paper, 0x8db83c5876d4807full},
      {2, 3, CornerRule::Zorin, 0x3917b2651aaf1824ull},
      {2, 3, CornerRule::Paper, 0xaf0304ba664e8e9eull},
      {2, 4, CornerRule::Zorin, 0x1838ecbaa8429dccull},
      {2, 4, CornerRule::Paper, 0xe837ad8fb6dfa01aull},
      {3, 1, CornerRule::Zorin, 0x5bcb191e6e59a6e7ull},
      {3, 1, CornerRule::Paper, 0xe96ec52c906f6707ull},
      {3, 2, CornerRule::Zorin, 0x0e4a282b8df99d81ull},
      {3, 2, CornerRule::Paper, 0x7568a977055063e5ull},
      {3, 3, CornerRule::Zorin, 0x5ec6071541aaf05dull},
      {3, 3, CornerRule::Paper, 0xa08bf9e5ce960752ull},
      {3, 4, CornerRule::Zorin, 0x4e1457b204ebe871ull},
      {3, 4, CornerRule::Paper, 0x193b2ba9578938b0ull},
      {4, 1, CornerRule::Zorin, 0x75e7cc7c395a6dd8ull},
      {4, 1, CornerRule::Paper, 0xcd36e940b37565d9ull},
      {4, 2, CornerRule::Zorin, 0x85eac3083a75b472ull},
      {4, 2, CornerRule::Paper, 0xe6f82caf66a05921ull},
      {4, 3, CornerRule::Zorin, 0xe10e8e01e150b9e2ull},
      {4, 3, CornerRule::Paper, 0x24e9d129b4180ddbull},
      {4, 4, CornerRule::Zorin, 0x6700350a3b629f16ull},
      {4, 4, CornerRule::Paper, 0x6ef5f794a911c099ull},
      {5, 1, CornerRule::Zorin, 0xa799b507d19e765eull},
      {5, 1, CornerRule::Paper, 0x880b79f70e023b4full},
      {5, 2, CornerRule::Zorin, 0x4b12990cb2d3bc89ull},
      {5, 2, CornerRule::Paper, 0xc717fdf68ae0a70full},
      {5, 3, CornerRule::Zorin, 0x2cd6baba84b72395ull},
      {5, 3, CornerRule::Paper, 0x46271b856fdbde8cull},
      {5, 4, CornerRule::Zorin, 0xab42345479e85d63ull},
      {5, 4, CornerRule::Paper, 0x58ead1b2b5ab1b42ull},
      {6, 1, CornerRule::Zorin, 0x7292d051ff67137aull},
      {6, 1, CornerRule::Paper, 0xde654077eaa0c375ull},
      {6, 2, CornerRule::Zorin, 0xac0e6895e1591c9dull},
      {6, 2, CornerRule::Paper, 0x5082ce0d72d09e8cull},
      {6, 3, CornerRule::Zorin, 0xa767ef647d4ceb05ull},
      {6, 3, CornerRule::Paper, 0xc09e2bfb388edceaull},
      {6, 4, CornerRule::Zorin, 0x660c58edc03b39f6ull},
      {6, 4, CornerRule::Paper, 0xa1e0614e93936f55ull},
      {7, 1, CornerRule::Zorin, 0x6ac6ed783f1db8d8ull},
      {7, 1, CornerRule::Paper, 0x6cd32ed7724d9b8full},
      {7, 2, CornerRule::Zorin, 0xb9a18b8cb3e6242dull},
      {7, 2, CornerRule::Paper, 0xaf70e45be6b341a5ull},
      {7, 3, CornerRule::Zorin, 0xd045a92217d41020ull},
      {7, 3, CornerRule::Paper, 0xc912873a3f8c7cb0ull},
      {7, 4, CornerRule::Zorin, 0x9c109f2153816ed3ull},
      {7, 4, CornerRule::Paper, 0x65701154b495061cull},
      {8, 1, CornerRule::Zorin, 0xfc65f55f5362555bull},
      {8, 1, CornerRule::Paper, 0xe176b2484e31db20ull},
      {8, 2, CornerRule::Zorin, 0xf4ca72feb423190eull},
      {8, 2, CornerRule::Paper, 0x63fd98939be02556ull},
      {8, 3, CornerRule::Zorin, 0x6e9f4a1bd20f91b8ull},
      {8, 3, CornerRule::Paper, 0xce27c882c5cbca9aull},
      {8, 4, CornerRule::Zorin, 0xa51d11d9e76d380cull},
      {8, 4, CornerRule::Paper, 0xa04b94a8b6fddc6full},
      {9, 1, CornerRule::Zorin, 0x501132f17ad5bec6ull},
      {9, 1, CornerRule::Paper, 0x9fe95e065072c5c7ull},
      {9, 2, CornerRule::Zorin, 0x2c85065c3c34af74ull},
      {9, 2, CornerRule::Paper, 0x35f3211eeb75040bull},
      {9, 3, CornerRule::Zorin, 0x3d3e89510945f7feull},
      {9, 3, CornerRule::Paper, 0x15299bcd2f545927ull},
      {9, 4, CornerRule::Zorin, 0xe3a656d2fe843272ull},
      {9, 4, CornerRule::Paper, 0xd7c7e7a41e442604ull},
  };
  for (const Recorded& r : recorded) {
    GridField in(r.level, r.components);
    std::mt19937_64 rng(77u + unsigned(r.level * 10 + r.components));
    std::uniform_real_distribution<double> u(-1, 1);
    for (double& x : in.values()) x = u(rng);  // duplicates deliberately out of sync
    GridField out(r.level + 1, r.components);
    Subdivider(r.level, r.components, r.rule).apply(in, out);
    EXPECT_EQ(bitsHash(out), r.hash) << "level " << r.level << ", " << r.components << " components, corner " << toString(r.rule);
  }
}

TEST(Butterfly, StreamingAndCachedStoresWriteTheSameBits) {
  for (int level = 1; level <= 7; ++level) {
    for (int components = 1; components <= 4; ++components) {
      const GridField in = randomField(level, components, 6000u + unsigned(level * 10 + components));
      Subdivider cached(level, components), streaming(level, components);
      cached.setOutputStores(OutputStores::Cached);
      streaming.setOutputStores(OutputStores::Streaming);
      EXPECT_FALSE(cached.streamsOutput());
      EXPECT_TRUE(streaming.streamsOutput());
      GridField a(level + 1, components), b(level + 1, components);
      for (double& x : b.values()) x = 7.0;  // every value must be written
      cached.apply(in, a);
      streaming.apply(in, b);
      for (std::size_t i = 0; i < a.values().size(); ++i) {
        ASSERT_TRUE(sameBits(a.values()[i], b.values()[i])) << "level " << level << ", " << components << " components, value " << i;
      }
    }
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
