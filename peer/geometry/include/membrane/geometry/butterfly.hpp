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

#include <cstddef>
#include <vector>

#include "membrane/geometry/grid_field.hpp"
#include "membrane/protocol/corner_rule.hpp"

namespace membrane::geometry {

using protocol::CornerRule;  // the scene's vocabulary; protocol::toString / parseCornerRule spell it

/// How Subdivider::apply writes its output. Streaming stores (x86-64 non-temporal stores)
/// bypass the caches: for an output larger than the share of the last-level cache one core
/// can count on (a quarter of it: the cache is shared with its neighbours) they save the read
/// of every output line before it is written, and the cached stores of a smaller output leave
/// it in cache for whoever reads it next. Automatic picks by that size. The bits are the same.
enum class OutputStores { Automatic, Cached, Streaming };

/// The last-level cache one core shares, in bytes, as Linux's sysfs gives it for CPU 0 (32
/// MiB where it says nothing). Automatic streams an output larger than this.
std::size_t lastLevelCacheBytes();

/// Stateful subdivider for one input level and component count: keeps its row buffers and
/// ghost lists between calls, so repeated use allocates nothing.
class Subdivider {
 public:
  Subdivider(int levelFrom, int components, CornerRule rule = CornerRule::Zorin);

  int levelFrom() const { return levelFrom_; }
  CornerRule rule() const { return rule_; }
  void setOutputStores(OutputStores stores) { stores_ = stores; }
  /// Whether apply streams its output past the caches (setOutputStores, or the output's size).
  bool streamsOutput() const;

  /// out must have level levelFrom + 1 and the same components (invalid_argument otherwise).
  /// The input's duplicates need not be in sync: canonical values are used. The output's are.
  void apply(const GridField& in, GridField& out);

 private:
  // Input row q (-1 .. N+1) with its ghost border, into one of the four row buffers; returns
  // its column 0.
  const double* fillRow(const GridField& in, int q, double* buffer) const;
  void applyCornerRule(const GridField& in, GridField& out) const;

  int levelFrom_;
  int components_;
  CornerRule rule_;
  OutputStores stores_ = OutputStores::Automatic;
  protocol::TetraGrid grid_;
  int paddedCols_;                         // 2N+3: the ghost column on either side
  std::vector<double> rows_;               // 4 padded rows, the ones the passes read
  // The padded positions whose value is not the input's own there (ghosts and in-grid
  // duplicates), row by row: for padded row p, entries ghostBegin_[p] .. ghostBegin_[p+1]
  // give the padded column and the input grid index it comes from.
  std::vector<std::size_t> ghostBegin_;
  std::vector<int> ghostColumn_;
  std::vector<std::size_t> ghostSource_;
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
