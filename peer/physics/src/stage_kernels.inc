// The body of stage_kernels.hpp's loops, in the namespace MEMBRANE_KERNEL_NAMESPACE (one build a
// file: stage_kernels_baseline.cpp, stage_kernels_avx2.cpp).
#include <algorithm>
#include <cmath>
#include <utility>

#include "stage_kernels.hpp"

namespace membrane::physics::MEMBRANE_KERNEL_NAMESPACE {
namespace {

// sum_j c_j A_j[k] over the stages J..., written out: with no inner loop left, the loop over k
// is the one the compiler vectorises (left to right, as a loop would add).
template <std::size_t... J>
double combination(const double* c, const double* const* A, std::size_t k, std::index_sequence<J...>) {
  return (... + (c[J] * A[J][k]));
}

template <std::size_t I>
void combine(const double* __restrict x, const double* __restrict v, const double* const* A, const double* a,
             const double* aa, double hc, double h, double h2, double* __restrict X, double* __restrict V,
             std::size_t begin, std::size_t end) {
  constexpr auto earlier = std::make_index_sequence<I>{};
#pragma GCC ivdep  // the stage vectors never alias the outputs (too many pointers for GCC's runtime checks)
  for (std::size_t k = begin; k < end; ++k) {
    X[k] = x[k] + hc * v[k] + h2 * combination(aa, A, k, earlier);
    V[k] = v[k] + h * combination(a, A, k, earlier);
  }
}

template <std::size_t U>
void propagate(const double* __restrict x, const double* __restrict v, const double* const* A, const double* b,
               const double* bA, double h, double h2, double* __restrict xo, double* __restrict vo, std::size_t begin,
               std::size_t end) {
  constexpr auto used = std::make_index_sequence<U>{};
#pragma GCC ivdep
  for (std::size_t k = begin; k < end; ++k) {
    xo[k] = x[k] + h * v[k] + h2 * combination(bA, A, k, used);
    vo[k] = v[k] + h * combination(b, A, k, used);
  }
}

// sum of r[0..n) with four running sums (lanes the compiler keeps in vector registers).
double blockedSum(const double* r, std::size_t n) {
  double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
  std::size_t k = 0;
  for (; k + 4 <= n; k += 4) {
    s0 += r[k];
    s1 += r[k + 1];
    s2 += r[k + 2];
    s3 += r[k + 3];
  }
  for (; k < n; ++k) s0 += r[k];
  return (s0 + s1) + (s2 + s3);
}

template <std::size_t S>
double errorSum(const double* __restrict x, const double* __restrict v, const double* __restrict xo,
                const double* __restrict vo, const double* const* A, const double* e, const double* eA, double h,
                double h2, double absolute, double relative, double* __restrict r, std::size_t begin,
                std::size_t end) {
  constexpr auto all = std::make_index_sequence<S>{};
#pragma GCC ivdep
  for (std::size_t k = begin; k < end; ++k) {
    const double sx = absolute + relative * std::max(std::abs(x[k]), std::abs(xo[k]));
    const double sv = absolute + relative * std::max(std::abs(v[k]), std::abs(vo[k]));
    const double rx = h2 * combination(eA, A, k, all) / sx, rv = h * combination(e, A, k, all) / sv;
    r[k] = rx * rx + rv * rv;
  }
  return blockedSum(r + begin, end - begin);
}

StageKernels makeKernels() {
  StageKernels k;
  k.combine = {nullptr, combine<1>, combine<2>, combine<3>, combine<4>, combine<5>};
  k.propagate[6] = propagate<6>;
  k.errorSum[6] = errorSum<6>;
  k.errorSum[7] = errorSum<7>;
  return k;
}

}  // namespace

const StageKernels& stageKernels() {
  static const StageKernels kernels = makeKernels();
  return kernels;
}

}  // namespace membrane::physics::MEMBRANE_KERNEL_NAMESPACE
