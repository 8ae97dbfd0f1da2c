#include "membrane/planner/nearest_node.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "membrane/protocol/poke.hpp"

namespace membrane::planner {

using protocol::GridNode;

protocol::DistinctId nearestNode(const protocol::TetraGrid& grid, int level, protocol::FaceId face,
                                 std::array<double, 3> barycentric) {
  if (level < protocol::kMinLevel || level > protocol::kMaxLevel) {
    throw std::invalid_argument("nearest node: level " + std::to_string(level) + " is out of range " +
                                std::to_string(protocol::kMinLevel) + ".." + std::to_string(protocol::kMaxLevel));
  }
  const protocol::TetraGrid source(level);
  if (face >= source.triangleCount()) {
    throw std::invalid_argument("nearest node: face " + std::to_string(face) + " is not a face of the level-" +
                                std::to_string(level) + " grid (0.." + std::to_string(source.triangleCount() - 1) + ")");
  }
  double sum = 0;
  for (std::size_t i = 0; i < 3; ++i) {
    const double b = barycentric[i];
    if (!std::isfinite(b) || b < -protocol::kBarycentricTolerance) {
      throw std::invalid_argument("nearest node: barycentric[" + std::to_string(i) + "] = " + std::to_string(b) +
                                  " must be finite and non-negative");
    }
    sum += b;
  }
  if (std::abs(sum - 1.0) > protocol::kBarycentricTolerance) {
    throw std::invalid_argument("nearest node: barycentric weights sum to " + std::to_string(sum) + ", not 1");
  }

  // Barycentric combinations commute with the linear map from lattice to plane coordinates,
  // so the point can be formed and scaled in lattice coordinates.
  const auto nodes = source.faceNodes(face);
  double r = 0, c = 0;
  for (std::size_t i = 0; i < 3; ++i) {
    r += barycentric[i] * nodes[i].r;
    c += barycentric[i] * nodes[i].c;
  }
  const int shift = grid.level() - level;
  r = std::ldexp(r, shift);
  c = std::ldexp(c, shift);

  // The point lies in cell (r0, c0)'s rhombus, in one of its two equilateral triangles; the
  // Voronoi hexagons of a triangle's corners cover it, so the nearest node is a corner.
  const int n = grid.n();
  const int r0 = std::clamp(int(std::floor(r)), 0, n - 1);
  const int c0 = std::clamp(int(std::floor(c)), 0, 2 * n - 1);
  const double halfSqrt3 = std::sqrt(3.0) / 2;
  GridNode best{r0, c0};
  double bestSquared = 0;
  bool first = true;
  for (const GridNode corner : {GridNode{r0, c0}, GridNode{r0, c0 + 1}, GridNode{r0 + 1, c0}, GridNode{r0 + 1, c0 + 1}}) {
    const double dr = r - corner.r;
    const double dc = c - corner.c;
    const double dx = dc + dr / 2;
    const double dy = dr * halfSqrt3;
    const double squared = dx * dx + dy * dy;
    if (first || squared < bestSquared) {
      best = corner;
      bestSquared = squared;
      first = false;
    }
  }
  return grid.distinctId(best);
}

}  // namespace membrane::planner
