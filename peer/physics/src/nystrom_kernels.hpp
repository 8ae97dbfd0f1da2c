#pragma once
// The passes of the second-order methods (nystrom_integrators.cpp), compiled per instruction
// set as the sweep is (sweep_kernels.hpp: both builds give the same bits; private to
// peer/physics). Both methods integrate, over one step, the undamped system of
// u = e^(gamma tau) x (tau the time from the step's start, gamma = c / 2, c = B / M the same at
// every node):
//   u'' = A(u) = M^-1 (s f - K u) + q u,   s = e^(gamma tau),  q = gamma^2 - F / M,
// which is M x'' = f - B x' - (K + F) x exactly. Each stage is one sweep of K over the stage's
// position that also forms, node by node, what the next stage and the new state need: a stage
// reads and writes each vector once. The energy, where asked (mass set), is summed node by
// node in order (m v^2 + x (K x + F x), twice the energy) and returned added to e.

#include <cstddef>

#include "membrane/physics/membrane_operator.hpp"

namespace membrane::physics {

struct TransformedSystem {
  const double* inverseMass = nullptr;
  const double* f = nullptr;  // null: no load
  double q = 0;               // gamma^2 - F / M (1/s^2)
  double gamma = 0;           // c / 2 (1/s)
  // Set both for the energy (null: none): mass and foundation stiffness per node.
  const double* mass = nullptr;
  const double* foundation = nullptr;
};

// One build's passes, over the nodes begin <= i < end (a range of the domain).
struct NystromKernels {
  // a = A(y) with the load's factor s = load; with v (not null), the energy of (y, v).
  double (*acceleration)(const StiffnessStencil& K, const TransformedSystem& s, const double* y, double load,
                         const double* v, double* a, std::size_t begin, std::size_t end, double e);
  // Stormer-Verlet's opening kick and drift, node by node: p = v + gamma x + h/2 a, u = x + h p.
  void (*verletDrift)(const TransformedSystem& s, double h, const double* x, const double* v, const double* a,
                      double* u, double* p, std::size_t begin, std::size_t end);
  // The closing kick at tau = h over u: A = A(u) with s = e^(gamma h), pk = p + h/2 A; then back
  // to x with E = e^(-gamma h): x = E u, v = E pk - gamma x; and the next step's opening kick
  // and drift, for a step of h under the same forces, in its frame: p = E (pk + h/2 A) (its
  // start acceleration A(x) is E A), uNext = x + h p. The energy of the new (x, v).
  double (*verletClose)(const StiffnessStencil& K, const TransformedSystem& s, double h, const double* u, double* p,
                        double* x, double* v, double* uNext, std::size_t begin, std::size_t end, double e);
  // verlet4's force, from b = A(u) (u'' at every node, the neighbours' too): the modified
  // equation's aEff = b + h^2/12 u^(4), u^(4) = -M^-1 K b + q b + gamma^2 s M^-1 f, s = load.
  void (*modifiedForce)(const StiffnessStencil& K, const TransformedSystem& s, double h, const double* b, double load,
                        double* aEff, std::size_t begin, std::size_t end);
  // verlet4's closing kick at tau = h, from b = A(u) there: aEff as above (s = e^(gamma h)),
  // pk = p + h/2 aEff, the kicks' velocity (u(t + h) - u(t - h)) / 2h, which is u' + h^2/6 u^(3)
  // to fourth order. u^(3) at tau = h from b and bStart = prevScale * bPrev, u'' at tau = 0:
  // (b - bStart) / h + h/2 u^(4), to second order; the corrected velocity pk - h^2/6 u^(3) is
  // fourth order. Then back to x with E = e^(-gamma h): x = E u, v = E (pk - h^2/6 u^(3)) -
  // gamma x; and the next step's opening kick and drift, for a step of h under the same
  // forces, in its frame: p = E (pk + h/2 aEff), uNext = x + h p. The energy of the new (x, v),
  // K u read back from b.
  double (*modifiedClose)(const StiffnessStencil& K, const TransformedSystem& s, double h, const double* b,
                          const double* bPrev, double prevScale, const double* u, double* p, double* x, double* v,
                          double* uNext, std::size_t begin, std::size_t end, double e);
  // Nystrom's stage 1 over x (tau = 0): k1 = A(x); with p = v + gamma x: y2 = x + h/2 p + h^2/8 k1,
  // and the new state's running sums xo = x + h p, vo = p + h/6 k1; the energy of (x, v).
  double (*nystromStage1)(const StiffnessStencil& K, const TransformedSystem& s, double h, const double* x,
                          const double* v, double* k1, double* y2, double* xo, double* vo, std::size_t begin,
                          std::size_t end, double e);
  // Stage 2 over y2 (tau = h/2): k2 = A(y2); y3 = xo + h^2/2 k2, then xo += h^2/6 (k1 + 2 k2) and
  // vo += 2h/3 k2.
  void (*nystromStage2)(const StiffnessStencil& K, const TransformedSystem& s, double h, const double* y2,
                        const double* k1, double* y3, double* xo, double* vo, std::size_t begin, std::size_t end);
  // Stage 3 over y3 (tau = h): k3 = A(y3), vo += h/6 k3; then back to x: xo = E xo, vo = E vo - gamma xo.
  void (*nystromStage3)(const StiffnessStencil& K, const TransformedSystem& s, double h, const double* y3, double* xo,
                        double* vo, std::size_t begin, std::size_t end);
};

namespace baseline {
const NystromKernels& nystromKernels();
}
namespace avx2 {
const NystromKernels& nystromKernels();
}

}  // namespace membrane::physics
