// The partition planner's contract (every tile to one actor, points of interest kept, balance,
// few fragments, figures that evaluate() confirms, determinism) and its quality against
// partitions known to be good: the tetrahedron's waists.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "membrane/planner/partition_planner.hpp"
#include "membrane/planner/tile_graph.hpp"
#include "membrane/protocol/partition.hpp"
#include "membrane/protocol/tiles.hpp"

namespace {

using membrane::planner::evaluate;
using membrane::planner::kMaxImbalance;
using membrane::planner::PartitionPlanner;
using membrane::planner::PointOfInterest;
using membrane::protocol::FaceId;
using membrane::protocol::PartitionPlan;
using membrane::protocol::PeerId;

std::vector<int> partsOf(const PartitionPlan& plan) {
  std::vector<int> part;
  for (const PeerId owner : plan.owners)
    part.push_back(int(std::lower_bound(plan.actors.begin(), plan.actors.end(), owner) - plan.actors.begin()));
  return part;
}

// A face at the centre of cell (r, c) of the level's grid.
PointOfInterest at(int level, int r, int c) {
  return {level, FaceId(2 * (std::uint64_t(r) * (std::uint64_t(2) << level) + std::uint64_t(c)))};
}

// Checks what every plan promises; returns the plan's figures for more.
void checkPlan(const PartitionPlanner& planner, const std::vector<PeerId>& actors,
               const std::vector<PointOfInterest>& interests, const PartitionPlan& plan) {
  const auto& g = planner.graph();
  std::vector<PeerId> sorted = actors;
  std::sort(sorted.begin(), sorted.end());
  ASSERT_EQ(plan.actors, sorted);
  EXPECT_EQ(plan.level, planner.level());
  EXPECT_EQ(plan.tileDepth, membrane::protocol::planningTileDepth(planner.level()));
  ASSERT_EQ(plan.owners.size(), g.tileCount());
  for (const PeerId owner : plan.owners) ASSERT_TRUE(std::binary_search(sorted.begin(), sorted.end(), owner));
  EXPECT_GT(plan.planningMs, 0);

  const int k = int(actors.size());
  EXPECT_EQ(plan.figures, evaluate(g, partsOf(plan), k));
  // The point-of-interest tile goes to its actor; a tile two actors share, to the lower id.
  for (std::size_t a = 0; a < interests.size(); ++a) {
    const std::uint32_t tile = planner.tileOf(interests[a]);
    PeerId expected = actors[a];
    for (std::size_t b = 0; b < interests.size(); ++b)
      if (planner.tileOf(interests[b]) == tile) expected = std::min(expected, actors[b]);
    EXPECT_EQ(plan.owners[tile], expected) << "actor " << actors[a] << "'s tile " << tile;
  }
  // Balance: the target where there are tiles enough; else within one tile of the mean.
  const double mean = double(g.totalWeight()) / k;
  const double maxTile = *std::max_element(g.weight.begin(), g.weight.end());
  if (g.tileCount() >= 16 * std::size_t(k)) {
    EXPECT_LE(plan.figures.imbalance, kMaxImbalance);
  } else {
    EXPECT_LE(plan.figures.imbalance, std::max(kMaxImbalance, maxTile / mean));
  }
  // Fragments only where a point of interest forces one: each piece of an actor's tiles but
  // the heaviest holds that actor's point-of-interest tile.
  std::vector<int> piece(g.tileCount(), -1);
  for (std::uint32_t start = 0; start < g.tileCount(); ++start) {
    if (piece[start] >= 0) continue;
    std::vector<std::uint32_t> members{start};
    piece[start] = int(start);
    for (std::size_t h = 0; h < members.size(); ++h)
      for (std::uint32_t e = g.offsets[members[h]]; e < g.offsets[members[h] + 1]; ++e) {
        const std::uint32_t u = g.neighbours[e];
        if (piece[u] < 0 && plan.owners[u] == plan.owners[start]) {
          piece[u] = int(start);
          members.push_back(u);
        }
      }
  }
  std::map<PeerId, std::map<int, double>> pieceWeights;  // actor -> piece -> nodes
  for (std::uint32_t t = 0; t < g.tileCount(); ++t) pieceWeights[plan.owners[t]][piece[t]] += g.weight[t];
  for (const auto& [actor, pieces] : pieceWeights) {
    const auto heaviest = std::max_element(pieces.begin(), pieces.end(),
                                           [](const auto& a, const auto& b) { return a.second < b.second; });
    for (const auto& [id, weight] : pieces) {
      if (id == heaviest->first) continue;
      bool holdsInterest = false;
      for (std::size_t a = 0; a < interests.size(); ++a)
        holdsInterest = holdsInterest || (actors[a] == actor && piece[planner.tileOf(interests[a])] == id);
      EXPECT_TRUE(holdsInterest) << "actor " << actor << " has a piece of " << weight << " nodes without reason";
    }
  }
  if (k == 1) {
    EXPECT_EQ(plan.figures.cutEdges, 0u);
  }
  if (k > 1) {
    EXPECT_GT(plan.figures.cutEdges, 0u);
  }
}

TEST(PartitionPlanner, GraphIsThePlanningDepthsTileGraph) {
  for (int level : {1, 3, 4, 7}) {
    const PartitionPlanner planner(level);
    EXPECT_EQ(planner.tileDepth(), membrane::protocol::planningTileDepth(level));
    EXPECT_EQ(planner.graph(), membrane::planner::buildTileGraph(level, planner.tileDepth()));
  }
}

TEST(PartitionPlanner, PlansKeepTheirPromisesAtLevelsFourToNine) {
  std::mt19937 random(2024);
  for (int level = 4; level <= 9; ++level) {
    const PartitionPlanner planner(level);
    for (int k = 1; k <= 8; ++k) {
      for (int trial = 0; trial < 3; ++trial) {
        SCOPED_TRACE("level " + std::to_string(level) + ", " + std::to_string(k) + " actors, trial " +
                     std::to_string(trial));
        // Peer ids out of order; points of interest on random faces of random levels.
        std::vector<PeerId> actors;
        std::vector<PointOfInterest> interests;
        for (int a = 0; a < k; ++a) {
          actors.push_back(PeerId(100 - 7 * a + trial));
          const int poiLevel = 3 + int(random() % 7);
          interests.push_back({poiLevel, FaceId(random() % (std::uint64_t(4) << (2 * poiLevel)))});
        }
        const PartitionPlan plan = planner.plan(actors, interests);
        checkPlan(planner, actors, interests, plan);
        EXPECT_LE(plan.figures.fragments, std::size_t(k) / 2);
      }
    }
  }
}

TEST(PartitionPlanner, TinyLevelsWithMoreActorsThanTiles) {
  // Levels 1 to 3 plan whole blocks (two tiles): some actors get nothing, every tile an owner.
  for (int level = 1; level <= 3; ++level) {
    const PartitionPlanner planner(level);
    ASSERT_EQ(planner.graph().tileCount(), 2u);
    for (int k = 1; k <= 5; ++k) {
      SCOPED_TRACE("level " + std::to_string(level) + ", " + std::to_string(k) + " actors");
      std::vector<PeerId> actors;
      std::vector<PointOfInterest> interests;
      for (int a = 0; a < k; ++a) {
        actors.push_back(PeerId(a + 1));
        interests.push_back({level, FaceId((std::uint64_t(a) * 7) % (std::uint64_t(4) << (2 * level)))});
      }
      checkPlan(planner, actors, interests, planner.plan(actors, interests));
    }
  }
}

TEST(PartitionPlanner, IsDeterministicAndIgnoresTheActorsOrder) {
  const PartitionPlanner planner(8);
  const std::vector<PeerId> actors{5, 2, 9, 4};
  const std::vector<PointOfInterest> interests{{8, 100}, {6, 9000}, {8, 200000}, {7, 40000}};
  const PartitionPlan first = planner.plan(actors, interests);
  const PartitionPlan again = planner.plan(actors, interests);
  EXPECT_EQ(first.owners, again.owners);
  EXPECT_EQ(first.figures, again.figures);
  const std::vector<PeerId> reversed(actors.rbegin(), actors.rend());
  const std::vector<PointOfInterest> reversedInterests(interests.rbegin(), interests.rend());
  const PartitionPlan other = planner.plan(reversed, reversedInterests);
  EXPECT_EQ(first.owners, other.owners);
  EXPECT_EQ(PartitionPlanner(8).plan(actors, interests).owners, first.owners);
  EXPECT_EQ(membrane::planner::planPartition(8, actors, interests).owners, first.owners);
}

TEST(PartitionPlanner, NoActorsOneActorAndNoInterests) {
  const PartitionPlanner planner(6);
  const PartitionPlan none = planner.plan({}, {});
  EXPECT_TRUE(none.actors.empty());
  EXPECT_TRUE(none.owners.empty());
  EXPECT_EQ(none.figures, membrane::protocol::PartitionFigures{});
  EXPECT_EQ(none.level, 6);
  EXPECT_EQ(none.tileDepth, 3);

  const std::vector<PeerId> one{42};
  const PartitionPlan single = planner.plan(one, std::vector<PointOfInterest>{{6, 77}});
  EXPECT_EQ(single.owners, std::vector<PeerId>(planner.graph().tileCount(), 42));
  EXPECT_EQ(single.figures.cutEdges, 0u);
  EXPECT_EQ(single.figures.fragments, 0u);
  EXPECT_DOUBLE_EQ(single.figures.imbalance, 0.0);

  const std::vector<PeerId> three{3, 1, 2};
  const PartitionPlan spread = planner.plan(three, {});
  checkPlan(planner, three, {}, spread);
  EXPECT_EQ(spread.figures.fragments, 0u);
}

TEST(PartitionPlanner, SharedPointOfInterestGoesToTheLowerId) {
  const PartitionPlanner planner(7);
  const std::vector<PeerId> actors{8, 3};
  const std::vector<PointOfInterest> interests{{7, 5000}, {7, 5000}};
  const PartitionPlan plan = planner.plan(actors, interests);
  checkPlan(planner, actors, interests, plan);
  EXPECT_EQ(plan.owners[planner.tileOf(interests[0])], 3u);
}

TEST(PartitionPlanner, PlansRoundTripThroughJson) {
  const PartitionPlanner planner(7);
  const std::vector<PeerId> actors{4, 11, 6};
  PartitionPlan plan = planner.plan(actors, std::vector<PointOfInterest>{{7, 10}, {7, 60000}, {5, 3000}});
  plan.version = 3;
  EXPECT_EQ(membrane::protocol::partitionPlanFromJson(membrane::protocol::toJson(plan)), plan);
}

// Quality against the tetrahedron's waists, loops of length 2N halving the surface: between
// the grid's rows < N/2 and >= N/2, and between columns [N/2, 3N/2) and the rest. Cutting along
// one crosses 4N grid edges (two per unit of length).
TEST(PartitionPlanner, CutsCloseToTheWaists) {
  for (int level = 6; level <= 9; ++level) {
    const PartitionPlanner planner(level);
    const auto& g = planner.graph();
    const int n = 1 << level;
    const membrane::protocol::TileTree tree{membrane::protocol::TetraGrid(level)};
    std::vector<int> halves(g.tileCount()), quarters(g.tileCount());
    for (std::size_t i = 0; i < g.tileCount(); ++i) {
      const auto range = tree.range(g.tiles[i]);
      const bool low = range.upperLeft.r < n / 2;
      const bool middle = range.upperLeft.c >= n / 2 && range.upperLeft.c < 3 * n / 2;
      halves[i] = low ? 0 : 1;
      quarters[i] = (low ? 0 : 1) + (middle ? 2 : 0);
    }
    const auto halvesCut = evaluate(g, halves, 2).cutEdges;
    const auto quartersCut = evaluate(g, quarters, 4).cutEdges;
    EXPECT_EQ(halvesCut, std::size_t(4 * n));
    EXPECT_EQ(quartersCut, std::size_t(8 * n));

    SCOPED_TRACE("level " + std::to_string(level));
    const std::vector<PeerId> two{1, 2};
    const std::vector<PointOfInterest> twoInterests{at(level, n / 4, n / 2), at(level, 3 * n / 4, 3 * n / 2)};
    const PartitionPlan halvesPlan = planner.plan(two, twoInterests);
    checkPlan(planner, two, twoInterests, halvesPlan);
    EXPECT_LE(double(halvesPlan.figures.cutEdges), 1.1 * double(halvesCut));
    EXPECT_EQ(halvesPlan.figures.fragments, 0u);

    const std::vector<PeerId> four{1, 2, 3, 4};
    const std::vector<PointOfInterest> fourInterests{at(level, n / 4, n / 4), at(level, 3 * n / 4, n / 4),
                                                     at(level, n / 4, n), at(level, 3 * n / 4, n)};
    const PartitionPlan quartersPlan = planner.plan(four, fourInterests);
    checkPlan(planner, four, fourInterests, quartersPlan);
    EXPECT_LE(double(quartersPlan.figures.cutEdges), 1.3 * double(quartersCut));
    EXPECT_EQ(quartersPlan.figures.fragments, 0u);
  }
}

TEST(PartitionPlanner, RejectsBadInput) {
  EXPECT_THROW(PartitionPlanner(0), std::invalid_argument);
  EXPECT_THROW(PartitionPlanner(12), std::invalid_argument);
  const PartitionPlanner planner(5);
  const std::vector<PeerId> withZero{1, 0};
  EXPECT_THROW(planner.plan(withZero, {}), std::invalid_argument);
  const std::vector<PeerId> twice{4, 2, 4};
  EXPECT_THROW(planner.plan(twice, {}), std::invalid_argument);
  const std::vector<PeerId> two{1, 2};
  EXPECT_THROW(planner.plan(two, std::vector<PointOfInterest>{{5, 0}}), std::invalid_argument);
  try {
    planner.plan(two, std::vector<PointOfInterest>{{5, 0}, {5, 4096}});
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("actor 2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("face 4096"), std::string::npos) << e.what();
  }
  EXPECT_THROW(planner.plan(two, std::vector<PointOfInterest>{{0, 0}, {5, 1}}), std::invalid_argument);
  EXPECT_THROW(planner.tileOf({13, 0}), std::invalid_argument);
}

}  // namespace
