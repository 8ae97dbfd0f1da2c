#pragma once
// peer/geometry: the surface on the tetrahedral grid and what is computed from it alone:
// grid fields, the regular sphere, butterfly subdivision, surfaces and normals, export. It
// knows nothing of re-meshing (peer/remesh), physics, the network or rendering; it uses
// protocol/ (the grid), plain arrays (no Eigen) and assimp, for export only.
//
// This header: GridField, any per-node field (positions: 3 components, a scalar: 1) stored on
// every node of the (N+1) x (2N+1) grid, duplicated seam nodes included, row-major, the
// components of a node side by side.

#include <cstddef>
#include <span>
#include <vector>

#include "membrane/geometry/vec3.hpp"
#include "membrane/protocol/tetra_grid.hpp"

namespace membrane::geometry {

class GridField {
 public:
  /// Zero-filled field; invalid_argument for a bad level or components outside 1..4.
  GridField(int level, int components);

  const protocol::TetraGrid& grid() const { return grid_; }
  int level() const { return grid_.level(); }
  int components() const { return components_; }

  std::span<double> values() { return values_; }
  std::span<const double> values() const { return values_; }

  /// The components of grid node p (inside the grid).
  double* at(protocol::GridNode p) { return values_.data() + grid_.index(p) * std::size_t(components_); }
  const double* at(protocol::GridNode p) const { return values_.data() + grid_.index(p) * std::size_t(components_); }
  /// The components of a distinct node, read at its canonical grid node.
  const double* at(protocol::DistinctId id) const { return at(grid_.canonicalNode(id)); }

  /// Copy every canonical node's value onto its duplicates (the paper's "offsets").
  void syncDuplicates();
  /// Largest |duplicate - canonical| over all duplicated nodes and components; 0 when in sync.
  double maxDuplicateMismatch() const;

 private:
  protocol::TetraGrid grid_;
  int components_;
  std::vector<double> values_;
};

}  // namespace membrane::geometry

namespace membrane::geometry {

/// The field on a coarser grid: the coarse grid's nodes are fine nodes (node (r, c) of level L
/// is node (r, c) * 2^(G - L) of level G), so this samples, exactly. invalid_argument unless
/// 1 <= level <= fine.level().
GridField restrictTo(const GridField& fine, int level);

/// The position (or any 3 components) of a distinct node of a field.
inline Vec3 load(const GridField& f, protocol::DistinctId id) {
  const double* p = f.at(id);
  return {p[0], p[1], p[2]};
}

}  // namespace membrane::geometry
