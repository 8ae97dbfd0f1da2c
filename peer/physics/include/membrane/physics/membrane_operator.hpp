#pragma once
// peer/physics: the membrane's finite elements (this header; the equation of motion in
// membrane_model.hpp), its integrators (integrators.hpp), the CHOLMOD wrapper and the discrete
// modes, pokes as loads, and the simulator with its guards (simulator.hpp). Uses peer/geometry's
// grid fields and Eigen; knows nothing of re-meshing, the network or rendering.
//
// This header: the operators of M dv/dt = -B v - K x + f for x, the displacement of each
// distinct node along its rest normal (DESIGN.md, "Physics"):
//   K = T * the cotangent stiffness of linear triangles: K_ij = -T (cot a_ij + cot b_ij) / 2
//       for an edge (i, j) with opposite angles a_ij, b_ij, and K_ii = -sum_j K_ij
//       (units: T in N/m, K in N/m per metre of displacement);
//   M = density * one third of the areas of the triangles around a node (lumped, diagonal).
// K is stored as each node's stencil over its 6 (or 3) grid neighbours, the fast path; the
// general sparse assembly over triangles (Eigen) is the path it is checked against.

#include <Eigen/SparseCore>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "membrane/geometry/grid_field.hpp"

namespace membrane::physics {

/// Consecutive distinct nodes whose rings lie at the same id offsets: the grid's rows give
/// runs of about a row (a level-9 sphere: 3,580 runs, 146 nodes each on average).
struct StencilRun {
  std::uint32_t begin = 0, end = 0;       // [begin, end)
  std::array<std::int32_t, 6> offsets{};  // ring k of node i is i + offsets[k] (0: padding)
};

/// K as a stencil on the grid: for distinct node i, K x at i = diagonal[i] x_i + sum_k
/// weight(i, k) x_{ring k}, with the ring of protocol::TetraGrid::neighbours.
///
/// The sweep reads the rings as runs of one offset pattern (StencilRun) and the weights as six
/// columns (weight k of every node, then weight k + 1), so that within a run node i's six
/// neighbours are six streams at fixed distances and the loop over i vectorises: 48 bytes of
/// weights a node and no ring, against 24 + 12 of ids or offsets per node before.
class StiffnessStencil {
 public:
  /// positions: the (deformed or rest) surface, 3 components. invalid_argument otherwise;
  /// runtime_error naming the node if a triangle around it is degenerate.
  StiffnessStencil(const geometry::GridField& positions, double tension);

  std::size_t size() const { return diagonal_.size(); }
  /// y = K x over the distinct nodes (both of size() entries).
  void apply(std::span<const double> x, std::span<double> y) const;
  /// K_{i, ring k} (0 for padding).
  double weight(std::size_t i, std::size_t k) const { return weights_[k * size() + i]; }
  /// Weight k of every node, size() entries.
  const double* weightColumn(std::size_t k) const { return weights_.data() + k * size(); }

  /// (K x)_i, unchecked, as sum_k K_ik (x_k - x_i) (K's rows sum to zero, so the constants
  /// are its null space to the last bit). Valence-3 rings are padded to six with weight 0 on
  /// the node itself, so every row is the same fixed-length loop, and the sweep's sums are
  /// these, bit for bit.
  double row(std::size_t i, const double* x) const {
    const auto& ids = rings_[i].ids;
    double sum = 0;
    for (std::size_t k = 0; k < 6; ++k) sum += weight(i, k) * (x[ids[k]] - x[i]);
    return sum;
  }

  /// Calls visit(i, (K x)_i) for every node in order: the sweep.
  template <class Visit>
  void sweep(const double* x, Visit&& visit) const {
    sweep(x, 0, size(), visit);
  }
  /// The same over the nodes begin <= i < end only (a partitioned peer's domain, range by range).
  template <class Visit>
  void sweep(const double* x, std::size_t begin, std::size_t end, Visit&& visit) const {
    forEachRun(begin, end, [&](std::size_t from, std::size_t to, const std::array<std::int32_t, 6>& o) {
      for (std::size_t i = from; i < to; ++i) {
        const double xi = x[i];
        double sum = 0;
        for (std::size_t k = 0; k < 6; ++k) sum += weight(i, k) * (x[std::ptrdiff_t(i) + o[k]] - xi);
        visit(i, sum);
      }
    });
  }
  /// Calls f(from, to, offsets) for the parts of the runs within [begin, end), in order.
  template <class F>
  void forEachRun(std::size_t begin, std::size_t end, F&& f) const {
    if (begin >= end) return;
    auto run = std::upper_bound(runs_.begin(), runs_.end(), begin,
                                [](std::size_t id, const StencilRun& r) { return id < r.end; });
    for (; run != runs_.end() && run->begin < end; ++run) {
      f(std::max<std::size_t>(begin, run->begin), std::min<std::size_t>(end, run->end), run->offsets);
    }
  }

  const std::vector<double>& diagonal() const { return diagonal_; }
  /// Each node's ring (its first `count` ids; the rest, padding, name the node itself).
  const std::vector<protocol::Neighbours>& rings() const { return rings_; }
  const std::vector<StencilRun>& runs() const { return runs_; }

 private:
  std::vector<double> diagonal_;
  std::vector<double> weights_;  // 6 columns of size() entries
  std::vector<protocol::Neighbours> rings_;
  std::vector<StencilRun> runs_;
};

/// The same K assembled triangle by triangle into a general sparse matrix (distinct nodes).
Eigen::SparseMatrix<double> assembleStiffness(const geometry::GridField& positions, double tension);

/// Lumped mass per distinct node: density times a third of the area of its triangles.
std::vector<double> lumpedMass(const geometry::GridField& positions, double density);

}  // namespace membrane::physics
