#pragma once
// Quad-tree tiles over the tetrahedral grid (DESIGN.md, "Tiles, partitions, packets").
//
// The grid is two N x N blocks of cells: columns 0..N (root 0) and N..2N (root 1). Each block
// is the root of a quad-tree; a tile at depth d (0 <= d <= level) is one of the 4^d squares of
// side N / 2^d cells in its block, at tile row i and tile column j. Its node range includes
// its border nodes, as in the paper: rows i*s .. (i+1)*s, columns root*N + j*s .. + s.
// Rows are drawn growing downward, so the range's first corner is its upper-left one.
//
// Ownership is half-open so that each distinct node has exactly one owner among the tiles of
// any quad-tree cut: a tile owns the canonical nodes (TetraGrid) with
// r0 <= r < r1 (r <= r1 on the grid's last row) and c0 <= c < c1.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "membrane/protocol/tetra_grid.hpp"

namespace membrane::protocol {

struct TileId {
  int root = 0;   // 0: columns 0..N, 1: columns N..2N
  int depth = 0;  // 0 = the whole block
  int row = 0;    // 0 .. 2^depth - 1
  int col = 0;    // 0 .. 2^depth - 1
  friend constexpr bool operator==(const TileId&, const TileId&) = default;

  /// Dense code for packets and maps: every tile of depth < d comes before those of depth d.
  /// code = 2 (4^d - 1) / 3 + root 4^d + row 2^d + col.
  std::uint32_t code() const;
  /// The tile of a code; std::nullopt for a code beyond kMaxLevel's deepest tile.
  static std::optional<TileId> fromCode(std::uint32_t code);
};

/// A tile's nodes, border included: upperLeft = (smallest row, smallest column).
struct NodeRange {
  GridNode upperLeft;
  GridNode lowerRight;
  friend constexpr bool operator==(const NodeRange&, const NodeRange&) = default;
};

/// Tiles of one grid level. Cheap to copy.
class TileTree {
 public:
  explicit TileTree(const TetraGrid& grid) : grid_(grid) {}
  const TetraGrid& grid() const { return grid_; }

  /// Whether root, depth (0..level), row and column name a tile of this grid.
  bool isValid(const TileId& tile) const;
  std::vector<TileId> tilesAtDepth(int depth) const;  // both roots, row-major; invalid_argument on a bad depth

  NodeRange range(const TileId& tile) const;            // invalid_argument for an invalid tile
  std::optional<TileId> tileOf(const NodeRange& range) const;  // the tile with exactly this range
  std::optional<TileId> parent(const TileId& tile) const;      // nullopt for a root
  std::array<TileId, 4> children(const TileId& tile) const;    // logic_error at the deepest level
  /// The tiles of `depth` (tile.depth .. level) under a tile, children before grandchildren's
  /// next sibling (depth-first, children() order): the tile itself at its own depth.
  /// invalid_argument for an invalid tile or depth.
  std::vector<TileId> descendants(const TileId& tile, int depth) const;

  bool owns(const TileId& tile, DistinctId node) const;
  /// The tile of the given depth that owns a node.
  TileId ownerAt(int depth, DistinctId node) const;
  std::vector<DistinctId> ownedNodes(const TileId& tile) const;  // increasing ids
  std::size_t ownedNodeCount(const TileId& tile) const;
  /// The largest ownedNodeCount over the tiles of a depth.
  std::size_t maxOwnedNodes(int depth) const;

  /// The shallowest depth whose every tile's owned nodes fit payloadBytes at bytesPerNode;
  /// std::nullopt when even single cells do not fit.
  std::optional<int> shallowestFittingDepth(std::size_t bytesPerNode, std::size_t payloadBytes) const;

 private:
  struct HalfOpen {
    int r0, r1, c0, c1;
    bool lastRow;  // the range ends on row N, which is then included
  };
  HalfOpen ownedBox(const TileId& tile) const;

  TetraGrid grid_;
};

}  // namespace membrane::protocol
