// Stormer-Verlet and Nystrom's fourth-order method (integrators.hpp), on the undamped system
// of u = e^(gamma tau) x a step at a time (nystrom_kernels.hpp): with B = c M at every node the
// damping leaves the equation exactly, and what remains, u'' = A(u), has no velocity in it,
// which is what a Runge-Kutta-Nystrom method needs to keep its order and Verlet its symmetry.
#include <array>
#include <cmath>
#include <limits>
#include <utility>

#include "membrane/geometry/cpu.hpp"
#include "nystrom.hpp"
#include "nystrom_kernels.hpp"

namespace membrane::physics::detail {
namespace {

const NystromKernels& kernels() {
  static const NystromKernels& k = geometry::cpuHasAvx2() ? avx2::nystromKernels() : baseline::nystromKernels();
  return k;
}

// The model's terms of A(u); the forces f (empty: none) and, with energy, what the energy needs.
TransformedSystem transformedSystem(const MembraneModel& model, std::span<const double> f, bool energy) {
  const Material& m = model.material();
  TransformedSystem s;
  s.inverseMass = model.inverseMass().data();
  s.f = f.empty() ? nullptr : f.data();
  s.gamma = 0.5 * m.damping / m.density;
  s.q = s.gamma * s.gamma - m.foundation / m.density;
  if (energy) {
    s.mass = model.mass().data();
    s.foundation = model.foundationDiagonal().data();
  }
  return s;
}

// w = factor x over the domain's halo. A ghost held at the step's start, x(0), moves in u as
// e^(gamma tau) x(0): a stage position at tau is that, u' = gamma u and u'' = gamma^2 u.
void haloTimes(const MembraneModel& model, const State& s, std::vector<double>& w, double factor) {
  model.halo().forEachRange([&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) w[i] = factor * s.x[i];
  });
}

// Loose coupling's interface damping (MembraneModel::interfaceDamping) is not proportional to M,
// so it stays out of the transformation: its extra rate r decays those nodes' v by e^(-r h)
// after the step (first order at those nodes only; the delay it compensates is itself first
// order). Calls changed(i, before, after) with each such node's v.
template <class Changed>
void decayInterface(const MembraneModel& model, State& to, double h, Changed&& changed) {
  for (const auto& [i, rate] : model.interfaceDamping()) {
    const double before = to.v[i];
    to.v[i] *= std::exp(-rate * h);
    changed(i, before, to.v[i]);
  }
}

// What every step of these methods starts from: the kernels of the CPU's build, the model's
// terms of A(u) with and without the energy's, `to` sized.
struct StepSetup {
  const NystromKernels& k;
  const StiffnessStencil& K;
  const NodeDomain& domain;
  TransformedSystem plain, withEnergy;
  StepSetup(const MembraneModel& model, std::span<const double> f, State& to)
      : k(kernels()),
        K(model.stiffness()),
        domain(model.domain()),
        plain(transformedSystem(model, f, false)),
        withEnergy(transformedSystem(model, f, true)) {
    to.x.resize(model.size());
    to.v.resize(model.size());
  }
};

// The spectral radius of one step on u'' = -u at step h, from the method's maps of (1, 0) and
// (0, 1).
template <class Step>
double radius(Step step, double h) {
  const auto [a, c] = step(1.0, 0.0, h);
  const auto [b, d] = step(0.0, 1.0, h);
  const double trace = a + d, det = a * d - b * c, disc = trace * trace / 4 - det;
  if (disc >= 0) return std::max(std::abs(trace / 2 + std::sqrt(disc)), std::abs(trace / 2 - std::sqrt(disc)));
  return std::sqrt(det);
}

// h omega where the radius first passes 1 (by 1e-9: a symplectic step's is 1 to rounding inside),
// scanning outward.
template <class Step>
double stabilityLimit(Step step) {
  double limit = 0;
  for (double h = 1e-3; h < 20; h += 1e-3) {
    if (radius(step, h) > 1 + 1e-9) break;
    limit = h;
  }
  return limit;
}

// The largest stable step for u'' = A(u) when h omega' <= limit: A's modes have
// omega'^2 = omega^2 - gamma^2 (those with omega <= gamma grow in u only as fast as e^(gamma t)
// shrinks them back).
double stableStepOf(double limit, const MembraneModel::Spectrum& s) {
  const double omega2 = s.omegaMaxSquared - s.zeta * s.zeta;
  if (!(omega2 > 0)) return std::numeric_limits<double>::infinity();
  return limit / std::sqrt(omega2);
}

// The opening kick and drift that a Verlet step's closing sweep makes for the next step (for
// the same step and forces): the momentum p after the kick and the drifted u, two buffers so
// that the sweep reads this step's while it writes the next one's. Valid for the next attempt
// only from the state this one ended in (the same storage, which the simulator's buffer swaps
// keep), at its time, with the same step.
struct FoldedKicks {
  std::vector<double> p;
  std::array<std::vector<double>, 2> u;
  std::vector<double>* uNow = &u[0];
  std::vector<double>* uNext = &u[1];
  double lastEnergy = 0;  // of the state the last step ended in

  void prepare(std::size_t n) {
    for (auto* w : {&p, &u[0], &u[1]}) w->assign(n, 0.0);
    forget();
  }
  void forget() { valid_ = false; }
  // Whether this step may use them; either way they are spent (until finish() makes new ones).
  bool take(const State& s, double dt) {
    const bool ok = valid_ && s.x.data() == lastX_ && s.v.data() == lastV_ && s.t == lastTime_ && dt == lastDt_;
    valid_ = false;
    return ok;
  }
  // After the closing sweep (which wrote *uNext and p): loose coupling's interface decay of v
  // (decayInterface), which the next kick's p and drift follow; the new state's energy from
  // e, twice it as the sweep summed it.
  void finish(const MembraneModel& model, const State& from, State& to, double dt, double e) {
    std::swap(uNow, uNext);
    decayInterface(model, to, dt, [&](std::size_t i, double before, double after) {
      p[i] += after - before;
      (*uNow)[i] += dt * (after - before);
      e += model.mass()[i] * (after * after - before * before);
    });
    to.t = from.t + dt;
    valid_ = true;
    lastX_ = to.x.data();
    lastV_ = to.v.data();
    lastTime_ = to.t;
    lastDt_ = dt;
    lastEnergy = 0.5 * e;
  }

 private:
  bool valid_ = false;
  const double* lastX_ = nullptr;
  const double* lastV_ = nullptr;
  double lastTime_ = 0, lastDt_ = 0;
};

class StormerVerlet final : public Integrator {
 public:
  std::string_view name() const override { return "stormer_verlet"; }
  StepResult attempt(const MembraneModel& model, const State& s, State& to, double dt, std::span<const double> f) override {
    if (kicks_.p.size() != model.size()) prepare(model);
    StepResult result{true, 0, dt, 0};
    const StepSetup setup(model, f, to);
    const auto& [k, K, domain, plain, withEnergy] = setup;
    // The opening kick and drift: the last step's closing sweep made them when this is the
    // state it ended in (the same storage, which the simulator's buffer swaps keep, the same
    // time) and the step is the same; otherwise from a = A(x), one more sweep.
    if (kicks_.take(s, dt)) {
      result.startEnergy = kicks_.lastEnergy;
    } else {
      std::vector<double>& a = *kicks_.uNext;  // free until the closing sweep
      double e = 0;
      domain.forEachRange([&](std::size_t b, std::size_t end) {
        e = k.acceleration(K, withEnergy, s.x.data(), 1.0, s.v.data(), a.data(), b, end, e);
      });
      result.startEnergy = 0.5 * e;
      ++rhsEvaluations_;
      domain.forEachRange([&](std::size_t b, std::size_t end) {
        k.verletDrift(plain, dt, s.x.data(), s.v.data(), a.data(), kicks_.uNow->data(), kicks_.p.data(), b, end);
      });
    }
    haloTimes(model, s, *kicks_.uNow, std::exp(plain.gamma * dt));
    double e = 0;
    domain.forEachRange([&](std::size_t b, std::size_t end) {
      e = k.verletClose(K, withEnergy, dt, kicks_.uNow->data(), kicks_.p.data(), to.x.data(), to.v.data(),
                        kicks_.uNext->data(), b, end, e);
    });
    ++rhsEvaluations_;
    kicks_.finish(model, s, to, dt, e);
    return result;
  }
  // Verlet's h omega <= 2.
  double stableStep(const MembraneModel::Spectrum& s) const override { return stableStepOf(2.0, s); }
  void prepare(const MembraneModel& model) override { kicks_.prepare(model.size()); }
  void modelChanged() override { kicks_.forget(); }
  void restart() override { kicks_.forget(); }
  void forcesChanged() override { kicks_.forget(); }

 private:
  FoldedKicks kicks_;
};

// Nystrom's method on u'' = -u, as the kernels take a step (for the stability limit).
std::pair<double, double> nystromOscillator(double u, double p, double h) {
  const double k1 = -u, k2 = -(u + h / 2 * p + h * h / 8 * k1), k3 = -(u + h * p + h * h / 2 * k2);
  return {u + h * p + h * h / 6 * (k1 + 2 * k2), p + h / 6 * (k1 + 4 * k2 + k3)};
}

class Nystrom4 final : public Integrator {
 public:
  std::string_view name() const override { return "nystrom4"; }
  StepResult attempt(const MembraneModel& model, const State& s, State& to, double dt, std::span<const double> f) override {
    if (k1_.size() != model.size()) prepare(model);
    StepResult result{true, 0, dt, 0};
    const StepSetup setup(model, f, to);
    const auto& [k, K, domain, plain, withEnergy] = setup;
    haloTimes(model, s, y2_, std::exp(0.5 * plain.gamma * dt));
    haloTimes(model, s, y3_, std::exp(plain.gamma * dt));
    double e = 0;
    domain.forEachRange([&](std::size_t b, std::size_t end) {
      e = k.nystromStage1(K, withEnergy, dt, s.x.data(), s.v.data(), k1_.data(), y2_.data(), to.x.data(), to.v.data(), b, end, e);
    });
    result.startEnergy = 0.5 * e;
    domain.forEachRange([&](std::size_t b, std::size_t end) {
      k.nystromStage2(K, plain, dt, y2_.data(), k1_.data(), y3_.data(), to.x.data(), to.v.data(), b, end);
    });
    domain.forEachRange([&](std::size_t b, std::size_t end) {
      k.nystromStage3(K, plain, dt, y3_.data(), to.x.data(), to.v.data(), b, end);
    });
    rhsEvaluations_ += 3;
    decayInterface(model, to, dt, [](std::size_t, double, double) {});
    to.t = s.t + dt;
    return result;
  }
  double stableStep(const MembraneModel::Spectrum& s) const override {
    static const double limit = stabilityLimit(nystromOscillator);  // 2.586
    return stableStepOf(limit, s);
  }
  void prepare(const MembraneModel& model) override {
    for (auto* w : {&k1_, &y2_, &y3_}) w->assign(model.size(), 0.0);
  }

 private:
  std::vector<double> k1_, y2_, y3_;
};

// verlet4's repeated step on u'' = -u (kick, drift, kick with aEff = -(1 - h^2/12) u), for its
// stability limit.
std::pair<double, double> verlet4Oscillator(double u, double p, double h) {
  const double c = 1 - h * h / 12;
  const double half = p - h / 2 * c * u, next = u + h * half;
  return {next, half - h / 2 * c * next};
}

// Stormer-Verlet on the modified equation's force (verlet4): with aEff = b + h^2/12 u^(4) in
// place of b = u'' = A(u), the positions of kick-drift-kick satisfy
//   u(t + h) - 2 u(t) + u(t - h) = h^2 aEff(u(t)),
// the Taylor expansion of the exact solution to fourth order. u^(4) = A(b) less the load, plus
// its factor's second derivative (gamma^2 s M^-1 f): two sweeps a step, h omega <= sqrt(12).
// The kicks' velocity is (u(t + h) - u(t - h)) / 2h = u' + h^2/6 u^(3): each step hands out
// u' to fourth order (u^(3) from this step's two accelerations, nystrom_kernels.hpp), and its
// closing sweep also makes the next step's opening kick and drift (FoldedKicks): two sweeps
// and no other pass a step. A step from any other state (a first step, a change of forces or
// of the step) adds h^2/6 u^(3) to its opening kick from one more sweep (u^(3) = A(p) with the
// load's first derivative), so that u(h) is fourth order too.
class Verlet4 final : public Integrator {
 public:
  std::string_view name() const override { return "verlet4"; }
  StepResult attempt(const MembraneModel& model, const State& s, State& to, double dt, std::span<const double> f) override {
    if (kicks_.p.size() != model.size()) prepare(model);
    StepResult result{true, 0, dt, 0};
    const StepSetup setup(model, f, to);
    const auto& [k, K, domain, plain, withEnergy] = setup;
    const double gamma = plain.gamma;
    const double* x = s.x.data();
    const double* v = s.v.data();
    std::vector<double>& u = *kicks_.uNow;
    std::vector<double>& p = kicks_.p;
    double prevScale = 1;  // bStart_ holds u'' at this step's start, in this frame
    if (kicks_.take(s, dt)) {
      // The last step's sweep made this one's opening kick and drift.
      result.startEnergy = kicks_.lastEnergy;
      prevScale = std::exp(-gamma * dt);  // bStart_ holds u'' at the last step's end, in its frame
    } else {
      std::vector<double>& b0 = *bStart_;
      haloTimes(model, s, b0, gamma * gamma);
      double e = 0;
      domain.forEachRange([&](std::size_t b, std::size_t end) { e = k.acceleration(K, withEnergy, x, 1.0, v, b0.data(), b, end, e); });
      result.startEnergy = 0.5 * e;
      std::vector<double>& aEff = *kicks_.uNext;  // free until the closing sweep
      domain.forEachRange([&](std::size_t b, std::size_t end) { k.modifiedForce(K, plain, dt, b0.data(), 1.0, aEff.data(), b, end); });
      haloTimes(model, s, p, gamma);
      domain.forEachRange([&](std::size_t b, std::size_t end) {
        for (std::size_t i = b; i < end; ++i) p[i] = v[i] + gamma * x[i];
      });
      // u^(3) = -M^-1 K p + q p + gamma M^-1 f (into bEnd_, free until the step's sweep).
      std::vector<double>& third = *bEnd_;
      domain.forEachRange([&](std::size_t b, std::size_t end) { k.acceleration(K, plain, p.data(), gamma, nullptr, third.data(), b, end, 0); });
      const double half = 0.5 * dt, sixth = dt * dt / 6;
      domain.forEachRange([&](std::size_t b, std::size_t end) {
        for (std::size_t i = b; i < end; ++i) {
          p[i] += half * aEff[i] + sixth * third[i];
          u[i] = x[i] + dt * p[i];
        }
      });
      rhsEvaluations_ += 3;
    }
    const double grow = std::exp(gamma * dt);
    std::vector<double>& b1 = *bEnd_;
    haloTimes(model, s, u, grow);
    haloTimes(model, s, b1, gamma * gamma * grow);
    domain.forEachRange([&](std::size_t b, std::size_t end) { k.acceleration(K, plain, u.data(), grow, nullptr, b1.data(), b, end, 0); });
    double e = 0;
    domain.forEachRange([&](std::size_t b, std::size_t end) {
      e = k.modifiedClose(K, withEnergy, dt, b1.data(), bStart_->data(), prevScale, u.data(), p.data(), to.x.data(),
                          to.v.data(), kicks_.uNext->data(), b, end, e);
    });
    std::swap(bStart_, bEnd_);
    rhsEvaluations_ += 2;
    kicks_.finish(model, s, to, dt, e);
    return result;
  }
  double stableStep(const MembraneModel::Spectrum& s) const override {
    static const double limit = stabilityLimit(verlet4Oscillator);  // sqrt(12)
    return stableStepOf(limit, s);
  }
  void prepare(const MembraneModel& model) override {
    kicks_.prepare(model.size());
    for (auto* w : {&b_[0], &b_[1]}) w->assign(model.size(), 0.0);
  }
  void modelChanged() override { kicks_.forget(); }
  void restart() override { kicks_.forget(); }
  void forcesChanged() override { kicks_.forget(); }

 private:
  FoldedKicks kicks_;
  std::array<std::vector<double>, 2> b_;  // u'' at a step's start and end
  std::vector<double>* bStart_ = &b_[0];
  std::vector<double>* bEnd_ = &b_[1];
};

}  // namespace

std::unique_ptr<Integrator> makeStormerVerlet() { return std::make_unique<StormerVerlet>(); }
std::unique_ptr<Integrator> makeNystrom4() { return std::make_unique<Nystrom4>(); }
std::unique_ptr<Integrator> makeVerlet4() { return std::make_unique<Verlet4>(); }

}  // namespace membrane::physics::detail
