#include "membrane/bench/odeint_peers.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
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

}  // namespace

std::span<const std::string_view> odeintPeerNames() { return kNames; }

OdeintRun runOdeintPeer(std::string_view name, const physics::MembraneModel& model, const physics::PokeLoads& loads,
                        const physics::State& start, double tEnd, const physics::Tolerances& tolerances,
                        double firstStep) {
  if (std::find(kNames.begin(), kNames.end(), name) == kNames.end()) {
    throw std::invalid_argument("odeint peer: unknown stepper \"" + std::string(name) +
                                "\" (odeint_rkf78, odeint_dopri5, odeint_cash_karp54)");
  }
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
