#include "membrane/geometry/butterfly.hpp"

#include "butterfly_kernels.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace membrane::geometry {

using protocol::GridNode;
using protocol::TetraGrid;

Subdivider::Subdivider(int levelFrom, int components, CornerRule rule)
    : levelFrom_(levelFrom), components_(components), rule_(rule), grid_(levelFrom), paddedCols_(2 * grid_.n() + 3) {
  if (levelFrom + 1 > protocol::kMaxLevel) {
    throw std::invalid_argument("cannot subdivide level " + std::to_string(levelFrom) + ": the finest level is " +
                                std::to_string(protocol::kMaxLevel));
  }
  if (components < 1 || components > 4) {
    throw std::invalid_argument("a grid field has 1 to 4 components per node, not " + std::to_string(components));
  }
  const int n = grid_.n();
  padded_.assign(std::size_t(n + 3) * std::size_t(paddedCols_) * std::size_t(components), 0.0);
  // Every padded position whose value is not its own: ghosts and in-grid duplicates.
  for (int r = -1; r <= n + 1; ++r) {
    for (int c = -1; c <= 2 * n + 1; ++c) {
      const GridNode p{r, c};
      const GridNode q = grid_.fold(p);
      if (q == p) continue;
      ghostTarget_.push_back(std::size_t(r + 1) * std::size_t(paddedCols_) + std::size_t(c + 1));
      ghostSource_.push_back(grid_.index(q));
    }
  }
}

void Subdivider::pad(const GridField& in) {
  const int n = grid_.n();
  const std::size_t k = std::size_t(components_);
  const std::size_t rowValues = std::size_t(2 * n + 1) * k;
  const double* src = in.values().data();
  for (int r = 0; r <= n; ++r) {
    std::copy_n(src + std::size_t(r) * rowValues, rowValues,
                padded_.data() + (std::size_t(r + 1) * std::size_t(paddedCols_) + 1) * k);
  }
  for (std::size_t g = 0; g < ghostTarget_.size(); ++g) {
    std::copy_n(src + ghostSource_[g] * k, k, padded_.data() + ghostTarget_[g] * k);
  }
}

void Subdivider::applyCornerRule(const GridField& in, GridField& out) const {
  const TetraGrid& fine = out.grid();
  const int k = components_;
  for (const GridNode v : grid_.tetrahedronVertices()) {
    const protocol::Neighbours ring = grid_.neighbours(grid_.distinctId(v));
    const double* center = in.at(v);
    for (int i = 0; i < 3; ++i) {
      const double* e0 = in.at(grid_.canonicalNode(ring.ids[std::size_t(i)]));
      const double* e1 = in.at(grid_.canonicalNode(ring.ids[std::size_t((i + 1) % 3)]));
      const double* e2 = in.at(grid_.canonicalNode(ring.ids[std::size_t((i + 2) % 3)]));
      // The new node on edge v -> v + e_i sits at lattice point 2v + e_i of the fine grid.
      const GridNode d = protocol::kLatticeDirections[std::size_t(i)];
      double* target = out.at(fine.fold({2 * v.r + d.r, 2 * v.c + d.c}));
      for (int j = 0; j < k; ++j) {
        target[j] = (5.0 / 12.0) * e0[j] + (-1.0 / 12.0) * e1[j] + (-1.0 / 12.0) * e2[j] + (3.0 / 4.0) * center[j];
      }
    }
  }
}

void Subdivider::apply(const GridField& in, GridField& out) {
  if (in.level() != levelFrom_ || in.components() != components_) {
    throw std::invalid_argument("subdivider for level " + std::to_string(levelFrom_) + " with " +
                                std::to_string(components_) + " components got a level-" + std::to_string(in.level()) +
                                " field with " + std::to_string(in.components()));
  }
  if (out.level() != levelFrom_ + 1 || out.components() != components_) {
    throw std::invalid_argument("subdivision output must be level " + std::to_string(levelFrom_ + 1) + " with " +
                                std::to_string(components_) + " components, not level " + std::to_string(out.level()) +
                                " with " + std::to_string(out.components()));
  }
  pad(in);
  const int n = grid_.n();
  double* dst = out.values().data();
  // The same passes with wider vectors where the CPU has them; the results are the same bits.
#if defined(__x86_64__)
  static const bool hasAvx2 = __builtin_cpu_supports("avx2");
#else
  constexpr bool hasAvx2 = false;
#endif
  if (hasAvx2) {
    avx2::butterflyPasses(components_, padded_.data(), paddedCols_, dst, n);
  } else {
    baseline::butterflyPasses(components_, padded_.data(), paddedCols_, dst, n);
  }
  if (rule_ == CornerRule::Zorin) applyCornerRule(in, out);
  // Twins across a seam sum the same stencil in another order: make them equal bit for bit.
  out.syncDuplicates();
}

double largestDetail(const GridField& coarse, const GridField& fine) {
  if (fine.level() != coarse.level() + 1 || coarse.components() != 3 || fine.components() != 3) {
    throw std::invalid_argument("the detail of a subdivision compares level-n positions with level-(n+1) positions");
  }
  const TetraGrid& g = coarse.grid();
  double worst = 0;
  for (protocol::DistinctId id = 0; id < g.distinctNodeCount(); ++id) {
    const GridNode p = g.canonicalNode(id);
    for (int k = 0; k < 3; ++k) {  // e0, e1, e2: every lattice edge once, from one of its ends
      const GridNode d = protocol::kLatticeDirections[std::size_t(k)];
      const double* a = coarse.at(p);
      const double* b = coarse.at(g.fold(p + d));
      const double* m = fine.at(fine.grid().fold({2 * p.r + d.r, 2 * p.c + d.c}));
      double d2 = 0;
      for (int i = 0; i < 3; ++i) d2 += (m[i] - 0.5 * (a[i] + b[i])) * (m[i] - 0.5 * (a[i] + b[i]));
      worst = std::max(worst, std::sqrt(d2));
    }
  }
  return worst;
}

GridField subdivide(const GridField& in, CornerRule rule) {
  GridField out(in.level() + 1, in.components());
  Subdivider(in.level(), in.components(), rule).apply(in, out);
  return out;
}

GridField subdivideTo(const GridField& in, int toLevel, CornerRule rule) {
  if (toLevel < in.level()) {
    throw std::invalid_argument("cannot subdivide level " + std::to_string(in.level()) + " down to level " +
                                std::to_string(toLevel));
  }
  GridField current = in;
  while (current.level() < toLevel) current = subdivide(current, rule);
  return current;
}

}  // namespace membrane::geometry
