#pragma once
// The sweep's hot loop, a = M^-1 (f - K x) - (B/M) v - (F/M) x over a range of distinct nodes,
// compiled per instruction set (private to peer/physics; MembraneModel::acceleration picks one).
// Where terms.mass is set, accelerate returns e plus the range's share of twice the energy,
// m v^2 + x (K x + F x) added node by node in order (so that a domain's ranges, passed e
// along, sum as one loop would); otherwise e.
// Both builds sum each node's six terms in the same order with the same operations, so their
// results are the same bits.

#include <cstddef>

#include "membrane/physics/membrane_operator.hpp"

namespace membrane::physics {

struct AccelerationTerms {
  const double* x = nullptr;
  const double* v = nullptr;
  const double* f = nullptr;  // null: no load
  const double* inverseMass = nullptr;
  double dampingRate = 0;     // B / M, a constant (damping / density)
  double foundationRate = 0;  // F / M, a constant
  double* a = nullptr;
  // Set both for the energy too (null: none): mass and foundation stiffness per node.
  const double* mass = nullptr;
  const double* foundation = nullptr;
};

namespace baseline {
double accelerate(const StiffnessStencil& K, const AccelerationTerms& t, std::size_t begin, std::size_t end, double e = 0);
}
namespace avx2 {
double accelerate(const StiffnessStencil& K, const AccelerationTerms& t, std::size_t begin, std::size_t end, double e = 0);
}

}  // namespace membrane::physics
