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

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "membrane/geometry/grid_field.hpp"

namespace membrane::physics {

/// K as a stencil on the grid: for distinct node i, K x at i = diagonal[i] x_i + sum_k
/// offDiagonal[i][k] x_{ring k}, with the ring of protocol::TetraGrid::neighbours.
class StiffnessStencil {
 public:
  /// positions: the (deformed or rest) surface, 3 components. invalid_argument otherwise;
  /// runtime_error naming the node if a triangle around it is degenerate.
  StiffnessStencil(const geometry::GridField& positions, double tension);

  std::size_t size() const { return diagonal_.size(); }
  /// y = K x over the distinct nodes (both of size() entries).
  void apply(std::span<const double> x, std::span<double> y) const;
  /// (K x)_i, unchecked, as sum_k K_ik (x_k - x_i) (K's rows sum to zero, so the constants
  /// are its null space to the last bit). Valence-3 rings are padded to six with weight 0 on
  /// the node itself, so every row is the same fixed-length loop.
  double row(std::size_t i, const double* x) const {
    const auto& w = offDiagonal_[i];
    const auto& ids = rings_[i].ids;
    double sum = 0;
    for (std::size_t k = 0; k < 6; ++k) sum += w[k] * (x[ids[k]] - x[i]);
    return sum;
  }

  /// Calls visit(i, (K x)_i) for every node in order: the sweep. Where every neighbour's id is
  /// within 32767 of the node's (any grid up to level 11), the ring is read as 16-bit offsets,
  /// 12 bytes a node instead of 24.
  template <class Visit>
  void sweep(const double* x, Visit&& visit) const {
    sweep(x, 0, size(), visit);
  }
  /// The same over the nodes begin <= i < end only (a partitioned peer's domain, range by range).
  template <class Visit>
  void sweep(const double* x, std::size_t begin, std::size_t end, Visit&& visit) const {
    if (!offsets_.empty()) {
      for (std::size_t i = begin; i < end; ++i) {
        const auto& w = offDiagonal_[i];
        const auto& o = offsets_[i];
        const double* xi = x + i;
        double sum = 0;
        for (std::size_t k = 0; k < 6; ++k) sum += w[k] * (xi[o[k]] - *xi);
        visit(i, sum);
      }
      return;
    }
    for (std::size_t i = begin; i < end; ++i) visit(i, row(i, x));
  }

  const std::vector<double>& diagonal() const { return diagonal_; }
  const std::vector<std::array<double, 6>>& offDiagonal() const { return offDiagonal_; }
  /// Each node's ring (its first `count` ids; the rest, padding, name the node itself).
  const std::vector<protocol::Neighbours>& rings() const { return rings_; }

 private:
  std::vector<double> diagonal_;
  std::vector<std::array<double, 6>> offDiagonal_;
  std::vector<protocol::Neighbours> rings_;
  std::vector<std::array<std::int16_t, 6>> offsets_;  // ring ids minus the node's; empty if one does not fit
};

/// The same K assembled triangle by triangle into a general sparse matrix (distinct nodes).
Eigen::SparseMatrix<double> assembleStiffness(const geometry::GridField& positions, double tension);

/// Lumped mass per distinct node: density times a third of the area of its triangles.
std::vector<double> lumpedMass(const geometry::GridField& positions, double density);

}  // namespace membrane::physics
