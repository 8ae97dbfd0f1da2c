#include "membrane/physics/membrane_operator.hpp"

#include "membrane/geometry/vec3.hpp"

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace membrane::physics {
namespace {

using geometry::Vec3;
using geometry::cross;
using geometry::dot;
using geometry::load;
using geometry::operator-;
using protocol::DistinctId;

// cot of the angle at o in the triangle (a, b, o).
double cotAt(const Vec3& o, const Vec3& a, const Vec3& b) {
  const Vec3 u = a - o, v = b - o;
  const Vec3 c = cross(u, v);
  const double s = std::sqrt(dot(c, c));
  if (!(s > 0)) throw std::runtime_error("stiffness: a degenerate triangle has no angles");
  return dot(u, v) / s;
}

void requirePositions(const geometry::GridField& positions) {
  if (positions.components() != 3) {
    throw std::invalid_argument("the membrane operators need positions (3 components), got " +
                                std::to_string(positions.components()));
  }
}

}  // namespace

StiffnessStencil::StiffnessStencil(const geometry::GridField& positions, double tension) {
  requirePositions(positions);
  const auto& grid = positions.grid();
  const std::size_t n = grid.distinctNodeCount();
  if (n > std::size_t(INT32_MAX)) throw std::invalid_argument("stiffness: " + std::to_string(n) + " nodes do not fit the runs' 32-bit ids");
  diagonal_.assign(n, 0.0);
  weights_.assign(6 * n, 0.0);
  rings_.resize(n);
  for (DistinctId i = 0; i < n; ++i) {
    rings_[i] = grid.neighbours(i);
    const auto& ring = rings_[i];
    const Vec3 p = load(positions, i);
    for (int k = 0; k < ring.count; ++k) {
      // Edge (i, ring k) lies in the triangles (i, ring k-1, ring k) and (i, ring k, ring k+1).
      const Vec3 q = load(positions, ring.ids[std::size_t(k)]);
      const Vec3 before = load(positions, ring.ids[std::size_t((k + ring.count - 1) % ring.count)]);
      const Vec3 after = load(positions, ring.ids[std::size_t((k + 1) % ring.count)]);
      double w;
      try {
        w = 0.5 * tension * (cotAt(before, p, q) + cotAt(after, p, q));
      } catch (const std::runtime_error&) {
        const auto node = grid.canonicalNode(i);
        throw std::runtime_error("stiffness: a triangle at grid node (" + std::to_string(node.r) + ", " +
                                 std::to_string(node.c) + ") is degenerate");
      }
      weights_[std::size_t(k) * n + i] = -w;
      diagonal_[i] += w;
    }
    for (int k = ring.count; k < 6; ++k) rings_[i].ids[std::size_t(k)] = i;  // padding, weight 0
  }
  for (std::size_t i = 0; i < n; ++i) {
    std::array<std::int32_t, 6> offsets;
    for (std::size_t k = 0; k < 6; ++k) offsets[k] = std::int32_t(std::int64_t(rings_[i].ids[k]) - std::int64_t(i));
    if (!runs_.empty() && runs_.back().offsets == offsets) {
      runs_.back().end = std::uint32_t(i + 1);
    } else {
      runs_.push_back({std::uint32_t(i), std::uint32_t(i + 1), offsets});
    }
  }
}

void StiffnessStencil::apply(std::span<const double> x, std::span<double> y) const {
  if (x.size() != size() || y.size() != size()) {
    throw std::invalid_argument("K x: vectors must have " + std::to_string(size()) + " entries");
  }
  sweep(x.data(), [&](std::size_t i, double Kx) { y[i] = Kx; });
}

Eigen::SparseMatrix<double> assembleStiffness(const geometry::GridField& positions, double tension) {
  requirePositions(positions);
  const auto& grid = positions.grid();
  const auto n = Eigen::Index(grid.distinctNodeCount());
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(12 * grid.triangleCount());
  for (protocol::FaceId f = 0; f < grid.triangleCount(); ++f) {
    const auto t = grid.triangle(f);
    for (int k = 0; k < 3; ++k) {
      // The corner t[k] is opposite the edge (t[k+1], t[k+2]).
      const DistinctId o = t[std::size_t(k)], a = t[std::size_t((k + 1) % 3)], b = t[std::size_t((k + 2) % 3)];
      const double w = 0.5 * tension * cotAt(load(positions, o), load(positions, a), load(positions, b));
      entries.emplace_back(a, b, -w);
      entries.emplace_back(b, a, -w);
      entries.emplace_back(a, a, w);
      entries.emplace_back(b, b, w);
    }
  }
  Eigen::SparseMatrix<double> K(n, n);
  K.setFromTriplets(entries.begin(), entries.end());
  return K;
}

std::vector<double> lumpedMass(const geometry::GridField& positions, double density) {
  requirePositions(positions);
  const auto& grid = positions.grid();
  std::vector<double> mass(grid.distinctNodeCount(), 0.0);
  for (protocol::FaceId f = 0; f < grid.triangleCount(); ++f) {
    const auto t = grid.triangle(f);
    const Vec3 a = load(positions, t[0]);
    const Vec3 c = cross(load(positions, t[1]) - a, load(positions, t[2]) - a);
    const double third = density * 0.5 * std::sqrt(dot(c, c)) / 3.0;
    for (const DistinctId v : t) mass[v] += third;
  }
  return mass;
}

}  // namespace membrane::physics
