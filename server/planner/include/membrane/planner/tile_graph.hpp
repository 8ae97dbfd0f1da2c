#pragma once
// The tile graph the partition planner works on (DESIGN.md, "Tiles, partitions, packets"), and
// the figures of an assignment of its tiles to parts (protocol::PartitionFigures).
//
// Vertices are the tiles of one quad-tree depth of one grid level, in TileTree::tilesAtDepth
// order; a vertex weighs the distinct nodes its tile owns; an edge joins two tiles whose owned
// nodes share grid edges of the folded surface (seams included) and weighs how many. Cutting
// the graph between parts therefore cuts exactly that many grid edges.

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "membrane/protocol/partition.hpp"
#include "membrane/protocol/tiles.hpp"

namespace membrane::planner {

/// CSR adjacency: tile i's neighbours are neighbours[offsets[i] .. offsets[i+1]), increasing,
/// each with its edgeWeight; every undirected edge is stored once from each end.
struct TileGraph {
  int level = 0;
  int tileDepth = 0;
  std::vector<protocol::TileId> tiles;       // tilesAtDepth(tileDepth) order
  std::vector<std::uint32_t> weight;         // owned distinct nodes of each tile
  std::vector<std::uint32_t> offsets;        // tiles.size() + 1 entries
  std::vector<std::uint32_t> neighbours;
  std::vector<std::uint32_t> edgeWeight;     // grid edges between the two tiles' owned nodes
  std::vector<std::uint32_t> internalEdges;  // grid edges with both nodes owned by the tile

  std::size_t tileCount() const { return tiles.size(); }
  std::uint64_t totalWeight() const;  // = 2N^2 + 2
  /// Index of a tile of this depth in tilesAtDepth order; invalid_argument for another tile.
  std::uint32_t indexOf(const protocol::TileId& tile) const;
  friend bool operator==(const TileGraph&, const TileGraph&) = default;
};

/// Builds the graph from the grid's neighbours. invalid_argument unless level is a grid level
/// (protocol::kMinLevel .. kMaxLevel) and 0 <= tileDepth <= level.
TileGraph buildTileGraph(int level, int tileDepth);

/// The graph one depth up (each tile the union of its four children), without going back to
/// the grid: equal to buildTileGraph(level, tileDepth - 1). invalid_argument at depth 0.
TileGraph parentGraph(const TileGraph& graph);

/// For each tile of `graph`, the index of its parent in parentGraph(graph).
std::vector<std::uint32_t> parentIndices(const TileGraph& graph);

/// Figures of an assignment: part[i] in 0 .. parts-1 is tile i's part. imbalance = heaviest
/// part's weight / (total / parts) - 1; cutEdges = sum of edge weights across parts;
/// fragments = sum over parts of (connected pieces - 1), a part without tiles counting none.
/// invalid_argument for parts < 1, a part array of the wrong length or a value out of range.
protocol::PartitionFigures evaluate(const TileGraph& graph, std::span<const int> part, int parts);

}  // namespace membrane::planner
