#include "membrane/physics/poke_loads.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <stdexcept>
#include <string>
#include <unordered_set>

#include "membrane/geometry/vec3.hpp"
#include "membrane/physics/membrane_operator.hpp"

namespace membrane::physics {
namespace {

using geometry::Vec3;
using geometry::dot;
using geometry::load;
using geometry::operator-;
using protocol::DistinctId;

void requireValid(const protocol::Poke& poke, const std::string& where) {
  if (const auto fault = protocol::validate(poke, where)) throw std::invalid_argument(*fault);
}

// The weights divided by their sum, so that they sum to 1 up to rounding (validate() lets
// the sum be off by kBarycentricTolerance).
std::array<double, 3> normalised(const std::array<double, 3>& b) {
  const double sum = b[0] + b[1] + b[2];
  return {b[0] / sum, b[1] / sum, b[2] / sum};
}

// The point of a face at given weights on the rest surface, read at the face's own grid nodes.
Vec3 pointOn(const geometry::GridField& rest, const GridPoint& at) {
  const auto nodes = rest.grid().faceNodes(at.face);
  Vec3 x{};
  for (std::size_t k = 0; k < 3; ++k) {
    const double* p = rest.at(nodes[k]);
    for (std::size_t j = 0; j < 3; ++j) x[j] += at.barycentric[k] * p[j];
  }
  return x;
}

// The containing face's distinct nodes, weighted by the barycentric weights, leaving out a
// node of weight 0 (a point on an edge or at a vertex); a node named twice (never on a valid
// grid, but cheap to guard) gets the sum of its weights.
std::vector<std::pair<DistinctId, double>> pointForce(const protocol::TetraGrid& grid, const GridPoint& at) {
  const protocol::Triangle t = grid.triangle(at.face);
  std::vector<std::pair<DistinctId, double>> weights;
  for (std::size_t k = 0; k < 3; ++k) {
    if (!(at.barycentric[k] > 0)) continue;
    const auto same = std::find_if(weights.begin(), weights.end(), [&](const auto& w) { return w.first == t[k]; });
    if (same != weights.end()) {
      same->second += at.barycentric[k];
    } else {
      weights.emplace_back(t[k], at.barycentric[k]);
    }
  }
  return weights;
}

}  // namespace

GridPoint locate(const protocol::Poke& poke, int level) {
  requireValid(poke, "poke");
  const protocol::TetraGrid target(level);  // throws for a bad level
  const std::array<double, 3> b = normalised(poke.barycentric);
  if (level == poke.level) return {poke.face, b};

  // The point in the lattice coordinates of the poke's grid, then of the target grid: a
  // power of two, so the scaling is exact.
  const auto nodes = protocol::TetraGrid(poke.level).faceNodes(poke.face);
  double r = 0, c = 0;
  for (std::size_t k = 0; k < 3; ++k) {
    r += b[k] * nodes[k].r;
    c += b[k] * nodes[k].c;
  }
  const double scale = std::ldexp(1.0, level - poke.level);
  const int n = target.n();
  // Rounding may put a point of the border a hair outside the strip; a point on row N or
  // column 2N belongs to the cell below or left of it.
  r = std::clamp(r * scale, 0.0, double(n));
  c = std::clamp(c * scale, 0.0, double(2 * n));
  const int r0 = std::clamp(int(std::floor(r)), 0, n - 1);
  const int c0 = std::clamp(int(std::floor(c)), 0, 2 * n - 1);
  const double u = std::clamp(r - r0, 0.0, 1.0);  // along e1 = (1, 0)
  const double v = std::clamp(c - c0, 0.0, 1.0);  // along e0 = (0, 1)

  GridPoint at;
  const protocol::FaceId cell = protocol::FaceId(2 * (r0 * 2 * n + c0));
  if (u + v <= 1) {  // half 0: (r0,c0) (r0,c0+1) (r0+1,c0)
    at.face = cell;
    at.barycentric = {std::max(0.0, 1 - u - v), v, u};
  } else {  // half 1: (r0,c0+1) (r0+1,c0+1) (r0+1,c0)
    at.face = cell + 1;
    at.barycentric = {1 - u, std::max(0.0, u + v - 1), 1 - v};
  }
  return at;
}

PokeLoads::PokeLoads(const geometry::GridField& rest, std::span<const protocol::Poke> pokes)
    : rest_(rest), area_(lumpedMass(rest, 1.0)) {  // lumpedMass rejects a field that is not positions
  pokes_.reserve(pokes.size());
  for (const protocol::Poke& poke : pokes) add(poke);
}

void PokeLoads::add(const protocol::Poke& poke) {
  requireValid(poke, "poke[" + std::to_string(pokes_.size()) + "]");
  const protocol::TetraGrid& grid = rest_.grid();
  const GridPoint at = locate(poke, rest_.level());
  const Vec3 x = pointOn(rest_, at);

  // The nodes within the radius, found by a breadth-first walk over the grid from the
  // containing face. It expands from every node i with |x_i - x| < radius + l_i, l_i the
  // longest edge at i, not only from the nodes inside: the straight segment from x to a node
  // inside crosses triangles whose vertices v all lie within radius + l_v, so on a flat mesh
  // the walk finds every node inside, however obtuse the triangles. It costs the nodes near the
  // disc, not all of them. On a curved surface it finds the patch under the poke (on the sphere
  // exactly the nodes a full scan finds, see the tests); a node within the radius in space but
  // across a gap wider than the edges there (the far side of a thin part) is not under the
  // poke and gets nothing.
  std::vector<std::pair<DistinctId, double>> weights;
  if (poke.radius > 0) {
    const double r2 = poke.radius * poke.radius;
    const protocol::Triangle seeds = grid.triangle(at.face);
    std::unordered_set<DistinctId> seen(seeds.begin(), seeds.end());
    std::deque<DistinctId> queue(seeds.begin(), seeds.end());
    double sum = 0;
    while (!queue.empty()) {
      const DistinctId i = queue.front();
      queue.pop_front();
      const Vec3 xi = load(rest_, i);
      const Vec3 d = xi - x;
      const double q = dot(d, d) / r2;  // (d/r)^2
      if (q < 1) {
        const double w = (1 - q) * (1 - q) * area_[i];
        weights.emplace_back(i, w);
        sum += w;
      }
      const protocol::Neighbours ring = grid.neighbours(i);
      double longest2 = 0;
      for (int k = 0; k < ring.count; ++k) {
        const Vec3 e = load(rest_, ring.ids[std::size_t(k)]) - xi;
        longest2 = std::max(longest2, dot(e, e));
      }
      const double reach = poke.radius + std::sqrt(longest2);
      if (!(dot(d, d) < reach * reach)) continue;
      for (int k = 0; k < ring.count; ++k) {
        const DistinctId j = ring.ids[std::size_t(k)];
        if (seen.insert(j).second) queue.push_back(j);
      }
    }
    if (sum > 0) {
      for (auto& w : weights) w.second /= sum;
    } else {
      weights.clear();  // nothing strictly inside: a point force
    }
  }
  if (weights.empty()) weights = pointForce(grid, at);
  std::sort(weights.begin(), weights.end());
  pokes_.push_back({poke, std::move(weights)});
}

bool PokeLoads::forcesAt(double t, std::span<double> f) const {
  if (f.size() != rest_.grid().distinctNodeCount()) {
    throw std::invalid_argument("poke forces: f has " + std::to_string(f.size()) + " entries, the level-" +
                                std::to_string(rest_.level()) + " surface has " +
                                std::to_string(rest_.grid().distinctNodeCount()) + " distinct nodes");
  }
  std::fill(f.begin(), f.end(), 0.0);
  bool any = false;
  for (const Load& load : pokes_) {
    const protocol::Poke& p = load.poke;
    if (!(p.onsetSeconds <= t && t < p.onsetSeconds + p.durationSeconds)) continue;
    any = true;
    for (const auto& [id, w] : load.weights) f[id] += p.forceNewtons * w;
  }
  return any;
}

std::optional<double> PokeLoads::nextChange(double t) const {
  double next = std::numeric_limits<double>::infinity();
  for (const Load& load : pokes_) {
    const double on = load.poke.onsetSeconds;
    const double off = on + load.poke.durationSeconds;
    if (on > t) next = std::min(next, on);
    if (off > t) next = std::min(next, off);
  }
  if (next == std::numeric_limits<double>::infinity()) return std::nullopt;
  return next;
}

}  // namespace membrane::physics
