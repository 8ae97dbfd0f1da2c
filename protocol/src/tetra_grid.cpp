#include "membrane/protocol/tetra_grid.hpp"

#include <stdexcept>
#include <string>

namespace membrane::protocol {
namespace {

int positiveMod(int a, int m) {
  const int r = a % m;
  return r < 0 ? r + m : r;
}

}  // namespace

TetraGrid::TetraGrid(int level) : level_(level), n_(0) {
  if (level < kMinLevel || level > kMaxLevel) {
    throw std::invalid_argument("grid level " + std::to_string(level) + " is out of range: levels go from " +
                                std::to_string(kMinLevel) + " to " + std::to_string(kMaxLevel));
  }
  n_ = 1 << level;
}

GridNode TetraGrid::fold(GridNode p) const {
  const int period = 2 * n_;
  int r = positiveMod(p.r, period);
  int c = positiveMod(p.c, period);
  if (r > n_) {  // half-turn about (N, N)
    r = period - r;
    c = positiveMod(period - c, period);
  }
  if ((r == 0 || r == n_) && c > n_) c = period - c;  // the bottom and top rows fold at their middle
  return {r, c};
}

GridNode TetraGrid::canonical(GridNode p) const {
  if (!contains(p)) {
    throw std::out_of_range("grid node (" + std::to_string(p.r) + ", " + std::to_string(p.c) +
                            ") is outside the level-" + std::to_string(level_) + " grid");
  }
  return fold(p);
}

bool TetraGrid::isCanonical(GridNode p) const { return contains(p) && fold(p) == p; }

DistinctId TetraGrid::distinctId(GridNode p) const {
  const GridNode q = fold(p);
  if (q.r == 0) return DistinctId(q.c);
  const std::size_t firstRow = std::size_t(n_) + 1;
  const std::size_t stride = 2 * std::size_t(n_);
  return DistinctId(firstRow + std::size_t(q.r - 1) * stride + std::size_t(q.c));
}

GridNode TetraGrid::canonicalNode(DistinctId id) const {
  if (id >= distinctNodeCount()) {
    throw std::out_of_range("distinct node " + std::to_string(id) + " does not exist at level " +
                            std::to_string(level_) + " (there are " + std::to_string(distinctNodeCount()) + ")");
  }
  const std::size_t firstRow = std::size_t(n_) + 1;
  if (id < firstRow) return {0, int(id)};
  const std::size_t stride = 2 * std::size_t(n_);
  const std::size_t rest = id - firstRow;
  return {int(rest / stride) + 1, int(rest % stride)};  // row N's entries land at r = N, c <= N
}

Neighbours TetraGrid::neighbours(DistinctId id) const {
  const GridNode p = canonicalNode(id);
  Neighbours result;
  // Around a tetrahedron vertex (a cone of angle pi) the six lattice directions cover the
  // three real neighbours twice, in the same order: keep the first turn.
  const bool cone = (p.r == 0 || p.r == n_) && (p.c == 0 || p.c == n_);
  result.count = cone ? 3 : 6;
  for (int k = 0; k < result.count; ++k) result.ids[std::size_t(k)] = distinctId(p + kLatticeDirections[std::size_t(k)]);
  return result;
}

std::array<GridNode, 4> TetraGrid::tetrahedronVertices() const {
  return {{{n_, n_}, {0, n_}, {n_, 0}, {0, 0}}};
}

std::array<GridNode, 3> TetraGrid::faceNodes(FaceId f) const {
  if (f >= triangleCount()) {
    throw std::out_of_range("face " + std::to_string(f) + " does not exist at level " + std::to_string(level_) +
                            " (there are " + std::to_string(triangleCount()) + ")");
  }
  const int cell = int(f / 2);
  const int r = cell / (2 * n_);
  const int c = cell % (2 * n_);
  if (f % 2 == 0) return {{{r, c}, {r, c + 1}, {r + 1, c}}};
  return {{{r, c + 1}, {r + 1, c + 1}, {r + 1, c}}};
}

Triangle TetraGrid::triangle(FaceId f) const {
  const auto nodes = faceNodes(f);
  return {distinctId(nodes[0]), distinctId(nodes[1]), distinctId(nodes[2])};
}

std::vector<Triangle> TetraGrid::triangles() const {
  std::vector<Triangle> result(triangleCount());
  for (std::size_t f = 0; f < result.size(); ++f) result[f] = triangle(FaceId(f));
  return result;
}

std::vector<std::pair<std::size_t, std::size_t>> TetraGrid::duplicates() const {
  std::vector<std::pair<std::size_t, std::size_t>> result;
  result.reserve(std::size_t(3 * n_ - 1));
  for (int r = 0; r <= n_; ++r) {
    for (int c = 0; c <= 2 * n_; ++c) {
      // Only rows 0 and N and column 2N hold duplicates; skip the interior quickly.
      if (r != 0 && r != n_ && c != 2 * n_) c = 2 * n_;
      const GridNode p{r, c};
      const GridNode q = fold(p);
      if (!(q == p)) result.emplace_back(index(p), index(q));
    }
  }
  return result;
}

}  // namespace membrane::protocol
