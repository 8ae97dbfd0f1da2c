// The tile graph against counts made from the grid's triangles (not its neighbour lists), and
// evaluate() against a brute-force count over grid edges.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <numeric>
#include <random>
#include <set>
#include <stdexcept>
#include <utility>
#include <vector>

#include "membrane/planner/tile_graph.hpp"
#include "membrane/protocol/tetra_grid.hpp"
#include "membrane/protocol/tiles.hpp"

namespace {

using membrane::planner::buildTileGraph;
using membrane::planner::evaluate;
using membrane::planner::TileGraph;
using membrane::protocol::DistinctId;
using membrane::protocol::TetraGrid;
using membrane::protocol::TileTree;

// Tile index (tilesAtDepth order) of the tile owning each distinct node, by TileTree::ownerAt.
std::vector<std::uint32_t> ownerTiles(const TetraGrid& grid, int depth) {
  const TileTree tree(grid);
  const auto tiles = tree.tilesAtDepth(depth);
  std::vector<std::uint32_t> owner(grid.distinctNodeCount());
  for (DistinctId v = 0; v < owner.size(); ++v) {
    const auto t = tree.ownerAt(depth, v);
    owner[v] = std::uint32_t(std::find(tiles.begin(), tiles.end(), t) - tiles.begin());
  }
  return owner;
}

// Every grid edge of the closed surface once, from the triangles: each edge borders two of them.
std::vector<std::pair<DistinctId, DistinctId>> gridEdges(const TetraGrid& grid) {
  std::map<std::pair<DistinctId, DistinctId>, int> seen;
  for (const auto& t : grid.triangles())
    for (int k = 0; k < 3; ++k) {
      const DistinctId a = t[std::size_t(k)], b = t[std::size_t((k + 1) % 3)];
      ++seen[{std::min(a, b), std::max(a, b)}];
    }
  std::vector<std::pair<DistinctId, DistinctId>> edges;
  for (const auto& [edge, count] : seen) {
    EXPECT_EQ(count, 2) << "edge " << edge.first << "-" << edge.second;
    edges.push_back(edge);
  }
  return edges;
}

TEST(TileGraph, MatchesCountsFromTheTriangles) {
  for (int level = 1; level <= 6; ++level) {
    const TetraGrid grid(level);
    const auto edges = gridEdges(grid);
    const std::size_t n = std::size_t(grid.n());
    ASSERT_EQ(edges.size(), 6 * n * n) << "level " << level;
    for (int depth = 0; depth <= level; ++depth) {
      SCOPED_TRACE("level " + std::to_string(level) + " depth " + std::to_string(depth));
      const TileGraph g = buildTileGraph(level, depth);
      const TileTree tree(grid);
      ASSERT_EQ(g.tiles, tree.tilesAtDepth(depth));
      ASSERT_EQ(g.weight.size(), g.tiles.size());
      ASSERT_EQ(g.offsets.size(), g.tiles.size() + 1);
      EXPECT_EQ(g.totalWeight(), 2 * n * n + 2);
      for (std::size_t i = 0; i < g.tiles.size(); ++i) EXPECT_EQ(g.weight[i], tree.ownedNodeCount(g.tiles[i]));

      const auto owner = ownerTiles(grid, depth);
      std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> between;
      std::vector<std::uint32_t> inside(g.tiles.size(), 0);
      for (const auto& [a, b] : edges) {
        if (owner[a] == owner[b]) {
          ++inside[owner[a]];
        } else {
          ++between[{owner[a], owner[b]}];
          ++between[{owner[b], owner[a]}];
        }
      }
      EXPECT_EQ(g.internalEdges, inside);
      std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> stored;
      std::uint64_t sum = 0;
      for (std::uint32_t i = 0; i < g.tiles.size(); ++i) {
        for (std::uint32_t e = g.offsets[i]; e < g.offsets[i + 1]; ++e) {
          EXPECT_NE(g.neighbours[e], i) << "self loop";
          if (e > g.offsets[i]) {
            EXPECT_LT(g.neighbours[e - 1], g.neighbours[e]) << "neighbours not increasing";
          }
          EXPECT_GT(g.edgeWeight[e], 0u);
          stored[{i, g.neighbours[e]}] = g.edgeWeight[e];
          sum += g.edgeWeight[e];
        }
      }
      EXPECT_EQ(stored, between);  // includes symmetry: between holds both directions
      EXPECT_EQ(sum / 2 + std::accumulate(inside.begin(), inside.end(), std::uint64_t(0)), 6 * n * n);
    }
  }
}

TEST(TileGraph, PlanningDepthAtLevelNine) {
  const TileGraph g = buildTileGraph(9, 6);
  ASSERT_EQ(g.tileCount(), 8192u);
  EXPECT_EQ(g.totalWeight(), 2u * 512 * 512 + 2);
  std::uint64_t cross = 0;
  for (const auto w : g.edgeWeight) cross += w;
  EXPECT_EQ(cross / 2 + std::accumulate(g.internalEdges.begin(), g.internalEdges.end(), std::uint64_t(0)),
            6u * 512 * 512);
  // Symmetry, by binary search in the other end's sorted list.
  for (std::uint32_t i = 0; i < g.tileCount(); ++i) {
    for (std::uint32_t e = g.offsets[i]; e < g.offsets[i + 1]; ++e) {
      const std::uint32_t j = g.neighbours[e];
      const auto first = g.neighbours.begin() + g.offsets[j], last = g.neighbours.begin() + g.offsets[j + 1];
      const auto at = std::lower_bound(first, last, i);
      ASSERT_TRUE(at != last && *at == i) << i << " -> " << j;
      EXPECT_EQ(g.edgeWeight[std::size_t(at - g.neighbours.begin())], g.edgeWeight[e]);
    }
  }
}

TEST(TileGraph, ParentGraphEqualsTheGraphOneDepthUp) {
  for (int level : {1, 3, 5, 7}) {
    for (int depth = 1; depth <= std::min(level, 5); ++depth) {
      const TileGraph fine = buildTileGraph(level, depth);
      EXPECT_EQ(membrane::planner::parentGraph(fine), buildTileGraph(level, depth - 1))
          << "level " << level << " depth " << depth;
      const auto parents = membrane::planner::parentIndices(fine);
      const TileTree tree{TetraGrid(level)};
      const auto coarseTiles = tree.tilesAtDepth(depth - 1);
      for (std::size_t i = 0; i < fine.tileCount(); ++i)
        EXPECT_EQ(coarseTiles[parents[i]], *tree.parent(fine.tiles[i]));
    }
  }
}

TEST(TileGraph, IndexOfFollowsTilesAtDepth) {
  const TileGraph g = buildTileGraph(5, 2);
  for (std::uint32_t i = 0; i < g.tileCount(); ++i) EXPECT_EQ(g.indexOf(g.tiles[i]), i);
  EXPECT_THROW(g.indexOf({0, 3, 0, 0}), std::invalid_argument);
  EXPECT_THROW(g.indexOf({2, 2, 0, 0}), std::invalid_argument);
  EXPECT_THROW(g.indexOf({0, 2, 4, 0}), std::invalid_argument);
  EXPECT_THROW(g.indexOf({1, 2, 0, -1}), std::invalid_argument);
}

TEST(TileGraph, RejectsBadInput) {
  EXPECT_THROW(buildTileGraph(0, 0), std::invalid_argument);
  EXPECT_THROW(buildTileGraph(12, 0), std::invalid_argument);
  EXPECT_THROW(buildTileGraph(5, -1), std::invalid_argument);
  EXPECT_THROW(buildTileGraph(5, 6), std::invalid_argument);
  EXPECT_THROW(membrane::planner::parentGraph(buildTileGraph(3, 0)), std::invalid_argument);
  try {
    buildTileGraph(4, 7);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("tile depth 7"), std::string::npos) << e.what();
  }
}

// Union-find over tiles, for counting pieces without the graph.
struct Pieces {
  std::vector<std::uint32_t> up;
  explicit Pieces(std::size_t n) : up(n) { std::iota(up.begin(), up.end(), 0u); }
  std::uint32_t root(std::uint32_t x) {
    while (up[x] != x) x = up[x] = up[up[x]];
    return x;
  }
  void join(std::uint32_t a, std::uint32_t b) { up[root(a)] = root(b); }
};

TEST(Evaluate, AgreesWithABruteForceCountOverGridEdges) {
  std::mt19937 random(1234);
  for (int level = 3; level <= 6; ++level) {
    const TetraGrid grid(level);
    const auto edges = gridEdges(grid);
    for (int depth : {0, level - 3, level - 1}) {
      if (depth < 0) continue;
      const TileGraph g = buildTileGraph(level, depth);
      const auto owner = ownerTiles(grid, depth);
      for (int parts = 1; parts <= 5; ++parts) {
        for (int trial = 0; trial < 3; ++trial) {
          // Random labels, and on the last trial contiguous runs (pieces of a few tiles).
          std::vector<int> part(g.tileCount());
          for (std::size_t i = 0; i < part.size(); ++i)
            part[i] = trial < 2 ? int(random() % unsigned(parts)) : int(i * std::size_t(parts) / part.size());
          std::vector<std::uint64_t> weight(std::size_t(parts), 0);
          for (DistinctId v = 0; v < grid.distinctNodeCount(); ++v) ++weight[std::size_t(part[owner[v]])];
          std::size_t cut = 0;
          Pieces pieces(g.tileCount());
          for (const auto& [a, b] : edges) {
            const int pa = part[owner[a]], pb = part[owner[b]];
            if (pa != pb) ++cut;
            else pieces.join(owner[a], owner[b]);
          }
          std::vector<std::set<std::uint32_t>> rootsOf(static_cast<std::size_t>(parts));
          for (std::uint32_t t = 0; t < g.tileCount(); ++t) rootsOf[std::size_t(part[t])].insert(pieces.root(t));
          std::size_t fragments = 0;
          for (const auto& roots : rootsOf) fragments += roots.empty() ? 0 : roots.size() - 1;
          const double mean = double(grid.distinctNodeCount()) / parts;
          const double imbalance = double(*std::max_element(weight.begin(), weight.end())) / mean - 1;

          const auto figures = evaluate(g, part, parts);
          SCOPED_TRACE("level " + std::to_string(level) + " depth " + std::to_string(depth) + " parts " +
                       std::to_string(parts) + " trial " + std::to_string(trial));
          EXPECT_EQ(figures.cutEdges, cut);
          EXPECT_EQ(figures.fragments, fragments);
          EXPECT_NEAR(figures.imbalance, imbalance, 1e-12);
          if (parts == 1) {
            EXPECT_EQ(figures.cutEdges, 0u);
          }
        }
      }
    }
  }
}

TEST(Evaluate, RejectsBadInput) {
  const TileGraph g = buildTileGraph(4, 1);
  std::vector<int> part(g.tileCount(), 0);
  EXPECT_THROW(evaluate(g, part, 0), std::invalid_argument);
  EXPECT_THROW(evaluate(g, std::vector<int>(g.tileCount() - 1, 0), 1), std::invalid_argument);
  part[3] = 2;
  EXPECT_THROW(evaluate(g, part, 2), std::invalid_argument);
  part[3] = -1;
  EXPECT_THROW(evaluate(g, part, 2), std::invalid_argument);
}

}  // namespace
