#include "membrane/physics/integrators.hpp"

#include <stdexcept>
#include <string>

namespace membrane::physics {
namespace {

// Classical fourth-order Runge-Kutta on y = (x, v), y' = (v, a(x, v)).
class Rk4 final : public Integrator {
 public:
  std::string_view name() const override { return "rk4"; }
  void step(const MembraneModel& model, State& s, double dt, std::span<const double> f) override {
    const std::size_t n = model.size();
    resize(n);
    // k1
    model.acceleration(s.x, s.v, f, a1_);
    for (std::size_t i = 0; i < n; ++i) {
      x_[i] = s.x[i] + 0.5 * dt * s.v[i];
      v_[i] = s.v[i] + 0.5 * dt * a1_[i];
    }
    v2_ = v_;
    model.acceleration(x_, v_, f, a2_);
    for (std::size_t i = 0; i < n; ++i) {
      x_[i] = s.x[i] + 0.5 * dt * v2_[i];
      v_[i] = s.v[i] + 0.5 * dt * a2_[i];
    }
    v3_ = v_;
    model.acceleration(x_, v_, f, a3_);
    for (std::size_t i = 0; i < n; ++i) {
      x_[i] = s.x[i] + dt * v3_[i];
      v_[i] = s.v[i] + dt * a3_[i];
    }
    model.acceleration(x_, v_, f, a4_);
    for (std::size_t i = 0; i < n; ++i) {
      s.x[i] += dt / 6.0 * (s.v[i] + 2.0 * v2_[i] + 2.0 * v3_[i] + v_[i]);
      s.v[i] += dt / 6.0 * (a1_[i] + 2.0 * a2_[i] + 2.0 * a3_[i] + a4_[i]);
    }
    s.t += dt;
    rhsEvaluations_ += 4;
  }

 private:
  void resize(std::size_t n) {
    if (x_.size() == n) return;
    for (auto* w : {&x_, &v_, &v2_, &v3_, &a1_, &a2_, &a3_, &a4_}) w->assign(n, 0.0);
  }
  std::vector<double> x_, v_, v2_, v3_, a1_, a2_, a3_, a4_;
};

// Symplectic Euler: v += dt a(x, v), then x += dt v (with the new v).
class SymplecticEuler final : public Integrator {
 public:
  std::string_view name() const override { return "symplectic_euler"; }
  void step(const MembraneModel& model, State& s, double dt, std::span<const double> f) override {
    a_.resize(model.size());
    model.acceleration(s.x, s.v, f, a_);
    for (std::size_t i = 0; i < model.size(); ++i) {
      s.v[i] += dt * a_[i];
      s.x[i] += dt * s.v[i];
    }
    s.t += dt;
    rhsEvaluations_ += 1;
  }

 private:
  std::vector<double> a_;
};

}  // namespace

std::unique_ptr<Integrator> makeIntegrator(std::string_view name) {
  if (name == "rk4") return std::make_unique<Rk4>();
  if (name == "symplectic_euler") return std::make_unique<SymplecticEuler>();
  throw std::invalid_argument("unknown integrator \"" + std::string(name) + "\" (this build has rk4, symplectic_euler)");
}

}  // namespace membrane::physics
