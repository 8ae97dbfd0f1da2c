#include "membrane/physics/integrators.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <initializer_list>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include "implicit.hpp"
#include "membrane/geometry/cpu.hpp"
#include "stage_kernels.hpp"
#include "nystrom.hpp"

namespace membrane::physics {
namespace {

void resize(State& s, std::size_t n) {
  s.x.resize(n);
  s.v.resize(n);
}

// Stage vectors on the domain's halo hold the step's starting values (ghosts frozen over a step).
void freezeHalo(const MembraneModel& model, const State& s, std::initializer_list<std::vector<double>*> xs,
                std::initializer_list<std::vector<double>*> vs) {
  model.halo().forEachRange([&](std::size_t begin, std::size_t end) {
    for (auto* x : xs) std::copy(s.x.begin() + std::ptrdiff_t(begin), s.x.begin() + std::ptrdiff_t(end), x->begin() + std::ptrdiff_t(begin));
    for (auto* v : vs) std::copy(s.v.begin() + std::ptrdiff_t(begin), s.v.begin() + std::ptrdiff_t(end), v->begin() + std::ptrdiff_t(begin));
  });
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
constexpr std::array<double, 6> kRkf45Fifth{16.0 / 135, 0, 6656.0 / 12825, 28561.0 / 56430, -9.0 / 50, 2.0 / 55};
constexpr std::array<double, 6> kRkf45Error{1.0 / 360, 0, -128.0 / 4275, -2197.0 / 75240, 1.0 / 50, 2.0 / 55};

// Classical fourth-order Runge-Kutta on y = (x, v), y' = (v, a(x, v)).
class Rk4 final : public Integrator {
 public:
  std::string_view name() const override { return "rk4"; }
  StepResult attempt(const MembraneModel& model, const State& s, State& to, double dt, std::span<const double> f) override {
    const std::size_t n = model.size();
    if (x_.size() != n) prepare(model);
    resize(to, n);
    StepResult result{true, 0, dt, 0};
    const NodeDomain& domain = model.domain();
    freezeHalo(model, s, {&x_}, {&v_, &v2_, &v3_});
    model.acceleration(s.x, s.v, f, a1_, &result.startEnergy);
    domain.forEachRange([&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) {
        x_[i] = s.x[i] + 0.5 * dt * s.v[i];
        v2_[i] = s.v[i] + 0.5 * dt * a1_[i];
      }
    });
    model.acceleration(x_, v2_, f, a2_);
    domain.forEachRange([&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) {
        x_[i] = s.x[i] + 0.5 * dt * v2_[i];
        v3_[i] = s.v[i] + 0.5 * dt * a2_[i];
      }
    });
    model.acceleration(x_, v3_, f, a3_);
    domain.forEachRange([&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) {
        x_[i] = s.x[i] + dt * v3_[i];
        v_[i] = s.v[i] + dt * a3_[i];
      }
    });
    model.acceleration(x_, v_, f, a4_);
    domain.forEachRange([&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) {
        to.x[i] = s.x[i] + dt / 6.0 * (s.v[i] + 2.0 * v2_[i] + 2.0 * v3_[i] + v_[i]);
        to.v[i] = s.v[i] + dt / 6.0 * (a1_[i] + 2.0 * a2_[i] + 2.0 * a3_[i] + a4_[i]);
      }
    });
    to.t = s.t + dt;
    rhsEvaluations_ += 4;
    return result;
  }
  double stableStep(const MembraneModel::Spectrum& s) const override { return rkStableStep(rk4Tableau(), s); }
  void prepare(const MembraneModel& model) override {
    for (auto* w : {&x_, &v_, &v2_, &v3_, &a1_, &a2_, &a3_, &a4_}) w->assign(model.size(), 0.0);
  }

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
    model.domain().forEachRange([&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) {
        to.v[i] = s.v[i] + dt * to.v[i];
        to.x[i] = s.x[i] + dt * to.v[i];
      }
    });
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

// An embedded Runge-Kutta pair in Nystrom form for y'' = a(x, y'). With the stage rates
// V_j = v + h sum_k a_jk A_k, the stage positions are X_i = x + h c_i v + h^2 sum_k (a a)_ik A_k,
// so only the stage accelerations A_k are stored and each stage reads x, v and the A_k once.
// The propagated solution uses b, the error estimate e (the two solutions' difference). A
// first-same-as-last pair (Dormand-Prince) evaluates its last stage at the new state, which is
// the next step's first stage and gives the new state's energy for the guard.
template <int S>
struct EmbeddedPair {
  std::string_view name;
  Tableau<S> tableau;             // a, and b = the propagated weights
  std::array<double, S> error{};  // e
};

template <int S, bool Fsal>
class EmbeddedRk final : public Integrator {
 public:
  EmbeddedRk(const EmbeddedPair<S>& pair, const Tolerances& tolerances) : pair_(pair), tol_(tolerances) {
    const auto& a = pair.tableau.a;
    for (std::size_t i = 0; i < S; ++i) {
      for (std::size_t j = 0; j < S; ++j) c_[i] += a[i][j];
      for (std::size_t k = 0; k < S; ++k) {
        for (std::size_t j = 0; j < S; ++j) aa_[i][k] += a[i][j] * a[j][k];
        bA_[k] += pair.tableau.b[i] * a[i][k];
        eA_[k] += pair.error[i] * a[i][k];
      }
    }
  }
  std::string_view name() const override { return pair_.name; }
  bool adaptive() const override { return true; }

  StepResult attempt(const MembraneModel& model, const State& s, State& to, double dt, std::span<const double> f) override {
    const std::size_t n = model.size();
    if (X_.size() != n) prepare(model);
    resize(to, n);
    StepResult result{false, 0, dt, 0};
    const double h = dt, h2 = dt * dt;
    // Stage 1: the last step's final stage when this is the state it ended in (the same
    // storage, which the simulator's buffer swaps keep, and the same time).
    if (Fsal && haveLast_ && s.x.data() == lastX_ && s.v.data() == lastV_ && s.t == lastTime_) {
      std::swap(A_[0], A_[S - 1]);
      result.startEnergy = lastEnergy_;
    } else {
      model.acceleration(s.x, s.v, f, A_[0], &result.startEnergy);
      ++rhsEvaluations_;
    }
    haveLast_ = false;
    freezeHalo(model, s, {&X_}, {&V_});
    const double* x = s.x.data();
    const double* v = s.v.data();
    const NodeDomain& domain = model.domain();
    for (std::size_t i = 1; i < kLast; ++i) {
      domain.forEachRange([&](std::size_t begin, std::size_t end) { combine(i, x, v, h, h2, begin, end); });
      model.acceleration(X_, V_, f, A_[i]);
      ++rhsEvaluations_;
    }
    // The propagated solution.
    double* __restrict xo = to.x.data();
    double* __restrict vo = to.v.data();
    domain.forEachRange([&](std::size_t begin, std::size_t end) { propagate(x, v, xo, vo, h, h2, begin, end); });
    double newEnergy = 0;
    if (Fsal) {  // the last stage, at the new state
      model.acceleration(to.x, to.v, f, A_[S - 1], &newEnergy);
      ++rhsEvaluations_;
    }
    // The RMS of the scaled error estimate over x and v (both solutions' weights sum to 1, so
    // the error has no v term in x).
    double sum = 0;
    domain.forEachRange([&](std::size_t begin, std::size_t end) { sum += errorSum(x, v, xo, vo, h, h2, begin, end); });
    const double error = domain.empty() ? 0.0 : std::sqrt(sum / double(2 * domain.count()));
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
      if (Fsal) {
        haveLast_ = true;
        lastX_ = to.x.data();
        lastV_ = to.v.data();
        lastTime_ = to.t;
        lastEnergy_ = newEnergy;
      }
    } else {
      const double shrink = std::isfinite(error) ? std::max(0.1, 0.9 * std::pow(error, -0.25)) : 0.1;
      result.nextDt = dt * shrink;
      rejectedLast_ = true;
    }
    return result;
  }
  void prepare(const MembraneModel& model) override {
    const std::size_t n = model.size();
    X_.assign(n, 0.0);
    V_.assign(n, 0.0);
    for (auto& w : A_) w.assign(n, 0.0);
    haveLast_ = false;
  }
  void restart() override {
    rejectedLast_ = false;
    haveLast_ = false;
  }
  void forcesChanged() override { haveLast_ = false; }
  double stableStep(const MembraneModel::Spectrum& s) const override { return rkStableStep(pair_.tableau, s); }

 private:
  static constexpr std::size_t kLast = Fsal ? S - 1 : S;  // stages at inner points

  std::array<const double*, S> stages() const {
    std::array<const double*, S> A;
    for (std::size_t j = 0; j < S; ++j) A[j] = A_[j].data();
    return A;
  }
  // The stage loops (stage_kernels.hpp), in the build the CPU runs fastest.
  static const StageKernels& loops() {
    static const StageKernels& k = geometry::cpuHasAvx2() ? avx2::stageKernels() : baseline::stageKernels();
    return k;
  }
  void propagate(const double* x, const double* v, double* xo, double* vo, double h, double h2, std::size_t begin,
                 std::size_t end) const {
    const auto A = stages();
    loops().propagate[kLast](x, v, A.data(), pair_.tableau.b.data(), bA_.data(), h, h2, xo, vo, begin, end);
  }
  // The sum of squares of the scaled error estimate over x and v (both solutions' weights sum
  // to 1, so the error in x has no v term), through X_ (free once the stages are done).
  double errorSum(const double* x, const double* v, const double* xo, const double* vo, double h, double h2,
                  std::size_t begin, std::size_t end) {
    const auto A = stages();
    return loops().errorSum[S](x, v, xo, vo, A.data(), pair_.error.data(), eA_.data(), h, h2, tol_.absolute,
                               tol_.relative, X_.data(), begin, end);
  }
  // X = x + h c_i v + h^2 sum_j aa_ij A_j and V = v + h sum_j a_ij A_j over the i earlier stages.
  void combine(std::size_t i, const double* x, const double* v, double h, double h2, std::size_t begin, std::size_t end) {
    if (i == 0 || i >= kLast) throw std::logic_error("embedded pair: no stage " + std::to_string(i));
    const auto A = stages();
    loops().combine[i](x, v, A.data(), pair_.tableau.a[i].data(), aa_[i].data(), h * c_[i], h, h2, X_.data(), V_.data(),
                       begin, end);
  }

  EmbeddedPair<S> pair_;
  Tolerances tol_;
  bool rejectedLast_ = false;
  bool haveLast_ = false;
  const double* lastX_ = nullptr;
  const double* lastV_ = nullptr;
  double lastTime_ = 0, lastEnergy_ = 0;
  std::array<double, S> c_{}, bA_{}, eA_{};
  std::array<std::array<double, S>, S> aa_{};
  std::vector<double> X_, V_;
  std::array<std::vector<double>, S> A_;
};

// Fehlberg's 4(5) pair, propagating the 4th-order solution (rkf45, as the paper) or the 5th
// (rkf54, local extrapolation).
EmbeddedPair<6> fehlberg(bool fifth) {
  EmbeddedPair<6> p;
  p.name = fifth ? "rkf54" : "rkf45";
  p.tableau = rkf45Tableau();
  if (fifth) p.tableau.b = kRkf45Fifth;
  // e = b5 - b4; the sign does not matter to the norm.
  p.error = kRkf45Error;
  return p;
}

// Dormand and Prince's 5(4) pair: 5th order propagated, 7 stages of which the last is the
// next step's first (6 evaluations a step).
EmbeddedPair<7> dormandPrince() {
  EmbeddedPair<7> p;
  p.name = "dopri5";
  p.tableau.a = {{{0, 0, 0, 0, 0, 0, 0},
                  {1.0 / 5, 0, 0, 0, 0, 0, 0},
                  {3.0 / 40, 9.0 / 40, 0, 0, 0, 0, 0},
                  {44.0 / 45, -56.0 / 15, 32.0 / 9, 0, 0, 0, 0},
                  {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729, 0, 0, 0},
                  {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656, 0, 0},
                  {35.0 / 384, 0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84, 0}}};
  p.tableau.b = {35.0 / 384, 0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84, 0};
  const std::array<double, 7> b4{5179.0 / 57600, 0, 7571.0 / 16695, 393.0 / 640, -92097.0 / 339200, 187.0 / 2100, 1.0 / 40};
  for (std::size_t i = 0; i < 7; ++i) p.error[i] = p.tableau.b[i] - b4[i];
  return p;
}

constexpr std::array<std::string_view, 11> kNames{"rkf45",          "rkf54",          "dopri5",         "rk4",
                                                 "symplectic_euler", "stormer_verlet", "verlet4",       "nystrom4",
                                                 "implicit_euler",   "implicit_trapezoid", "implicit_bdf2"};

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
  if (name == "rkf45") return std::make_unique<EmbeddedRk<6, false>>(fehlberg(false), tolerances);
  if (name == "rkf54") return std::make_unique<EmbeddedRk<6, false>>(fehlberg(true), tolerances);
  if (name == "dopri5") return std::make_unique<EmbeddedRk<7, true>>(dormandPrince(), tolerances);
  if (name == "rk4") return std::make_unique<Rk4>();
  if (name == "symplectic_euler") return std::make_unique<SymplecticEuler>();
  if (name == "stormer_verlet") return detail::makeStormerVerlet();
  if (name == "verlet4") return detail::makeVerlet4();
  if (name == "nystrom4") return detail::makeNystrom4();
  if (name == "implicit_euler") return detail::makeImplicitEuler();
  if (name == "implicit_trapezoid") return detail::makeImplicitTrapezoid();
  if (name == "implicit_bdf2") return detail::makeImplicitBdf2(tolerances);
  std::string known;
  for (const auto n : kNames) known += (known.empty() ? "" : ", ") + std::string(n);
  throw std::invalid_argument("unknown integrator \"" + std::string(name) + "\" (known: " + known + ")");
}

double unitWaveStableStep(const geometry::GridField& rest, std::string_view method) {
  const MembraneModel model(rest, Material{1.0, 1.0, 0.0, 0.0});
  return makeIntegrator(method)->stableStep(model.spectrum());
}

}  // namespace membrane::physics
