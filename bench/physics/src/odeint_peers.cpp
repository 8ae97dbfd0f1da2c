#include "membrane/bench/odeint_peers.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <utility>
#include <stdexcept>
#include <string>

#include <boost/numeric/odeint.hpp>

namespace membrane::bench {
namespace {

namespace odeint = boost::numeric::odeint;
using Vector = std::vector<double>;

constexpr std::array<std::string_view, 3> kNames = {"odeint_rkf78", "odeint_dopri5", "odeint_cash_karp54"};

// y' = (v, M^-1 (-B v - (K + F) x + f)) with f held; Odeint copies the system, so the counter
// is shared by pointer.
struct MembraneSystem {
  const physics::MembraneModel* model;
  std::span<const double> f;
  std::size_t* evaluations;

  void operator()(const Vector& y, Vector& dydt, double /*t*/) const {
    const std::size_t n = model->size();
    const std::span<const double> x(y.data(), n), v(y.data() + n, n);
    std::copy(v.begin(), v.end(), dydt.begin());
    model->acceleration(x, v, f, std::span<double>(dydt.data() + n, n));
    ++*evaluations;
  }
};

bool finite(const Vector& y) {
  return std::all_of(y.begin(), y.end(), [](double value) { return std::isfinite(value); });
}

std::string describe(double t) { return std::to_string(t) + " s"; }

// One piece [t, t1] with the forces held: try_step until t1, the last step shortened to end on it.
template <class Stepper>
void integratePiece(const std::string_view name, const MembraneSystem& system, Vector& y, double& t, double t1,
                    double& dt, const physics::Tolerances& tolerances, OdeintRun& run) {
  auto stepper = odeint::make_controlled(tolerances.absolute, tolerances.relative, tolerances.maxStep, Stepper());
  while (t < t1) {
    const bool last = dt >= t1 - t;
    double h = last ? t1 - t : dt;
    const odeint::controlled_step_result result = stepper.try_step(system, y, t, h);
    if (result == odeint::success) {
      ++run.acceptedSteps;
      if (last) t = t1;  // t + (t1 - t) may round off t1
    } else {
      ++run.rejectedSteps;
    }
    if (!std::isfinite(h)) {
      throw std::runtime_error(std::string(name) + ": the state is not finite at t = " + describe(t));
    }
    if (h < tolerances.minStep && !(result == odeint::success && last)) {
      throw std::runtime_error(std::string(name) + ": the step fell to " + std::to_string(h) + " s at t = " + describe(t) +
                               ", below tolerances.minStep = " + std::to_string(tolerances.minStep) + " s");
    }
    dt = h;
  }
  if (!finite(y)) throw std::runtime_error(std::string(name) + ": the state is not finite at t = " + describe(t));
}

template <class Stepper>
void integrate(const std::string_view name, const physics::MembraneModel& model, const physics::PokeLoads& loads,
               Vector& y, double t, double tEnd, double dt, const physics::Tolerances& tolerances, OdeintRun& run) {
  std::vector<double> f(model.size(), 0.0);
  while (t < tEnd) {
    const double t1 = std::min(tEnd, loads.nextChange(t).value_or(tEnd));
    // The forces of the open piece (t, t1), read at its middle: a square pulse is never straddled.
    const bool forced = loads.forcesAt(0.5 * (t + t1), f);
    const MembraneSystem system{&model, forced ? std::span<const double>(f) : std::span<const double>(),
                                &run.rhsEvaluations};
    integratePiece<Stepper>(name, system, y, t, t1, dt, tolerances, run);
  }
}

constexpr std::array<std::string_view, 2> kFixedStepNames = {"odeint_velocity_verlet", "odeint_mclachlan_sb3a"};

void checkStart(std::string_view name, const physics::MembraneModel& model, const physics::State& start, double tEnd) {
  const std::size_t n = model.size();
  if (start.x.size() != n || start.v.size() != n) {
    throw std::invalid_argument(std::string(name) + ": the start state has " + std::to_string(start.x.size()) + " and " +
                                std::to_string(start.v.size()) + " entries; the model has " + std::to_string(n) +
                                " nodes");
  }
  if (!(tEnd >= start.t) || !std::isfinite(tEnd)) {
    throw std::invalid_argument(std::string(name) + ": tEnd = " + std::to_string(tEnd) + " is before the start, t = " +
                                std::to_string(start.t));
  }
}

void requireFixedStepName(std::string_view name) {
  if (std::find(kFixedStepNames.begin(), kFixedStepNames.end(), name) == kFixedStepNames.end()) {
    throw std::invalid_argument("odeint peer: unknown fixed-step stepper \"" + std::string(name) +
                                "\" (odeint_velocity_verlet, odeint_mclachlan_sb3a)");
  }
}

// gamma = c / 2, c = damping / density: the rate u = e^(gamma t) x takes out.
double dampingHalfRate(const physics::MembraneModel& model) {
  return 0.5 * model.material().damping / model.material().density;
}

// The undamped system of u = e^(gamma t) x, gamma = c / 2 (see the header): the force on u
// is M^-1 (e^(gamma t) f - (K + F) u) + gamma^2 u, counted per call. scaledF holds the
// factored force; the caller sets the time it is read at.
struct UndampedSystem {
  const physics::MembraneModel* model;
  std::span<const double> f;  // empty: no force
  double gamma = 0;
  Vector* scaledF;
  Vector* zero;  // no velocity: the damping is in the transformation
  std::size_t* evaluations;

  void force(const Vector& u, Vector& a, double t) const {
    std::span<const double> load;
    if (!f.empty()) {
      const double factor = std::exp(gamma * t);
      for (std::size_t i = 0; i < f.size(); ++i) (*scaledF)[i] = factor * f[i];
      load = *scaledF;
    }
    model->acceleration(u, *zero, load, a);
    const double g2 = gamma * gamma;
    for (std::size_t i = 0; i < u.size(); ++i) a[i] += g2 * u[i];
    ++*evaluations;
  }
};

// For velocity_verlet: sys(q, p, a, t).
struct VerletSystem {
  UndampedSystem s;
  void operator()(const Vector& u, const Vector& /*p*/, Vector& a, double t) const { s.force(u, a, t); }
};
// For the symplectic stepper: the pair (dq/dt = p, dp/dt = force(q)).
struct CoordinateRate {
  void operator()(const Vector& p, Vector& dqdt) const { std::copy(p.begin(), p.end(), dqdt.begin()); }
};
// The stepper's force has no time argument; its stage l moves q by a_l dt p, so the stage's
// force acts at t + (a_0 + ... + a_l) dt: the clock counts the calls of one step.
struct StageClock {
  double t = 0, dt = 0;
  std::size_t stage = 0;
  std::array<double, 6> reached{};  // a_0 + ... + a_l
  double next() { return t + reached[std::min(stage++, reached.size() - 1)] * dt; }
};
struct MomentumRate {
  UndampedSystem s;
  StageClock* clock;
  void operator()(const Vector& u, Vector& dpdt) const { s.force(u, dpdt, clock->next()); }
};

// One step of the named stepper on u'' = -omega^2 u from (q, p), omega = 1.
std::pair<double, double> oscillatorStep(std::string_view name, double q, double p, double h) {
  Vector qv{q}, pv{p};
  std::pair<Vector, Vector> state{qv, pv};
  auto force = [](const Vector& u, Vector& a) { a[0] = -u[0]; };
  if (name == kFixedStepNames[0]) {
    odeint::velocity_verlet<Vector> stepper;
    stepper.do_step([&](const Vector& u, const Vector&, Vector& a, double) { force(u, a); }, state, 0.0, h);
  } else {
    odeint::symplectic_rkn_sb3a_mclachlan<Vector> stepper;
    stepper.do_step(std::make_pair(CoordinateRate{}, force), state, 0.0, h);
  }
  return {state.first[0], state.second[0]};
}

// The spectral radius of the step's amplification matrix at h omega = h.
double amplification(std::string_view name, double h) {
  const auto [a, c] = oscillatorStep(name, 1, 0, h);
  const auto [b, d] = oscillatorStep(name, 0, 1, h);
  const double trace = a + d, det = a * d - b * c;
  const double disc = trace * trace / 4 - det;
  if (disc >= 0) return std::max(std::abs(trace / 2 + std::sqrt(disc)), std::abs(trace / 2 - std::sqrt(disc)));
  return std::sqrt(det);  // a complex pair: |lambda|^2 = det
}

}  // namespace

std::span<const std::string_view> odeintPeerNames() { return kNames; }

std::span<const std::string_view> odeintFixedStepPeerNames() { return kFixedStepNames; }

double odeintFixedStepStableStep(std::string_view name, const physics::MembraneModel& model) {
  requireFixedStepName(name);
  const double gamma = dampingHalfRate(model);
  const double omega2 = model.spectrum().omegaMaxSquared - gamma * gamma;
  if (!(omega2 > 0)) return std::numeric_limits<double>::infinity();
  // h omega where the radius first passes 1 (by 1e-9: inside, a symplectic step's is 1 to
  // rounding), scanning outward from 0.
  double limit = 0;
  for (double h = 1e-3; h < 20; h += 1e-3) {
    if (amplification(name, h) > 1 + 1e-9) break;
    limit = h;
  }
  return limit / std::sqrt(omega2);
}

OdeintRun runOdeintFixedStepPeer(std::string_view name, const physics::MembraneModel& model,
                                 const physics::PokeLoads& loads, const physics::State& start, double tEnd, double dt) {
  requireFixedStepName(name);
  checkStart(name, model, start, tEnd);
  if (!(dt > 0) || !std::isfinite(dt)) throw std::invalid_argument(std::string(name) + ": dt = " + std::to_string(dt) + " must be positive");

  const std::size_t n = model.size();
  const double gamma = dampingHalfRate(model);
  OdeintRun run;
  Vector f(n, 0.0), scaledF(n, 0.0), zero(n, 0.0);
  StageClock clock;
  const auto a = odeint::detail::symplectic_rkn_sb3a_mclachlan::coef_a_type<double>();
  static_assert(std::tuple_size_v<decltype(clock.reached)> == 6);
  for (std::size_t l = 0; l < a.size(); ++l) clock.reached[l] = (l > 0 ? clock.reached[l - 1] : 0.0) + a[l];
  std::pair<Vector, Vector> state{Vector(n), Vector(n)};
  const double grow = std::exp(gamma * start.t);
  for (std::size_t i = 0; i < n; ++i) {
    state.first[i] = grow * start.x[i];
    state.second[i] = grow * (start.v[i] + gamma * start.x[i]);
  }

  const auto began = std::chrono::steady_clock::now();
  double t = start.t;
  while (t < tEnd) {
    const double t1 = std::min(tEnd, loads.nextChange(t).value_or(tEnd));
    const bool forced = loads.forcesAt(0.5 * (t + t1), f);
    const UndampedSystem system{&model, forced ? std::span<const double>(f) : std::span<const double>(), gamma,
                                &scaledF, &zero, &run.rhsEvaluations};
    odeint::velocity_verlet<Vector> verlet;  // fresh each piece: it keeps the last force
    odeint::symplectic_rkn_sb3a_mclachlan<Vector> mclachlan;
    while (t < t1) {
      const bool last = dt >= t1 - t;
      const double h = last ? t1 - t : dt;
      if (name == kFixedStepNames[0]) {
        verlet.do_step(VerletSystem{system}, state, t, h);
      } else {
        clock.t = t;
        clock.dt = h;
        clock.stage = 0;
        mclachlan.do_step(std::make_pair(CoordinateRate{}, MomentumRate{system, &clock}), state, t, h);
      }
      ++run.acceptedSteps;
      t = last ? t1 : t + h;
    }
    if (!finite(state.first) || !finite(state.second)) throw std::runtime_error(std::string(name) + ": the state is not finite at t = " + describe(t));
  }
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();

  const double shrink = std::exp(-gamma * t);
  run.x.resize(n);
  run.v.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    run.x[i] = shrink * state.first[i];
    run.v[i] = shrink * state.second[i] - gamma * run.x[i];
  }
  return run;
}

OdeintRun runOdeintPeer(std::string_view name, const physics::MembraneModel& model, const physics::PokeLoads& loads,
                        const physics::State& start, double tEnd, const physics::Tolerances& tolerances,
                        double firstStep) {
  if (std::find(kNames.begin(), kNames.end(), name) == kNames.end()) {
    throw std::invalid_argument("odeint peer: unknown stepper \"" + std::string(name) +
                                "\" (odeint_rkf78, odeint_dopri5, odeint_cash_karp54)");
  }
  checkStart(name, model, start, tEnd);
  const std::size_t n = model.size();
  if (!(tolerances.absolute > 0) || !(tolerances.relative > 0)) {
    throw std::invalid_argument(std::string(name) + ": tolerances.absolute and .relative must be positive, got " +
                                std::to_string(tolerances.absolute) + " and " + std::to_string(tolerances.relative));
  }
  if (!(tolerances.maxStep > 0) || !(firstStep > 0) || !(tolerances.minStep >= 0)) {
    throw std::invalid_argument(std::string(name) + ": tolerances.maxStep and firstStep must be positive and " +
                                "tolerances.minStep not negative, got " + std::to_string(tolerances.maxStep) + ", " +
                                std::to_string(firstStep) + " and " + std::to_string(tolerances.minStep));
  }

  OdeintRun run;
  Vector y(2 * n);
  std::copy(start.x.begin(), start.x.end(), y.begin());
  std::copy(start.v.begin(), start.v.end(), y.begin() + std::ptrdiff_t(n));
  const double dt = std::min(firstStep, tolerances.maxStep);

  const auto began = std::chrono::steady_clock::now();
  if (name == kNames[0]) {
    integrate<odeint::runge_kutta_fehlberg78<Vector>>(name, model, loads, y, start.t, tEnd, dt, tolerances, run);
  } else if (name == kNames[1]) {
    integrate<odeint::runge_kutta_dopri5<Vector>>(name, model, loads, y, start.t, tEnd, dt, tolerances, run);
  } else {
    integrate<odeint::runge_kutta_cash_karp54<Vector>>(name, model, loads, y, start.t, tEnd, dt, tolerances, run);
  }
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();

  run.x.assign(y.begin(), y.begin() + std::ptrdiff_t(n));
  run.v.assign(y.begin() + std::ptrdiff_t(n), y.end());
  return run;
}

}  // namespace membrane::bench
