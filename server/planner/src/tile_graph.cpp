#include "membrane/planner/tile_graph.hpp"

#include <algorithm>
#include <numeric>
#include <stdexcept>
#include <string>
#include <utility>

#include "membrane/protocol/tetra_grid.hpp"

namespace membrane::planner {
namespace {

using protocol::DistinctId;
using protocol::GridNode;
using protocol::TetraGrid;

// Tile index (tilesAtDepth order) of the tile owning a canonical node: the arithmetic of
// TileTree::ownerAt, without building a TileId per node.
std::uint32_t ownerIndex(GridNode p, int n, int depth) {
  const int side = 1 << depth;
  const int cells = n >> depth;
  const int root = p.c / n;
  const int row = std::min(p.r / cells, side - 1);
  const int col = (p.c - root * n) / cells;
  return std::uint32_t((root * side + row) * side + col);
}

// Turns per-tile (neighbour, weight) lists into sorted CSR arrays.
void fillCsr(TileGraph& graph, std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>>& adjacency) {
  graph.offsets.assign(adjacency.size() + 1, 0);
  for (std::size_t i = 0; i < adjacency.size(); ++i) {
    std::sort(adjacency[i].begin(), adjacency[i].end());
    graph.offsets[i + 1] = graph.offsets[i] + std::uint32_t(adjacency[i].size());
  }
  graph.neighbours.resize(graph.offsets.back());
  graph.edgeWeight.resize(graph.offsets.back());
  for (std::size_t i = 0; i < adjacency.size(); ++i) {
    std::uint32_t at = graph.offsets[i];
    for (const auto& [j, w] : adjacency[i]) {
      graph.neighbours[at] = j;
      graph.edgeWeight[at] = w;
      ++at;
    }
  }
}

void addTo(std::vector<std::pair<std::uint32_t, std::uint32_t>>& list, std::uint32_t j, std::uint32_t w) {
  for (auto& entry : list) {
    if (entry.first == j) {
      entry.second += w;
      return;
    }
  }
  list.emplace_back(j, w);
}

}  // namespace

std::uint64_t TileGraph::totalWeight() const { return std::accumulate(weight.begin(), weight.end(), std::uint64_t(0)); }

std::uint32_t TileGraph::indexOf(const protocol::TileId& tile) const {
  const int side = 1 << tileDepth;
  if (tile.depth != tileDepth || tile.root < 0 || tile.root > 1 || tile.row < 0 || tile.row >= side || tile.col < 0 ||
      tile.col >= side) {
    throw std::invalid_argument("tile (root " + std::to_string(tile.root) + ", depth " + std::to_string(tile.depth) +
                                ", row " + std::to_string(tile.row) + ", col " + std::to_string(tile.col) +
                                ") is not a tile of the depth-" + std::to_string(tileDepth) + " tile graph");
  }
  return std::uint32_t((tile.root * side + tile.row) * side + tile.col);
}

TileGraph buildTileGraph(int level, int tileDepth) {
  if (level < protocol::kMinLevel || level > protocol::kMaxLevel) {
    throw std::invalid_argument("tile graph: grid level " + std::to_string(level) + " is out of range " +
                                std::to_string(protocol::kMinLevel) + ".." + std::to_string(protocol::kMaxLevel));
  }
  if (tileDepth < 0 || tileDepth > level) {
    throw std::invalid_argument("tile graph: tile depth " + std::to_string(tileDepth) + " is out of range 0.." +
                                std::to_string(level) + " at grid level " + std::to_string(level));
  }
  const TetraGrid grid(level);
  const protocol::TileTree tree(grid);
  TileGraph graph;
  graph.level = level;
  graph.tileDepth = tileDepth;
  graph.tiles = tree.tilesAtDepth(tileDepth);
  const std::size_t tileCount = graph.tiles.size();
  graph.weight.assign(tileCount, 0);
  graph.internalEdges.assign(tileCount, 0);

  // Each grid edge is met once from each end: a cross edge adds 1 to both directions of its
  // tile pair (so each direction ends up with the edge count), an internal one 2 (halved below).
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> adjacency(tileCount);
  const int n = grid.n();
  const auto nodes = DistinctId(grid.distinctNodeCount());
  for (DistinctId u = 0; u < nodes; ++u) {
    const std::uint32_t tu = ownerIndex(grid.canonicalNode(u), n, tileDepth);
    ++graph.weight[tu];
    const protocol::Neighbours ring = grid.neighbours(u);
    for (int k = 0; k < ring.count; ++k) {
      const std::uint32_t tv = ownerIndex(grid.canonicalNode(ring.ids[std::size_t(k)]), n, tileDepth);
      if (tv == tu) {
        ++graph.internalEdges[tu];
      } else {
        addTo(adjacency[tu], tv, 1);
      }
    }
  }
  for (auto& e : graph.internalEdges) e /= 2;
  fillCsr(graph, adjacency);
  return graph;
}

std::vector<std::uint32_t> parentIndices(const TileGraph& graph) {
  if (graph.tileDepth <= 0) throw std::invalid_argument("tile graph: depth 0 tiles have no parents");
  const int side = 1 << graph.tileDepth;
  const int parentSide = side / 2;
  std::vector<std::uint32_t> parents(graph.tileCount());
  for (std::size_t i = 0; i < graph.tileCount(); ++i) {
    const protocol::TileId& t = graph.tiles[i];
    parents[i] = std::uint32_t((t.root * parentSide + t.row / 2) * parentSide + t.col / 2);
  }
  return parents;
}

TileGraph parentGraph(const TileGraph& graph) {
  const std::vector<std::uint32_t> parents = parentIndices(graph);
  TileGraph coarse;
  coarse.level = graph.level;
  coarse.tileDepth = graph.tileDepth - 1;
  coarse.tiles = protocol::TileTree(TetraGrid(graph.level)).tilesAtDepth(coarse.tileDepth);
  coarse.weight.assign(coarse.tiles.size(), 0);
  coarse.internalEdges.assign(coarse.tiles.size(), 0);
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> adjacency(coarse.tiles.size());
  for (std::size_t i = 0; i < graph.tileCount(); ++i) {
    const std::uint32_t p = parents[i];
    coarse.weight[p] += graph.weight[i];
    coarse.internalEdges[p] += graph.internalEdges[i];
    for (std::uint32_t e = graph.offsets[i]; e < graph.offsets[i + 1]; ++e) {
      const std::uint32_t q = parents[graph.neighbours[e]];
      if (q == p) {
        // Seen from both siblings: count half of it from the lower one's side only.
        if (graph.neighbours[e] > i) coarse.internalEdges[p] += graph.edgeWeight[e];
      } else {
        addTo(adjacency[p], q, graph.edgeWeight[e]);
      }
    }
  }
  fillCsr(coarse, adjacency);
  return coarse;
}

protocol::PartitionFigures evaluate(const TileGraph& graph, std::span<const int> part, int parts) {
  if (parts < 1) throw std::invalid_argument("evaluate: parts must be at least 1, got " + std::to_string(parts));
  if (part.size() != graph.tileCount()) {
    throw std::invalid_argument("evaluate: the assignment has " + std::to_string(part.size()) + " entries for " +
                                std::to_string(graph.tileCount()) + " tiles");
  }
  std::vector<std::uint64_t> partWeight(std::size_t(parts), 0);
  for (std::size_t i = 0; i < part.size(); ++i) {
    if (part[i] < 0 || part[i] >= parts) {
      throw std::invalid_argument("evaluate: tile " + std::to_string(i) + " is assigned to part " +
                                  std::to_string(part[i]) + ", not one of 0.." + std::to_string(parts - 1));
    }
    partWeight[std::size_t(part[i])] += graph.weight[i];
  }
  protocol::PartitionFigures figures;
  const double mean = double(graph.totalWeight()) / double(parts);
  figures.imbalance = double(*std::max_element(partWeight.begin(), partWeight.end())) / mean - 1.0;

  std::uint64_t cut = 0;
  for (std::size_t i = 0; i < graph.tileCount(); ++i)
    for (std::uint32_t e = graph.offsets[i]; e < graph.offsets[i + 1]; ++e)
      if (part[graph.neighbours[e]] != part[i] && graph.neighbours[e] > i) cut += graph.edgeWeight[e];
  figures.cutEdges = std::size_t(cut);

  // Pieces: flood fill over same-part edges.
  std::vector<std::uint32_t> piecesOf(std::size_t(parts), 0);
  std::vector<char> seen(graph.tileCount(), 0);
  std::vector<std::uint32_t> stack;
  for (std::size_t start = 0; start < graph.tileCount(); ++start) {
    if (seen[start]) continue;
    ++piecesOf[std::size_t(part[start])];
    seen[start] = 1;
    stack.assign(1, std::uint32_t(start));
    while (!stack.empty()) {
      const std::uint32_t i = stack.back();
      stack.pop_back();
      for (std::uint32_t e = graph.offsets[i]; e < graph.offsets[i + 1]; ++e) {
        const std::uint32_t j = graph.neighbours[e];
        if (!seen[j] && part[j] == part[i]) {
          seen[j] = 1;
          stack.push_back(j);
        }
      }
    }
  }
  for (const std::uint32_t pieces : piecesOf) figures.fragments += pieces > 0 ? pieces - 1 : 0;
  return figures;
}

}  // namespace membrane::planner
