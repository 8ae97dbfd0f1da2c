#include "membrane/geometry/butterfly.hpp"

#include "butterfly_kernels.hpp"
#include "membrane/geometry/cpu.hpp"

#include <algorithm>
#include <fstream>
#include <cmath>
#include <stdexcept>
#include <string>

#if defined(__x86_64__)
#include <emmintrin.h>
#endif

namespace membrane::geometry {

using protocol::GridNode;
using protocol::TetraGrid;

// The last-level cache of CPU 0 as Linux's sysfs gives it ("32768K"): the cache one core
// shares with its neighbours. sysconf(_SC_LEVEL3_CACHE_SIZE) can give the whole package's
// (384 MiB seen on a 32 MiB-per-complex EPYC), which is not what one core's stores reach.
std::size_t lastLevelCacheBytes() {
  static const std::size_t bytes = [] {
    for (const char* index : {"index3", "index2"}) {
      std::ifstream file(std::string("/sys/devices/system/cpu/cpu0/cache/") + index + "/size");
      std::size_t value = 0;
      char unit = 0;
      if (file >> value && value > 0) {
        file >> unit;
        return value << (unit == 'K' ? 10 : unit == 'M' ? 20 : 0);
      }
    }
    return std::size_t(32) << 20;
  }();
  return bytes;
}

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
  rows_.assign(4 * std::size_t(paddedCols_) * std::size_t(components), 0.0);
  // Every padded position whose value is not its own: ghosts and in-grid duplicates.
  ghostBegin_.push_back(0);
  for (int r = -1; r <= n + 1; ++r) {
    for (int c = -1; c <= 2 * n + 1; ++c) {
      const GridNode p{r, c};
      const GridNode q = grid_.fold(p);
      if (q == p) continue;
      ghostColumn_.push_back(c + 1);
      ghostSource_.push_back(grid_.index(q));
    }
    ghostBegin_.push_back(ghostColumn_.size());
  }
}

bool Subdivider::streamsOutput() const {
  if (stores_ != OutputStores::Automatic) return stores_ == OutputStores::Streaming;
  const std::size_t n = std::size_t(grid_.n());
  const std::size_t outputBytes = (2 * n + 1) * (4 * n + 1) * std::size_t(components_) * sizeof(double);
  // A quarter of the cache this core shares. Measured here (32 MiB, medians of 8 alternating
  // runs): level 8 -> 9 (12.6 MB out) 1.24 ms streaming against 1.42 ms cached; 7 -> 8 (3.2 MB)
  // 0.23 ms cached against 0.30 ms streaming.
  return outputBytes > lastLevelCacheBytes() / 4;
}

const double* Subdivider::fillRow(const GridField& in, int q, double* buffer) const {
  const int n = grid_.n();
  const std::size_t k = std::size_t(components_);
  const std::size_t rowValues = std::size_t(2 * n + 1) * k;
  const double* src = in.values().data();
  if (q >= 0 && q <= n) {
    std::fill_n(buffer, k, 0.0);
    std::copy_n(src + std::size_t(q) * rowValues, rowValues, buffer + k);
    std::fill_n(buffer + k + rowValues, k, 0.0);
  } else {
    std::fill_n(buffer, std::size_t(paddedCols_) * k, 0.0);
  }
  const std::size_t p = std::size_t(q + 1);
  for (std::size_t g = ghostBegin_[p]; g < ghostBegin_[p + 1]; ++g) {
    std::copy_n(src + ghostSource_[g] * k, k, buffer + std::size_t(ghostColumn_[g]) * k);
  }
  return buffer + k;
}

namespace {

void streamFence() {
#if defined(__x86_64__)
  _mm_sfence();  // the streamed lines are visible before anything after them
#endif
}

}  // namespace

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
  const int n = grid_.n();
  const std::size_t k = std::size_t(components_);
  const std::size_t outRow = std::size_t(4 * n + 1) * k;
  const bool streaming = streamsOutput();
  // The same passes with wider vectors where the CPU has them; the results are the same bits.
  const bool hasAvx2 = cpuHasAvx2() && cpuHasFma();
  const auto evenRow = hasAvx2 ? avx2::butterflyEvenRow : baseline::butterflyEvenRow;
  const auto oddRow = hasAvx2 ? avx2::butterflyOddRow : baseline::butterflyOddRow;
  // Output rows 2r and 2r+1 read input rows r-1 .. r+2: four row buffers, each input row
  // copied in once (with its ghosts) as the window moves up.
  const std::size_t rowStride = std::size_t(paddedCols_) * k;
  const double* row[4];
  auto slot = [&](int q) { return std::size_t(q + 1) % 4; };
  for (int q = -1; q <= std::min(2, n + 1); ++q) row[slot(q)] = fillRow(in, q, rows_.data() + slot(q) * rowStride);
  double* dst = out.values().data();
  for (int r = 0; r <= n; ++r) {
    double* target = dst + std::size_t(2 * r) * outRow;
    evenRow(components_, row[slot(r + 1)], row[slot(r)], row[slot(r - 1)], target, n, streaming);
    if (r < n) oddRow(components_, row[slot(r - 1)], row[slot(r)], row[slot(r + 1)], row[slot(r + 2)], target + outRow, n, streaming);
    if (r + 3 <= n + 1) row[slot(r + 3)] = fillRow(in, r + 3, rows_.data() + slot(r + 3) * rowStride);
  }
  if (streaming) streamFence();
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
