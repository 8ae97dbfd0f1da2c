#pragma once
// The embedded Runge-Kutta pairs' stage loops (integrators.cpp's EmbeddedRk), compiled per
// instruction set as the sweep is (sweep_kernels.hpp: both builds give the same bits; private to
// peer/physics). Stage accelerations A_j are whole vectors; every loop runs over the nodes
// begin <= k < end of one range of the domain, and sums each node's terms left to right.

#include <array>
#include <cstddef>

namespace membrane::physics {

struct StageKernels {
  // A stage's position and rate from the I earlier stages (index I, 1 .. 5: both pairs' inner
  // stages):
  // X = x + hc v + h2 sum_j aa_j A_j, V = v + h sum_j a_j A_j.
  using Combine = void (*)(const double* x, const double* v, const double* const* A, const double* a, const double* aa,
                           double hc, double h, double h2, double* X, double* V, std::size_t begin, std::size_t end);
  // The propagated solution from the first U stages (index U, 6 for both pairs here):
  // xo = x + h v + h2 sum_j bA_j A_j, vo = v + h sum_j b_j A_j.
  using Propagate = void (*)(const double* x, const double* v, const double* const* A, const double* b, const double* bA,
                             double h, double h2, double* xo, double* vo, std::size_t begin, std::size_t end);
  // The sum of squares of the scaled error estimate over x and v from all S stages (index S,
  // 6 or 7), through the scratch r (per node, then four running sums): with scales
  // abs + rel max(|y|, |yo|), rx = h2 sum_j eA_j A_j / sx and rv = h sum_j e_j A_j / sv.
  using ErrorSum = double (*)(const double* x, const double* v, const double* xo, const double* vo, const double* const* A,
                              const double* e, const double* eA, double h, double h2, double absolute, double relative,
                              double* r, std::size_t begin, std::size_t end);
  std::array<Combine, 6> combine{};
  std::array<Propagate, 8> propagate{};
  std::array<ErrorSum, 8> errorSum{};
};

namespace baseline {
const StageKernels& stageKernels();
}
namespace avx2 {
const StageKernels& stageKernels();
}

}  // namespace membrane::physics
