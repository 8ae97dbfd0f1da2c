#pragma once
// Modified butterfly subdivision on the grid (Zorin, Schroeder, Sweldens 1996), level n -> n+1.
//
// Old nodes are copied: (r, c) -> (2r, 2c), bit for bit. Every new node is the midpoint of an
// edge p0 -> p0 + e_k and gets the regular 8-point mask
//   1/2 (p0 + p1) + 1/8 (p0+e_{k+1} + p0+e_{k-1}) - 1/16 (p0+e_{k+2} + p0+e_{k-2} + p1+e_{k+1} + p1+e_{k-1})
// (directions of protocol::kLatticeDirections). On the grid this is three convolutions, one
// per edge direction: along rows (new nodes at even row, odd column), along columns (odd row,
// even column) and along the diagonals (odd row, odd column). The input is read through a
// ghost border one node wide that fold() fills from across the seams.
//
// At the four valence-3 vertices the lattice sees each of their three neighbours twice, which
// is the paper's duplicated-edge rule: the original butterfly there, not smooth at valence 3.
// CornerRule::Zorin (the default) then rewrites the 12 corner edges with Zorin's valence-3
// rule 3/4 v + 5/12 e0 - 1/12 e1 - 1/12 e2; CornerRule::Paper keeps the lattice mask.

#include <vector>

#include "membrane/geometry/grid_field.hpp"
#include "membrane/protocol/corner_rule.hpp"

namespace membrane::geometry {

using protocol::CornerRule;  // the scene's vocabulary; protocol::toString / parseCornerRule spell it

/// Stateful subdivider for one input level and component count: keeps the ghost-padded
/// input buffer between calls, so repeated use allocates nothing.
class Subdivider {
 public:
  Subdivider(int levelFrom, int components, CornerRule rule = CornerRule::Zorin);

  int levelFrom() const { return levelFrom_; }
  CornerRule rule() const { return rule_; }

  /// out must have level levelFrom + 1 and the same components (invalid_argument otherwise).
  /// The input's duplicates need not be in sync: canonical values are used. The output's are.
  void apply(const GridField& in, GridField& out);

 private:
  void pad(const GridField& in);
  void applyCornerRule(const GridField& in, GridField& out) const;

  int levelFrom_;
  int components_;
  CornerRule rule_;
  protocol::TetraGrid grid_;
  int paddedCols_;
  std::vector<double> padded_;           // (N+3) x (2N+3) nodes, ghost border of one
  std::vector<std::size_t> ghostSource_; // padded index of every ghost node -> input grid index
  std::vector<std::size_t> ghostTarget_;
};

/// The detail subdivision added: the largest distance of a new node of `fine` (level n+1)
/// from the midpoint of its edge in `coarse` (level n). It goes to zero as the surface
/// converges. invalid_argument unless fine is one level above coarse, both positions.
double largestDetail(const GridField& coarse, const GridField& fine);

/// One call: level n -> n+1.
GridField subdivide(const GridField& in, CornerRule rule = CornerRule::Zorin);
/// Repeated: in's level -> toLevel (>= in's level).
GridField subdivideTo(const GridField& in, int toLevel, CornerRule rule = CornerRule::Zorin);

}  // namespace membrane::geometry
