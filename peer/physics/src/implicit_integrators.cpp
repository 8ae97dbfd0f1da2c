// The implicit methods (integrators.hpp): backward Euler, the trapezoidal rule and BDF2, each solving
// one symmetric positive definite system per step with CHOLMOD (SparseCholesky).
#include <algorithm>
#include <cmath>
#include <limits>
#include <list>
#include <stdexcept>
#include <string>

#include "implicit.hpp"
#include "membrane/physics/sparse_cholesky.hpp"

namespace membrane::physics {

double leastFactorizationRhs(std::size_t nodes) {
  const double n = double(nodes);
  return kFactorRhs * std::pow(24 * std::sqrt(n), kFactorExponent);
}

namespace detail {
namespace {

constexpr double kSameStep = 1e-12;  // steps this close (relative) share a factorisation

// A = M + c1 B + c2 (K + F), factored; kept per step (BDF2: per g).
struct Factor {
  double dt = 0;
  std::size_t analysis = 0;  // the FactorCache analysis it shares (0: none yet)
  SparseCholesky cholesky;
};

// The last few factorisations, most recent first: BDF2 steps between powers of two of its
// first step, so a handful covers its range without refactoring. Every A has K's pattern, so
// all of them share one symbolic analysis, made once per pattern.
class FactorCache {
 public:
  explicit FactorCache(std::size_t capacity) : capacity_(capacity) {}

  // The factor of M + c1(dt) B + c2(dt) (K + F), factoring it when not cached.
  const SparseCholesky& get(const MembraneModel& model, double dt, double c1, double c2, std::size_t& factorizations) {
    for (auto it = cache_.begin(); it != cache_.end(); ++it) {
      // Equal within rounding (a step landing on a window's end, end - now; BDF2's step ratio
      // from differences of times): the matrix differs in its 13th digit, the solution far
      // below any tolerance.
      if (std::abs(it->dt - dt) <= kSameStep * dt) {
        cache_.splice(cache_.begin(), cache_, it);
        return cache_.front().cholesky;
      }
    }
    const Eigen::SparseMatrix<double> A = assemble(model, c1, c2);
    analyse(A);
    Factor factor;
    if (cache_.size() == capacity_) {  // the oldest one's memory
      factor = std::move(cache_.back());
      cache_.pop_back();
    }
    if (factor.analysis != generation_) {
      factor.cholesky.shareAnalysis(analysis_);
      factor.analysis = generation_;
    }
    factor.dt = dt;
    factor.cholesky.factorize(A);
    ++factorizations;
    cache_.push_front(std::move(factor));
    return cache_.front().cholesky;
  }

  // What a factorisation and a solve of this model's matrix would cost (SolveCosts), after
  // the analysis that the first factorisation then uses.
  SolveCosts solveCosts(const MembraneModel& model) {
    analyse(assemble(model, 1, 1));
    SolveCosts costs;
    costs.factorNonzeros = analysis_.factorNonzeros();
    costs.factorFlops = analysis_.factorFlops();
    const double n = double(model.size());
    costs.solve = kSolveRhsPerNonzero * costs.factorNonzeros / n;
    costs.factorization = kFactorRhs * std::pow(costs.factorFlops / n, kFactorExponent);
    return costs;
  }

  std::size_t analyses() const { return analysis_.analyses(); }

  void clear() {
    for (auto& f : cache_) f.dt = -1;  // keep the analyses; no step matches
  }

 private:
  static Eigen::SparseMatrix<double> assemble(const MembraneModel& model, double c1, double c2) {
    Eigen::SparseMatrix<double> A = c2 * model.stiffnessMatrix();
    const auto& M = model.mass();
    const auto& B = model.dampingDiagonal();
    for (Eigen::Index i = 0; i < A.rows(); ++i) A.coeffRef(i, i) += M[std::size_t(i)] + c1 * B[std::size_t(i)];
    return A;
  }
  void analyse(const Eigen::SparseMatrix<double>& A) {
    const std::size_t before = analysis_.analyses();
    analysis_.analyze(A);  // nothing when the pattern is the last one's
    if (analysis_.analyses() != before) ++generation_;
  }

  std::size_t capacity_;
  SparseCholesky analysis_;     // symbolic only: what every factor copies
  std::size_t generation_ = 0;  // counts analysis_'s analyses
  std::list<Factor> cache_;
};

// y = (K + F) x through the stencil.
void applyStiffness(const MembraneModel& model, std::span<const double> x, std::span<double> y) {
  model.stiffness().apply(x, y);
  const auto& F = model.foundationDiagonal();
  for (std::size_t i = 0; i < y.size(); ++i) y[i] += F[i] * x[i];
}

double dotProduct(std::span<const double> a, std::span<const double> b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

void resize(State& s, std::size_t n) {
  s.x.resize(n);
  s.v.resize(n);
}

// What the implicit methods share: A-stable, and factorisations that a new K invalidates.
class ImplicitIntegrator : public Integrator {
 public:
  bool implicit() const override { return true; }
  void modelChanged() override { cache_.clear(); }
  double stableStep(const MembraneModel::Spectrum&) const override { return std::numeric_limits<double>::infinity(); }
  std::size_t analyses() const override { return cache_.analyses(); }
  std::optional<SolveCosts> solveCosts(const MembraneModel& model) override { return cache_.solveCosts(model); }

 protected:
  explicit ImplicitIntegrator(std::size_t cached) : cache_(cached) {}
  FactorCache cache_;
};

// Backward Euler: (M + hB + h^2 K') v1 = M v0 + h (f - K' x0), x1 = x0 + h v1.
class ImplicitEuler final : public ImplicitIntegrator {
 public:
  ImplicitEuler() : ImplicitIntegrator(2) {}
  std::string_view name() const override { return "implicit_euler"; }
  StepResult attempt(const MembraneModel& model, const State& s, State& to, double dt, std::span<const double> f) override {
    const std::size_t n = model.size();
    resize(to, n);
    Kx_.resize(n);
    rhs_.resize(n);
    const auto& factor = cache_.get(model, dt, dt, dt * dt, factorizations_);
    applyStiffness(model, s.x, Kx_);
    const auto& M = model.mass();
    double kinetic = 0;
    for (std::size_t i = 0; i < n; ++i) {
      rhs_[i] = M[i] * s.v[i] + dt * ((f.empty() ? 0.0 : f[i]) - Kx_[i]);
      kinetic += M[i] * s.v[i] * s.v[i];
    }
    factor.solve(rhs_, to.v);
    for (std::size_t i = 0; i < n; ++i) to.x[i] = s.x[i] + dt * to.v[i];
    to.t = s.t + dt;
    ++rhsEvaluations_;  // one operator application per step, as a right-hand side costs
    return {true, 0, dt, 0.5 * (kinetic + dotProduct(s.x, Kx_))};
  }

 private:
  std::vector<double> Kx_, rhs_;
};

// The trapezoidal rule (Newmark, gamma = 1/2, beta = 1/4), fixed step:
//   (M + h/2 B + h^2/4 K') v1 = M v0 - h/2 B v0 - h K' x0 - h^2/4 K' v0 + h f,
//   x1 = x0 + h/2 (v0 + v1).
// It conserves the energy of an undamped mode exactly and damps nothing numerically: stiff
// modes a poke excites keep ringing (|R(infinity)| = 1), which is why the adaptive stiff
// method is BDF2.
class ImplicitTrapezoid final : public ImplicitIntegrator {
 public:
  ImplicitTrapezoid() : ImplicitIntegrator(2) {}
  std::string_view name() const override { return "implicit_trapezoid"; }

  StepResult attempt(const MembraneModel& model, const State& s, State& to, double dt, std::span<const double> f) override {
    const std::size_t n = model.size();
    resize(to, n);
    Kx_.resize(n);
    Kv_.resize(n);
    rhs_.resize(n);
    const auto& factor = cache_.get(model, dt, 0.5 * dt, 0.25 * dt * dt, factorizations_);
    applyStiffness(model, s.x, Kx_);
    applyStiffness(model, s.v, Kv_);
    rhsEvaluations_ += 2;
    const auto& M = model.mass();
    const auto& B = model.dampingDiagonal();
    double kinetic = 0;
    for (std::size_t i = 0; i < n; ++i) {
      rhs_[i] = M[i] * s.v[i] - 0.5 * dt * B[i] * s.v[i] - dt * Kx_[i] - 0.25 * dt * dt * Kv_[i] +
                dt * (f.empty() ? 0.0 : f[i]);
      kinetic += M[i] * s.v[i] * s.v[i];
    }
    factor.solve(rhs_, to.v);
    for (std::size_t i = 0; i < n; ++i) to.x[i] = s.x[i] + 0.5 * dt * (s.v[i] + to.v[i]);
    to.t = s.t + dt;
    return {true, 0, dt, 0.5 * (kinetic + dotProduct(s.x, Kx_))};
  }

 private:
  std::vector<double> Kx_, Kv_, rhs_;
};

// Variable-step BDF2 on y = (x, v), with w = h / h_prev:
//   y1 = (1+w)^2/(1+2w) y0 - w^2/(1+2w) y_-1 + g F(y1),  g = h (1+w)/(1+2w),
// which for y = (x, v) is x1 = X + g v1 and (M + g B + g^2 K') v1 = M V + g (f - K' X), with
// (X, V) the first two terms. L-stable: stiff modes are damped, not kept ringing. The local
// error is (2/9) h^3 |y'''|, y''' six times the third divided difference of y over the last
// four points; the step halves (or less) on rejection and doubles when 8x the error would
// still pass, so steps stay on powers of two times the first and the factorisations, one per
// (h, w), are reused. The first step after a (re)start is backward Euler, the second BDF2
// without an estimate.
class ImplicitBdf2 final : public ImplicitIntegrator {
 public:
  explicit ImplicitBdf2(const Tolerances& tolerances) : ImplicitIntegrator(6), tol_(tolerances) {}
  std::string_view name() const override { return "implicit_bdf2"; }
  bool adaptive() const override { return true; }

  StepResult attempt(const MembraneModel& model, const State& s, State& to, double dt, std::span<const double> f) override {
    const std::size_t n = model.size();
    resize(to, n);
    X_.resize(n);
    V_.resize(n);
    KX_.resize(n);
    rhs_.resize(n);
    if (history_ > 0 && end_ != s.t) history_ = 0;  // not the state this history ends in
    double g = dt;
    if (history_ == 0) {
      X_.assign(s.x.begin(), s.x.end());
      V_.assign(s.v.begin(), s.v.end());
    } else {
      const double w = dt / (s.t - back1_.t);
      const double c0 = (1 + w) * (1 + w) / (1 + 2 * w), c1 = w * w / (1 + 2 * w);
      g = dt * (1 + w) / (1 + 2 * w);
      for (std::size_t i = 0; i < n; ++i) {
        X_[i] = c0 * s.x[i] - c1 * back1_.x[i];
        V_[i] = c0 * s.v[i] - c1 * back1_.v[i];
      }
    }
    const auto& factor = cache_.get(model, g, g, g * g, factorizations_);
    applyStiffness(model, X_, KX_);
    const auto& M = model.mass();
    for (std::size_t i = 0; i < n; ++i) rhs_[i] = M[i] * V_[i] + g * ((f.empty() ? 0.0 : f[i]) - KX_[i]);
    factor.solve(rhs_, to.v);
    for (std::size_t i = 0; i < n; ++i) to.x[i] = X_[i] + g * to.v[i];
    to.t = s.t + dt;
    // The energy of s, for the guard (a second operator application).
    applyStiffness(model, s.x, KX_);
    rhsEvaluations_ += 2;
    double twice = 0;
    for (std::size_t i = 0; i < n; ++i) twice += M[i] * s.v[i] * s.v[i] + s.x[i] * KX_[i];
    StepResult result{true, 0, dt, 0.5 * twice};

    double error = 0;
    const bool estimated = history_ >= 2;
    if (estimated) {
      // Third divided difference over t3 < t2 < t1 = s.t < t0 = to.t.
      const double t0 = to.t, t1 = s.t, t2 = back1_.t, t3 = back2_.t;
      const double scale = 6.0 * (2.0 / 9.0) * dt * dt * dt;
      auto dd3 = [&](double y0, double y1, double y2, double y3) {
        const double d01 = (y0 - y1) / (t0 - t1), d12 = (y1 - y2) / (t1 - t2), d23 = (y2 - y3) / (t2 - t3);
        const double d012 = (d01 - d12) / (t0 - t2), d123 = (d12 - d23) / (t1 - t3);
        return (d012 - d123) / (t0 - t3);
      };
      double sum = 0;
      for (std::size_t i = 0; i < n; ++i) {
        const double ex = scale * dd3(to.x[i], s.x[i], back1_.x[i], back2_.x[i]);
        const double ev = scale * dd3(to.v[i], s.v[i], back1_.v[i], back2_.v[i]);
        const double sx = tol_.absolute + tol_.relative * std::max(std::abs(s.x[i]), std::abs(to.x[i]));
        const double sv = tol_.absolute + tol_.relative * std::max(std::abs(s.v[i]), std::abs(to.v[i]));
        sum += (ex / sx) * (ex / sx) + (ev / sv) * (ev / sv);
      }
      error = std::sqrt(sum / double(2 * n));
    }
    result.error = error;
    if (!(error <= 1)) {
      result.accepted = false;
      const double wanted = std::isfinite(error) ? std::cbrt(error) / 0.9 : 16.0;
      result.nextDt = dt / std::exp2(std::clamp(std::ceil(std::log2(wanted)), 1.0, 4.0));
      return result;
    }
    // Accepted: shift the history (back2 <- back1 <- s) and remember where it ends.
    std::swap(back2_, back1_);
    back1_.x.assign(s.x.begin(), s.x.end());
    back1_.v.assign(s.v.begin(), s.v.end());
    back1_.t = s.t;
    end_ = to.t;
    history_ = std::min(history_ + 1, 2);
    // Doubles only on an estimate (the first two steps after a start have none).
    result.nextDt = estimated && error < 0.9 / 8 && 2 * dt <= tol_.maxStep ? 2 * dt : dt;
    return result;
  }

  void restart() override { history_ = 0; }

 private:
  Tolerances tol_;
  int history_ = 0;       // past points kept: 0 (a start), 1 (back1), 2 (back1 and back2)
  double end_ = 0;        // where the last accepted step ended: the next step's start
  State back1_, back2_;   // the solution one and two accepted steps before the last
  std::vector<double> X_, V_, KX_, rhs_;
};

}  // namespace

std::unique_ptr<Integrator> makeImplicitEuler() { return std::make_unique<ImplicitEuler>(); }
std::unique_ptr<Integrator> makeImplicitTrapezoid() { return std::make_unique<ImplicitTrapezoid>(); }
std::unique_ptr<Integrator> makeImplicitBdf2(const Tolerances& tolerances) { return std::make_unique<ImplicitBdf2>(tolerances); }

}  // namespace detail
}  // namespace membrane::physics
