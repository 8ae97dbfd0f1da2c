#include "membrane/physics/integrators.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <limits>
#include <stdexcept>
#include <string>

#include "implicit.hpp"

namespace membrane::physics {
namespace {

void resize(State& s, std::size_t n) {
  s.x.resize(n);
  s.v.resize(n);
}

// An explicit Runge-Kutta tableau, lower triangular, with the weights of the propagated solution.
template <int S>
struct Tableau {
  std::array<std::array<double, S>, S> a{};
  std::array<double, S> b{};
};

// |R(z)| for the tableau's stability function R(z) = 1 + z b'(I - zA)^-1 1, stage by stage.
template <int S>
double amplification(const Tableau<S>& t, std::complex<double> z) {
  std::array<std::complex<double>, S> k{};
  std::complex<double> r = 1.0;
  for (int i = 0; i < S; ++i) {
    std::complex<double> y = 1.0;
    for (int j = 0; j < i; ++j) y += t.a[std::size_t(i)][std::size_t(j)] * k[std::size_t(j)];
    k[std::size_t(i)] = z * y;
    r += t.b[std::size_t(i)] * k[std::size_t(i)];
  }
  return std::abs(r);
}

// The largest h with |R(h lambda)| <= 1.05 for every eigenvalue of the first-order system with
// this spectrum (MembraneModel::Spectrum): the overdamped ones on the real axis down to
// -2 zeta, the underdamped -zeta +- i sqrt(w^2 - zeta^2) for w up to w_max, sampled. The
// slack is for Fehlberg's 4th-order formula, whose region misses the imaginary axis: it grows
// undamped modes by up to 3% a step for |h lambda| < 2.3, is damping from 2.3 to 3.2 and
// unstable beyond; the growth below 2.3 is the error control's to catch, the edge at 3.2 is
// where its step settles on a stiff problem.
template <int S>
double rkStableStep(const Tableau<S>& t, const MembraneModel::Spectrum& s) {
  const double wMax = std::sqrt(s.omegaMaxSquared), zeta = s.zeta;
  // Along the ray z = r e^{i theta} (theta from the negative real axis), the first r leaving
  // the region, scanning outward.
  auto boundary = [&](double theta) {
    const std::complex<double> direction = std::polar(1.0, M_PI - theta);
    double r = 0;
    for (; r < 8; r += 2e-3) {
      if (amplification(t, (r + 2e-3) * direction) > 1.05) break;
    }
    return r;
  };
  double h = std::numeric_limits<double>::infinity();
  if (zeta > 0) h = std::min(h, boundary(0) / (2 * zeta));  // the overdamped extreme
  if (wMax > zeta) {
    constexpr int samples = 24;
    for (int k = 1; k <= samples; ++k) {
      const double w = zeta + (wMax - zeta) * double(k) / samples;
      h = std::min(h, boundary(std::acos(std::min(1.0, zeta / w))) / w);
    }
  }
  return h;
}

const Tableau<4>& rk4Tableau() {
  static const Tableau<4> t{{{{0, 0, 0, 0}, {0.5, 0, 0, 0}, {0, 0.5, 0, 0}, {0, 0, 1, 0}}}, {1.0 / 6, 1.0 / 3, 1.0 / 3, 1.0 / 6}};
  return t;
}

// Fehlberg's 4(5) pair; b is the 4th-order (propagated) solution, e = b5 - b4 the error.
const Tableau<6>& rkf45Tableau() {
  static const Tableau<6> t{{{{0, 0, 0, 0, 0, 0},
                              {1.0 / 4, 0, 0, 0, 0, 0},
                              {3.0 / 32, 9.0 / 32, 0, 0, 0, 0},
                              {1932.0 / 2197, -7200.0 / 2197, 7296.0 / 2197, 0, 0, 0},
                              {439.0 / 216, -8.0, 3680.0 / 513, -845.0 / 4104, 0, 0},
                              {-8.0 / 27, 2.0, -3544.0 / 2565, 1859.0 / 4104, -11.0 / 40, 0}}},
                            {25.0 / 216, 0, 1408.0 / 2565, 2197.0 / 4104, -1.0 / 5, 0}};
  return t;
}
constexpr std::array<double, 6> kRkf45Error{1.0 / 360, 0, -128.0 / 4275, -2197.0 / 75240, 1.0 / 50, 2.0 / 55};

// Classical fourth-order Runge-Kutta on y = (x, v), y' = (v, a(x, v)).
class Rk4 final : public Integrator {
 public:
  std::string_view name() const override { return "rk4"; }
  StepResult attempt(const MembraneModel& model, const State& s, State& to, double dt, std::span<const double> f) override {
    const std::size_t n = model.size();
    if (x_.size() != n) {
      for (auto* w : {&x_, &v_, &v2_, &v3_, &a1_, &a2_, &a3_, &a4_}) w->assign(n, 0.0);
    }
    resize(to, n);
    StepResult result{true, 0, dt, 0};
    model.acceleration(s.x, s.v, f, a1_, &result.startEnergy);
    for (std::size_t i = 0; i < n; ++i) {
      x_[i] = s.x[i] + 0.5 * dt * s.v[i];
      v2_[i] = s.v[i] + 0.5 * dt * a1_[i];
    }
    model.acceleration(x_, v2_, f, a2_);
    for (std::size_t i = 0; i < n; ++i) {
      x_[i] = s.x[i] + 0.5 * dt * v2_[i];
      v3_[i] = s.v[i] + 0.5 * dt * a2_[i];
    }
    model.acceleration(x_, v3_, f, a3_);
    for (std::size_t i = 0; i < n; ++i) {
      x_[i] = s.x[i] + dt * v3_[i];
      v_[i] = s.v[i] + dt * a3_[i];
    }
    model.acceleration(x_, v_, f, a4_);
    for (std::size_t i = 0; i < n; ++i) {
      to.x[i] = s.x[i] + dt / 6.0 * (s.v[i] + 2.0 * v2_[i] + 2.0 * v3_[i] + v_[i]);
      to.v[i] = s.v[i] + dt / 6.0 * (a1_[i] + 2.0 * a2_[i] + 2.0 * a3_[i] + a4_[i]);
    }
    to.t = s.t + dt;
    rhsEvaluations_ += 4;
    return result;
  }
  double stableStep(const MembraneModel::Spectrum& s) const override { return rkStableStep(rk4Tableau(), s); }

 private:
  std::vector<double> x_, v_, v2_, v3_, a1_, a2_, a3_, a4_;
};

// Symplectic Euler: v += dt a(x, v), then x += dt v (with the new v).
class SymplecticEuler final : public Integrator {
 public:
  std::string_view name() const override { return "symplectic_euler"; }
  StepResult attempt(const MembraneModel& model, const State& s, State& to, double dt, std::span<const double> f) override {
    const std::size_t n = model.size();
    resize(to, n);
    StepResult result{true, 0, dt, 0};
    model.acceleration(s.x, s.v, f, to.v, &result.startEnergy);  // to.v holds a for now
    for (std::size_t i = 0; i < n; ++i) {
      to.v[i] = s.v[i] + dt * to.v[i];
      to.x[i] = s.x[i] + dt * to.v[i];
    }
    to.t = s.t + dt;
    rhsEvaluations_ += 1;
    return result;
  }
  // On a mode (w, zeta) the step's matrix has determinant 1 - 2 h zeta and trace
  // 2 - h^2 w^2 - 2 h zeta: stable while h^2 w^2 + 4 h zeta <= 4, worst at w_max.
  double stableStep(const MembraneModel::Spectrum& s) const override {
    const double w2 = s.omegaMaxSquared, zeta = s.zeta;
    if (!(w2 > 0)) return zeta > 0 ? 1 / zeta : std::numeric_limits<double>::infinity();
    return 2 * (std::sqrt(zeta * zeta + w2) - zeta) / w2;
  }
};

// Runge-Kutta-Fehlberg 4(5), adaptive; see the header for the error norm and what is propagated.
class Rkf45 final : public Integrator {
 public:
  explicit Rkf45(const Tolerances& tolerances) : tol_(tolerances) {}
  std::string_view name() const override { return "rkf45"; }
  bool adaptive() const override { return true; }

  StepResult attempt(const MembraneModel& model, const State& s, State& to, double dt, std::span<const double> f) override {
    const auto& t = rkf45Tableau();
    const std::size_t n = model.size();
    if (X_.size() != n) {
      X_.assign(n, 0.0);
      for (auto& w : V_) w.assign(n, 0.0);
      for (auto& w : A_) w.assign(n, 0.0);
    }
    resize(to, n);
    StepResult result{false, 0, dt, 0};
    // Stage i at X = x + h sum_j a_ij V_j, V = v + h sum_j a_ij A_j; its slope is (V, a(X, V)).
    model.acceleration(s.x, s.v, f, A_[0], &result.startEnergy);
    std::copy(s.v.begin(), s.v.end(), V_[0].begin());
    for (int i = 1; i < 6; ++i) {
      const auto& row = t.a[std::size_t(i)];
      auto& Vi = V_[std::size_t(i)];
      for (std::size_t k = 0; k < n; ++k) {
        double dx = 0, dv = 0;
        for (int j = 0; j < i; ++j) {
          dx += row[std::size_t(j)] * V_[std::size_t(j)][k];
          dv += row[std::size_t(j)] * A_[std::size_t(j)][k];
        }
        X_[k] = s.x[k] + dt * dx;
        Vi[k] = s.v[k] + dt * dv;
      }
      model.acceleration(X_, Vi, f, A_[std::size_t(i)]);
    }
    rhsEvaluations_ += 6;
    // The 4th-order solution and the RMS of the scaled error estimate over x and v.
    double sum = 0;
    for (std::size_t k = 0; k < n; ++k) {
      double dx = 0, dv = 0, ex = 0, ev = 0;
      for (int j = 0; j < 6; ++j) {
        dx += t.b[std::size_t(j)] * V_[std::size_t(j)][k];
        dv += t.b[std::size_t(j)] * A_[std::size_t(j)][k];
        ex += kRkf45Error[std::size_t(j)] * V_[std::size_t(j)][k];
        ev += kRkf45Error[std::size_t(j)] * A_[std::size_t(j)][k];
      }
      to.x[k] = s.x[k] + dt * dx;
      to.v[k] = s.v[k] + dt * dv;
      const double sx = tol_.absolute + tol_.relative * std::max(std::abs(s.x[k]), std::abs(to.x[k]));
      const double sv = tol_.absolute + tol_.relative * std::max(std::abs(s.v[k]), std::abs(to.v[k]));
      sum += (dt * ex / sx) * (dt * ex / sx) + (dt * ev / sv) * (dt * ev / sv);
    }
    const double error = std::sqrt(sum / double(2 * n));
    result.error = error;
    // The estimate is O(h^5): the classical controller with safety 0.9, growth at most 5x, and
    // no growth right after a rejection.
    if (error <= 1) {
      result.accepted = true;
      to.t = s.t + dt;
      double grow = error > 0 ? 0.9 * std::pow(error, -0.2) : 5.0;
      grow = std::clamp(grow, 0.2, rejectedLast_ ? 1.0 : 5.0);
      result.nextDt = std::min(dt * grow, tol_.maxStep);
      rejectedLast_ = false;
    } else {
      const double shrink = std::isfinite(error) ? std::max(0.1, 0.9 * std::pow(error, -0.25)) : 0.1;
      result.nextDt = dt * shrink;
      rejectedLast_ = true;
    }
    return result;
  }
  void restart() override { rejectedLast_ = false; }
  double stableStep(const MembraneModel::Spectrum& s) const override { return rkStableStep(rkf45Tableau(), s); }

 private:
  Tolerances tol_;
  bool rejectedLast_ = false;
  std::vector<double> X_;
  std::array<std::vector<double>, 6> V_, A_;
};

constexpr std::array<std::string_view, 6> kNames{"rkf45",          "rk4",          "symplectic_euler",
                                                "implicit_euler", "implicit_trapezoid", "implicit_bdf2"};

}  // namespace

void Integrator::step(const MembraneModel& model, State& state, double dt, std::span<const double> f) {
  attempt(model, state, scratch_, dt, f);
  if (!adaptive()) {
    std::swap(state, scratch_);
    return;
  }
  // An adaptive method's rejected attempt still wrote its solution: take it as it is.
  scratch_.t = state.t + dt;
  std::swap(state, scratch_);
}

std::span<const std::string_view> integratorNames() { return kNames; }

std::unique_ptr<Integrator> makeIntegrator(std::string_view name, const Tolerances& tolerances) {
  if (!(tolerances.absolute >= 0) || !(tolerances.relative >= 0) || !(tolerances.absolute + tolerances.relative > 0)) {
    throw std::invalid_argument("tolerances: absolute and relative must be >= 0 and not both 0");
  }
  if (!(tolerances.minStep > 0) || !(tolerances.maxStep >= tolerances.minStep) || !std::isfinite(tolerances.maxStep)) {
    throw std::invalid_argument("tolerances: need 0 < min_step <= max_step, finite");
  }
  if (name == "rkf45") return std::make_unique<Rkf45>(tolerances);
  if (name == "rk4") return std::make_unique<Rk4>();
  if (name == "symplectic_euler") return std::make_unique<SymplecticEuler>();
  if (name == "implicit_euler") return detail::makeImplicitEuler();
  if (name == "implicit_trapezoid") return detail::makeImplicitTrapezoid();
  if (name == "implicit_bdf2") return detail::makeImplicitBdf2(tolerances);
  std::string known;
  for (const auto n : kNames) known += (known.empty() ? "" : ", ") + std::string(n);
  throw std::invalid_argument("unknown integrator \"" + std::string(name) + "\" (known: " + known + ")");
}

}  // namespace membrane::physics
