// The body of sweep_kernels.hpp's functions, in the namespace MEMBRANE_KERNEL_NAMESPACE (one
// build a file: sweep_kernels_baseline.cpp, sweep_kernels_avx2.cpp).
#include <algorithm>

#include "sweep_kernels.hpp"

namespace membrane::physics::MEMBRANE_KERNEL_NAMESPACE {
namespace {

// One run's part, `count` nodes from where the pointers start: node i's neighbours are the
// streams x0 .. x5 (x shifted by the run's offsets), so the loop over i is six shifted loads,
// six weight columns and the node's own x, v, M^-1 and a. The pointers are
// parameters marked restrict (GCC takes restrict from parameters, not from locals): a is
// written through nothing the loop reads, so it vectorises without run-time alias checks.
template <bool Loaded, bool Energy>
void run(std::size_t count, const double* __restrict x, const double* __restrict x0,
         const double* __restrict x1, const double* __restrict x2, const double* __restrict x3,
         const double* __restrict x4, const double* __restrict x5, const double* __restrict w0,
         const double* __restrict w1, const double* __restrict w2, const double* __restrict w3,
         const double* __restrict w4, const double* __restrict w5, const double* __restrict v,
         const double* __restrict f, const double* __restrict inverseMass, double cb, double cf,
         double* __restrict a, const double* __restrict mass, const double* __restrict foundation,
         double* __restrict terms) {
  for (std::size_t i = 0; i < count; ++i) {
    const double xi = x[i];
    // StiffnessStencil::row's sum, term by term in its order.
    double sum = 0;
    sum += w0[i] * (x0[i] - xi);
    sum += w1[i] * (x1[i] - xi);
    sum += w2[i] * (x2[i] - xi);
    sum += w3[i] * (x3[i] - xi);
    sum += w4[i] * (x4[i] - xi);
    sum += w5[i] * (x5[i] - xi);
    if constexpr (Loaded) {
      a[i] = inverseMass[i] * (f[i] - sum) - cb * v[i] - cf * xi;
    } else {
      a[i] = -inverseMass[i] * sum - cb * v[i] - cf * xi;
    }
    // Node i's share of twice the energy, MembraneModel::energy's term, for the caller to add
    // up in node order.
    if constexpr (Energy) terms[i] = mass[i] * v[i] * v[i] + xi * (sum + foundation[i] * xi);
  }
}

}  // namespace

double accelerate(const StiffnessStencil& K, const AccelerationTerms& t, std::size_t begin, std::size_t end, double e) {
  const bool energy = t.mass != nullptr;
  const auto kernel = t.f ? (energy ? run<true, true> : run<true, false>) : (energy ? run<false, true> : run<false, false>);
  // The energy's terms go through a buffer that stays in L1 and are added in node order, as
  // MembraneModel::energy adds them: the vectorised loop cannot carry an ordered sum.
  constexpr std::size_t kChunk = 256;
  double terms[kChunk];
  const double* x = t.x;
  K.forEachRun(begin, end, [&](std::size_t from, std::size_t to, const std::array<std::int32_t, 6>& o) {
    for (std::size_t start = from; start < to; start += kChunk) {
      const std::size_t stop = std::min(to, start + kChunk);
      // Every pointer starts at node `start` (its neighbour k at start + o[k], in the array):
      // the loop runs over the chunk's own indices.
      const std::ptrdiff_t i0 = std::ptrdiff_t(start);
      auto at = [i0](const double* p) { return p ? p + i0 : nullptr; };
      kernel(stop - start, x + i0, x + (i0 + o[0]), x + (i0 + o[1]), x + (i0 + o[2]), x + (i0 + o[3]), x + (i0 + o[4]),
             x + (i0 + o[5]), K.weightColumn(0) + i0, K.weightColumn(1) + i0, K.weightColumn(2) + i0,
             K.weightColumn(3) + i0, K.weightColumn(4) + i0, K.weightColumn(5) + i0, t.v + i0, at(t.f),
             t.inverseMass + i0, t.dampingRate, t.foundationRate, t.a + i0, at(t.mass), at(t.foundation), terms);
      if (energy) {
        for (std::size_t j = 0; j < stop - start; ++j) e += terms[j];
      }
    }
  });
  return e;
}

}  // namespace membrane::physics::MEMBRANE_KERNEL_NAMESPACE
