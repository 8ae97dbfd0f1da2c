#pragma once
// Time integrators behind one interface (DESIGN.md, "Physics"). This first part has the
// fixed-step explicit ones: classical RK4 and symplectic (semi-implicit) Euler; the adaptive
// RKF45 and the implicit methods come with the rest of the physics issue. Integrators know
// the model only through MembraneModel::acceleration.

#include <cstddef>
#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "membrane/physics/membrane_model.hpp"

namespace membrane::physics {

struct State {
  std::vector<double> x;  // displacement along the rest normal, per distinct node
  std::vector<double> v;  // its rate
  double t = 0;
};

class Integrator {
 public:
  virtual ~Integrator() = default;
  virtual std::string_view name() const = 0;
  /// Advances state by dt with forces f (empty: none) held over the step.
  virtual void step(const MembraneModel& model, State& state, double dt, std::span<const double> f = {}) = 0;
  /// Evaluations of the right-hand side so far.
  std::size_t rhsEvaluations() const { return rhsEvaluations_; }

 protected:
  std::size_t rhsEvaluations_ = 0;
};

/// "rk4" or "symplectic_euler"; invalid_argument naming the value otherwise.
std::unique_ptr<Integrator> makeIntegrator(std::string_view name);

}  // namespace membrane::physics
