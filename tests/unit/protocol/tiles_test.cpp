// Quad-tree tiles: ids, ranges, parents and children, and ownership as a partition.
#include "membrane/protocol/tiles.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include <random>
#include <set>
#include <stdexcept>
#include <vector>

namespace membrane::protocol {
namespace {

TEST(TileId, CodesAreDenseAndRoundTrip) {
  std::uint32_t expected = 0;
  for (int depth = 0; depth <= 7; ++depth) {
    const int side = 1 << depth;
    for (int root = 0; root < 2; ++root)
      for (int row = 0; row < side; ++row)
        for (int col = 0; col < side; ++col) {
          const TileId t{root, depth, row, col};
          ASSERT_EQ(t.code(), expected++);
          const auto back = TileId::fromCode(t.code());
          ASSERT_TRUE(back.has_value());
          ASSERT_EQ(*back, t);
        }
  }
  EXPECT_FALSE(TileId::fromCode(0xffffffffu).has_value());
  const TileId deepest{1, kMaxLevel, (1 << kMaxLevel) - 1, (1 << kMaxLevel) - 1};
  EXPECT_EQ(TileId::fromCode(deepest.code()), deepest);
  EXPECT_FALSE(TileId::fromCode(deepest.code() + 1).has_value());
}

TEST(TileTree, RangesIncludeBorderNodesAndRoundTrip) {
  const TetraGrid g(5);
  const TileTree tree(g);
  EXPECT_EQ(tree.range({0, 0, 0, 0}), (NodeRange{{0, 0}, {32, 32}}));
  EXPECT_EQ(tree.range({1, 0, 0, 0}), (NodeRange{{0, 32}, {32, 64}}));
  EXPECT_EQ(tree.range({1, 2, 3, 1}), (NodeRange{{24, 40}, {32, 48}}));
  for (int depth = 0; depth <= g.level(); ++depth)
    for (const TileId& t : tree.tilesAtDepth(depth)) {
      const NodeRange r = tree.range(t);
      ASSERT_EQ(tree.tileOf(r), t);
    }
  EXPECT_FALSE(tree.tileOf({{0, 0}, {32, 31}}).has_value());   // not square
  EXPECT_FALSE(tree.tileOf({{1, 0}, {9, 8}}).has_value());     // not aligned
  EXPECT_FALSE(tree.tileOf({{0, 0}, {6, 6}}).has_value());     // side not a power of two
  EXPECT_FALSE(tree.tileOf({{0, 48}, {32, 80}}).has_value());  // outside the grid
  EXPECT_THROW(tree.range({2, 0, 0, 0}), std::invalid_argument);
  EXPECT_THROW(tree.range({0, 6, 0, 0}), std::invalid_argument);
  EXPECT_THROW(tree.range({0, 1, 2, 0}), std::invalid_argument);
}

TEST(TileTree, ChildrenSplitTheParent) {
  const TetraGrid g(4);
  const TileTree tree(g);
  for (int depth = 0; depth < g.level(); ++depth)
    for (const TileId& t : tree.tilesAtDepth(depth)) {
      const NodeRange p = tree.range(t);
      std::set<std::pair<int, int>> cells;
      for (const TileId& child : tree.children(t)) {
        ASSERT_EQ(tree.parent(child), t);
        const NodeRange c = tree.range(child);
        ASSERT_EQ(c.lowerRight.r - c.upperLeft.r, (p.lowerRight.r - p.upperLeft.r) / 2);
        for (int r = c.upperLeft.r; r < c.lowerRight.r; ++r)
          for (int col = c.upperLeft.c; col < c.lowerRight.c; ++col) {
            ASSERT_GE(r, p.upperLeft.r);
            ASSERT_LT(col, p.lowerRight.c);
            ASSERT_TRUE(cells.insert({r, col}).second) << "two children share a cell";
          }
      }
      const int side = p.lowerRight.r - p.upperLeft.r;
      ASSERT_EQ(cells.size(), std::size_t(side * side));
    }
  EXPECT_FALSE(tree.parent({0, 0, 0, 0}).has_value());
  EXPECT_THROW(tree.children({0, 4, 0, 0}), std::logic_error);
}

// descendants: the tiles of a deeper depth under a tile, depth-first in children() order; their
// owned nodes are the tile's own, each once.
TEST(TileTree, DescendantsCoverTheTileDepthFirst) {
  const TetraGrid g(5);
  const TileTree tree(g);
  for (int depth = 0; depth <= 2; ++depth)
    for (const TileId& t : tree.tilesAtDepth(depth))
      for (int below = depth; below <= 3; ++below) {
        const auto parts = tree.descendants(t, below);
        ASSERT_EQ(parts.size(), std::size_t(1) << (2 * (below - depth)));
        std::vector<DistinctId> nodes;
        for (const TileId& part : parts) {
          ASSERT_EQ(part.depth, below);
          protocol::TileId up = part;
          while (up.depth > depth) up = *tree.parent(up);
          ASSERT_EQ(up, t);
          const auto owned = tree.ownedNodes(part);
          nodes.insert(nodes.end(), owned.begin(), owned.end());
        }
        std::sort(nodes.begin(), nodes.end());
        ASSERT_EQ(nodes, tree.ownedNodes(t));
      }
  const TileId root{1, 0, 0, 0};
  const auto twoDown = tree.descendants(root, 2);
  const auto children = tree.children(root);
  for (std::size_t i = 0; i < 4; ++i) {
    const auto grand = tree.children(children[i]);
    for (std::size_t j = 0; j < 4; ++j) EXPECT_EQ(twoDown[4 * i + j], grand[j]) << "depth-first order";
  }
  EXPECT_EQ(tree.descendants(root, 0), std::vector<TileId>{root});
  EXPECT_THROW(tree.descendants(children[0], 0), std::invalid_argument);
  EXPECT_THROW(tree.descendants(root, 6), std::invalid_argument);
  EXPECT_THROW(tree.descendants({2, 0, 0, 0}, 1), std::invalid_argument);
}

// Ownership is a partition of the distinct nodes at every depth, for every level 1..9.
class OwnershipAtLevel : public ::testing::TestWithParam<int> {};

TEST_P(OwnershipAtLevel, EveryDistinctNodeHasExactlyOneOwnerAtEachDepth) {
  const TetraGrid g(GetParam());
  const TileTree tree(g);
  for (int depth = 0; depth <= g.level(); ++depth) {
    std::vector<int> owners(g.distinctNodeCount(), 0);
    std::size_t largest = 0;
    for (const TileId& t : tree.tilesAtDepth(depth)) {
      const auto nodes = tree.ownedNodes(t);
      ASSERT_EQ(nodes.size(), tree.ownedNodeCount(t));
      largest = std::max(largest, nodes.size());
      for (const DistinctId v : nodes) {
        ++owners[v];
        if ((v & 15u) == 0) {  // spot checks keep level 9 fast
          ASSERT_TRUE(tree.owns(t, v));
          ASSERT_EQ(tree.ownerAt(depth, v), t);
        }
      }
    }
    for (DistinctId v = 0; v < owners.size(); ++v)
      ASSERT_EQ(owners[v], 1) << "node " << v << " has " << owners[v] << " owners at depth " << depth;
    EXPECT_EQ(tree.maxOwnedNodes(depth), largest) << "depth " << depth;
  }
}

INSTANTIATE_TEST_SUITE_P(Levels1To9, OwnershipAtLevel, ::testing::Range(1, 10));

TEST(TileTree, AnyQuadTreeCutIsAPartition) {
  // A cut mixing depths (refine at random, fixed seed), as a partition plan would use.
  const TetraGrid g(7);
  const TileTree tree(g);
  std::mt19937 rng(20261213);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<TileId> open{{0, 0, 0, 0}, {1, 0, 0, 0}}, cut;
    while (!open.empty()) {
      const TileId t = open.back();
      open.pop_back();
      if (t.depth < g.level() && std::uniform_int_distribution<int>(0, 2)(rng) != 0 && t.depth < 5) {
        for (const TileId& c : tree.children(t)) open.push_back(c);
      } else {
        cut.push_back(t);
      }
    }
    std::vector<int> owners(g.distinctNodeCount(), 0);
    for (const TileId& t : cut)
      for (const DistinctId v : tree.ownedNodes(t)) ++owners[v];
    for (DistinctId v = 0; v < owners.size(); ++v) ASSERT_EQ(owners[v], 1) << "trial " << trial << ", node " << v;
  }
}

TEST(TileTree, ShallowestFittingDepth) {
  for (int level = 1; level <= 9; ++level) {
    const TetraGrid g(level);
    const TileTree tree(g);
    for (const std::size_t bytesPerNode : {2u, 8u, 24u, 48u}) {
      for (const std::size_t payload : {64u, 1200u, 65000u}) {
        const auto depth = tree.shallowestFittingDepth(bytesPerNode, payload);
        if (!depth) {
          EXPECT_GT(tree.maxOwnedNodes(g.level()) * bytesPerNode, payload);
          continue;
        }
        for (const TileId& t : tree.tilesAtDepth(*depth)) ASSERT_LE(tree.ownedNodeCount(t) * bytesPerNode, payload);
        if (*depth > 0) {
          EXPECT_GT(tree.maxOwnedNodes(*depth - 1) * bytesPerNode, payload);
        }
      }
    }
  }
  // Level 6 positions (3 float64 = 24 bytes) in a 1200-byte payload: 50 nodes a tile, so
  // tiles of 4 x 4 cells (at most 4 * 5 = 20 nodes; 8 x 8 would own 72) at depth 6 - 2 = 4.
  EXPECT_EQ(TileTree(TetraGrid(6)).shallowestFittingDepth(24, 1200), 4);
  EXPECT_THROW(TileTree(TetraGrid(3)).shallowestFittingDepth(0, 1200), std::invalid_argument);
}

}  // namespace
}  // namespace membrane::protocol
