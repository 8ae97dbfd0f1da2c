#include "membrane/protocol/tiles.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace membrane::protocol {
namespace {

std::uint32_t depthOffset(int depth) { return std::uint32_t(2 * ((std::uint64_t(1) << (2 * depth)) - 1) / 3); }

std::string describe(const TileId& t) {
  return "tile (root " + std::to_string(t.root) + ", depth " + std::to_string(t.depth) + ", row " +
         std::to_string(t.row) + ", col " + std::to_string(t.col) + ")";
}

}  // namespace

std::uint32_t TileId::code() const {
  const std::uint32_t side = std::uint32_t(1) << depth;
  return depthOffset(depth) + std::uint32_t(root) * side * side + std::uint32_t(row) * side + std::uint32_t(col);
}

std::optional<TileId> TileId::fromCode(std::uint32_t code) {
  for (int depth = 0; depth <= kMaxLevel; ++depth) {
    if (code < depthOffset(depth + 1)) {
      const std::uint32_t side = std::uint32_t(1) << depth;
      std::uint32_t rest = code - depthOffset(depth);
      TileId t;
      t.depth = depth;
      t.root = int(rest / (side * side));
      rest %= side * side;
      t.row = int(rest / side);
      t.col = int(rest % side);
      return t;
    }
  }
  return std::nullopt;
}

bool TileTree::isValid(const TileId& t) const {
  if (t.root < 0 || t.root > 1 || t.depth < 0 || t.depth > grid_.level()) return false;
  const int side = 1 << t.depth;
  return t.row >= 0 && t.row < side && t.col >= 0 && t.col < side;
}

std::vector<TileId> TileTree::tilesAtDepth(int depth) const {
  if (depth < 0 || depth > grid_.level()) {
    throw std::invalid_argument("tile depth " + std::to_string(depth) + " is out of range 0.." +
                                std::to_string(grid_.level()) + " at grid level " + std::to_string(grid_.level()));
  }
  const int side = 1 << depth;
  std::vector<TileId> result;
  result.reserve(2 * std::size_t(side) * std::size_t(side));
  for (int root = 0; root < 2; ++root)
    for (int row = 0; row < side; ++row)
      for (int col = 0; col < side; ++col) result.push_back({root, depth, row, col});
  return result;
}

NodeRange TileTree::range(const TileId& t) const {
  if (!isValid(t)) throw std::invalid_argument(describe(t) + " does not exist at grid level " + std::to_string(grid_.level()));
  const int s = grid_.n() >> t.depth;
  const int r0 = t.row * s;
  const int c0 = t.root * grid_.n() + t.col * s;
  return {{r0, c0}, {r0 + s, c0 + s}};
}

std::optional<TileId> TileTree::tileOf(const NodeRange& range) const {
  const int s = range.lowerRight.r - range.upperLeft.r;
  if (s <= 0 || range.lowerRight.c - range.upperLeft.c != s) return std::nullopt;
  if ((s & (s - 1)) != 0 || s > grid_.n()) return std::nullopt;  // the side must be N / 2^depth
  int depth = 0;
  while ((grid_.n() >> depth) != s) ++depth;
  if (range.upperLeft.r % s != 0 || range.upperLeft.c % s != 0 || range.upperLeft.r < 0 || range.upperLeft.c < 0)
    return std::nullopt;
  const int root = range.upperLeft.c / grid_.n();
  TileId t{root, depth, range.upperLeft.r / s, (range.upperLeft.c - root * grid_.n()) / s};
  if (!isValid(t) || !(this->range(t) == range)) return std::nullopt;
  return t;
}

std::optional<TileId> TileTree::parent(const TileId& t) const {
  if (!isValid(t)) throw std::invalid_argument(describe(t) + " does not exist at grid level " + std::to_string(grid_.level()));
  if (t.depth == 0) return std::nullopt;
  return TileId{t.root, t.depth - 1, t.row / 2, t.col / 2};
}

std::array<TileId, 4> TileTree::children(const TileId& t) const {
  if (!isValid(t)) throw std::invalid_argument(describe(t) + " does not exist at grid level " + std::to_string(grid_.level()));
  if (t.depth == grid_.level()) throw std::logic_error(describe(t) + " is a single cell and has no children");
  const int d = t.depth + 1;
  return {{{t.root, d, 2 * t.row, 2 * t.col},
           {t.root, d, 2 * t.row, 2 * t.col + 1},
           {t.root, d, 2 * t.row + 1, 2 * t.col},
           {t.root, d, 2 * t.row + 1, 2 * t.col + 1}}};
}

std::vector<TileId> TileTree::descendants(const TileId& t, int depth) const {
  if (!isValid(t)) throw std::invalid_argument(describe(t) + " does not exist at grid level " + std::to_string(grid_.level()));
  if (depth < t.depth || depth > grid_.level()) {
    throw std::invalid_argument("descendants at depth " + std::to_string(depth) + " of " + describe(t) + ": not " +
                                std::to_string(t.depth) + ".." + std::to_string(grid_.level()));
  }
  if (depth == t.depth) return {t};
  std::vector<TileId> out;
  for (const TileId& child : children(t)) {
    const auto below = descendants(child, depth);
    out.insert(out.end(), below.begin(), below.end());
  }
  return out;
}

TileTree::HalfOpen TileTree::ownedBox(const TileId& t) const {
  const NodeRange nr = range(t);
  return {nr.upperLeft.r, nr.lowerRight.r, nr.upperLeft.c, nr.lowerRight.c, nr.lowerRight.r == grid_.n()};
}

bool TileTree::owns(const TileId& t, DistinctId node) const {
  const GridNode p = grid_.canonicalNode(node);
  const HalfOpen b = ownedBox(t);
  const bool rowIn = (p.r >= b.r0 && p.r < b.r1) || (b.lastRow && p.r == b.r1);
  return rowIn && p.c >= b.c0 && p.c < b.c1;
}

TileId TileTree::ownerAt(int depth, DistinctId node) const {
  if (depth < 0 || depth > grid_.level()) {
    throw std::invalid_argument("tile depth " + std::to_string(depth) + " is out of range 0.." + std::to_string(grid_.level()));
  }
  const GridNode p = grid_.canonicalNode(node);
  const int s = grid_.n() >> depth;
  const int root = p.c / grid_.n();  // canonical columns are < 2N
  const int row = std::min(p.r / s, (1 << depth) - 1);  // row N belongs to the last tile row
  return {root, depth, row, (p.c - root * grid_.n()) / s};
}

std::vector<DistinctId> TileTree::ownedNodes(const TileId& t) const {
  const HalfOpen b = ownedBox(t);
  std::vector<DistinctId> result;
  result.reserve(ownedNodeCount(t));
  const int rLast = b.lastRow ? b.r1 : b.r1 - 1;
  for (int r = b.r0; r <= rLast; ++r)
    for (int c = b.c0; c < b.c1; ++c)
      if (grid_.isCanonical({r, c})) result.push_back(grid_.distinctId({r, c}));
  std::sort(result.begin(), result.end());
  return result;
}

std::size_t TileTree::ownedNodeCount(const TileId& t) const {
  const HalfOpen b = ownedBox(t);
  const int n = grid_.n();
  // Rows 0 and N keep only columns 0..N; every other row keeps all of [c0, c1).
  const std::size_t edgeRowCount = std::size_t(std::max(0, std::min(b.c1, n + 1) - b.c0));
  const std::size_t fullRowCount = std::size_t(b.c1 - b.c0);
  const int rLast = b.lastRow ? b.r1 : b.r1 - 1;
  std::size_t count = 0;
  for (int r = b.r0; r <= rLast; ++r) count += (r == 0 || r == n) ? edgeRowCount : fullRowCount;
  return count;
}

std::size_t TileTree::maxOwnedNodes(int depth) const {
  std::size_t best = 0;
  const int side = 1 << depth;
  // Counts depend only on whether a tile touches row 0, row N or column N: sample those.
  for (int root = 0; root < 2; ++root)
    for (int row : {0, std::max(0, side / 2 - 1), side - 1})
      for (int col : {0, side - 1}) best = std::max(best, ownedNodeCount({root, depth, row, col}));
  return best;
}

std::optional<int> TileTree::shallowestFittingDepth(std::size_t bytesPerNode, std::size_t payloadBytes) const {
  if (bytesPerNode == 0) throw std::invalid_argument("bytes per node must be positive");
  for (int depth = 0; depth <= grid_.level(); ++depth)
    if (maxOwnedNodes(depth) * bytesPerNode <= payloadBytes) return depth;
  return std::nullopt;
}

}  // namespace membrane::protocol
