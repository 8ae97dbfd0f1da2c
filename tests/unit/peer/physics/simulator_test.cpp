// The simulator: guards and rollback, the switch to the implicit method, pokes (checked by
// the momentum they impart, a conservation law: K's rows sum to zero), energy behaviour,
// K re-assembly and budgets.
#include "membrane/physics/simulator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <string>
#include <vector>

#include "membrane/geometry/sphere.hpp"
#include "membrane/physics/node_domain.hpp"
#include "switch_prediction.hpp"

namespace membrane::physics {
namespace {

double momentum(const Simulator& sim) {
  double p = 0;
  for (std::size_t i = 0; i < sim.size(); ++i) p += sim.model().mass()[i] * sim.state().v[i];
  return p;
}

protocol::Poke poke(double force, double radius, double onset, double duration) {
  protocol::Poke p;
  p.level = 3;
  p.face = 77;
  p.barycentric = {0.2, 0.3, 0.5};
  p.forceNewtons = force;
  p.radius = radius;
  p.onsetSeconds = onset;
  p.durationSeconds = duration;
  return p;
}

// The stability bench's poke (membrane-bench stability): 1 N for 0.2 s from t = 0.
protocol::Poke stabilityBenchPoke() {
  protocol::Poke p = poke(1.0, 0.3, 0.0, 0.2);
  p.level = 2;
  p.face = 21;
  p.barycentric = {0.25, 0.25, 0.5};
  return p;
}

// And its settings: tolerances 1e-4, a first step of 0.01 s.
SimulationSettings stabilityBenchSettings(const std::string& method) {
  SimulationSettings settings;
  settings.method = method;
  settings.tolerances.absolute = settings.tolerances.relative = 1e-4;
  settings.dt = 1e-2;
  return settings;
}

// A smooth start: x = a bump, v = 0.
State bump(const Simulator& sim, double amplitude) {
  State s{std::vector<double>(sim.size()), std::vector<double>(sim.size(), 0.0), 0.0};
  for (std::size_t i = 0; i < sim.size(); ++i) s.x[i] = amplitude * std::sin(0.01 * double(i));
  return s;
}

class EveryMethod : public ::testing::TestWithParam<const char*> {};

// With no damping and no foundation, only the pokes change sum_i m_i v_i: a 2 N poke for
// 0.25 s leaves momentum 0.5 N s. One-step methods get it exactly (their steps end where the
// force jumps); BDF2 reaches back across the jump, so it is exact only to its accuracy.
TEST_P(EveryMethod, PokeImpartsItsImpulse) {
  SimulationSettings settings;
  settings.method = GetParam();
  settings.tolerances.absolute = settings.tolerances.relative = 1e-8;
  if (settings.method == "rk4" || settings.method == "symplectic_euler" || settings.method == "stormer_verlet" ||
      settings.method == "nystrom4" || settings.method == "implicit_euler") {
    settings.dt = 2e-3;
  }
  const protocol::Poke p = poke(2.0, 0.3, 0.1, 0.25);
  Simulator sim(geometry::spherePositions(4), {1.0, 1.0, 0.0, 0.0}, settings, std::span(&p, 1));
  const RunReport r = sim.advanceTo(0.5);
  ASSERT_EQ(r.outcome, RunOutcome::Completed) << r.message;
  EXPECT_DOUBLE_EQ(sim.state().t, 0.5);
  EXPECT_NEAR(momentum(sim), 0.5, settings.method == "implicit_bdf2" ? 1e-5 : 1e-9) << sim.method();
  EXPECT_GT(r.steps, 10u);
}

// The error estimate the peers report (their heartbeats' error_sum): RKF45's accepted steps
// each have a norm <= 1, and the controller aims its steps at a good fraction of the tolerance,
// so the mean sits well above 0; a fixed-step method estimates nothing and reports 0.
TEST(Simulator, KeepsTheAdaptiveMethodsErrorEstimate) {
  const protocol::Poke p = poke(1.0, 0.3, 0.0, 0.2);
  for (const char* method : {"rkf45", "rk4"}) {
    SimulationSettings settings;
    settings.method = method;
    settings.tolerances.absolute = settings.tolerances.relative = 1e-6;
    if (settings.method == "rk4") settings.dt = 2e-3;
    Simulator sim(geometry::spherePositions(4), {1.0, 1.0, 0.1, 0.0}, settings, std::span(&p, 1));
    ASSERT_EQ(sim.advanceTo(0.5).outcome, RunOutcome::Completed) << method;
    const SimulationStats& s = sim.stats();
    if (settings.method == "rk4") {
      EXPECT_EQ(s.errorNormSum, 0.0);
      EXPECT_EQ(s.largestErrorNorm, 0.0);
      continue;
    }
    const double mean = s.errorNormSum / double(s.acceptedSteps);
    EXPECT_LE(s.largestErrorNorm, 1.0);
    EXPECT_LE(mean, s.largestErrorNorm);
    EXPECT_GT(mean, 0.05) << "the controller takes steps far shorter than the tolerance allows";
    std::printf("  rkf45: %zu steps, mean error norm %.3f, largest %.3f\n", s.acceptedSteps, mean, s.largestErrorNorm);
  }
}

// Damped, unforced: the energy never rises, step after step (implicit methods, RKF45).
TEST_P(EveryMethod, DampedEnergyNeverRises) {
  SimulationSettings settings;
  settings.method = GetParam();
  if (settings.method == "symplectic_euler") GTEST_SKIP() << "symplectic Euler keeps a modified energy, not this one";
  if (settings.method != "implicit_bdf2" && settings.method != "rkf45" && settings.method != "auto") settings.dt = 2e-3;
  Simulator sim(geometry::spherePositions(4), {1.0, 1.0, 0.5, 0.2}, settings);
  sim.setState(bump(sim, 0.01));
  double e = sim.energy();
  const double e0 = e;
  for (int k = 1; k <= 40; ++k) {
    ASSERT_EQ(sim.advanceTo(0.05 * k).outcome, RunOutcome::Completed);
    const double next = sim.energy();
    EXPECT_LE(next, e * (1 + 1e-12)) << sim.method() << " at t = " << sim.state().t;
    e = next;
  }
  EXPECT_LT(e, 0.9 * e0);
}

INSTANTIATE_TEST_SUITE_P(Methods, EveryMethod,
                         ::testing::Values("rkf45", "rkf54", "dopri5", "rk4", "symplectic_euler", "stormer_verlet", "nystrom4",
                                           "implicit_euler", "implicit_trapezoid", "implicit_bdf2", "auto"));

// Undamped: the trapezoidal rule conserves the energy to rounding; RKF45's 4th-order formula
// lets it grow slightly (expected: its region misses the imaginary axis), reported here.
TEST(Simulator, UndampedEnergy) {
  for (const char* method : {"implicit_trapezoid", "rkf45"}) {
    SimulationSettings settings;
    settings.method = method;
    settings.stiffAuto = false;
    if (std::string(method) == "implicit_trapezoid") settings.dt = 0.01;
    settings.tolerances.absolute = settings.tolerances.relative = 1e-6;
    Simulator sim(geometry::spherePositions(4), {1.0, 1.0, 0.0, 0.2}, settings);
    sim.setState(bump(sim, 0.01));
    const double e0 = sim.energy();
    ASSERT_EQ(sim.advanceTo(5.0).outcome, RunOutcome::Completed);
    const double drift = sim.energy() / e0 - 1;
    std::printf("  %s: energy drift over 5 s %.3e (%zu steps)\n", method, drift, sim.stats().acceptedSteps);
    if (std::string(method) == "implicit_trapezoid") EXPECT_LT(std::abs(drift), 1e-10);
    else EXPECT_LT(std::abs(drift), 1e-2);
  }
}

// A fixed explicit step above the stability limit: the guard stops the run, names the step,
// time and node, and rolls back to a state within the energy bound.
TEST(Simulator, GuardStopsAnUnstableRunAndRollsBack) {
  for (const char* method : {"rk4", "symplectic_euler", "stormer_verlet", "nystrom4"}) {
    SimulationSettings probe;
    probe.method = method;
    Simulator reference(geometry::spherePositions(4), {1.0, 1.0, 0.0, 0.0}, probe);
    const double limit = makeIntegrator(method)->stableStep(reference.model().spectrum());
    SimulationSettings settings = probe;
    settings.dt = 1.5 * limit;
    Simulator sim(geometry::spherePositions(4), {1.0, 1.0, 0.0, 0.0}, settings);
    sim.setState(bump(sim, 0.01));
    const double e0 = sim.energy();
    std::string logged;
    sim.log = [&](const std::string& line) { logged += line; };
    const RunReport r = sim.advanceTo(20.0);
    ASSERT_EQ(r.outcome, RunOutcome::UnstableDetected) << method;
    EXPECT_NE(r.message.find("at step"), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("node"), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("rolled back"), std::string::npos) << r.message;
    EXPECT_FALSE(logged.empty());
    EXPECT_LE(sim.energy(), kBlowUpFactor * e0 * (1 + 1e-12)) << method;
    for (double x : sim.state().x) ASSERT_TRUE(std::isfinite(x));
    std::printf("  %s at 1.5x its limit %.3e s: %s\n", method, limit, r.message.c_str());
  }
}

// Stiff: heavy damping (zeta = 500/s) makes every mode overdamped: fast components decay at
// about -2 zeta, the slow ones at -w^2 / (2 zeta). RKF45's step is held by the fast ones while
// its error estimate is tiny; with stiff: auto it switches to BDF2 and finishes in far fewer
// steps than RKF45 alone could.
TEST(Simulator, SwitchesToImplicitWhenStiff) {
  const protocol::Poke p = poke(1.0, 0.3, 0.0, 0.5);
  SimulationSettings settings;
  settings.method = "rkf45";
  settings.tolerances.absolute = settings.tolerances.relative = 1e-4;
  Simulator sim(geometry::spherePositions(4), {1.0, 1.0, 1e3, 0.0}, settings, std::span(&p, 1));
  std::string logged;
  sim.log = [&](const std::string& line) { logged += line + "\n"; };
  const RunReport r = sim.advanceTo(2.0);
  ASSERT_EQ(r.outcome, RunOutcome::Completed) << r.message;
  ASSERT_TRUE(sim.stats().switchedAt.has_value()) << logged;
  EXPECT_EQ(sim.method(), "implicit_bdf2");
  EXPECT_NE(logged.find("stability"), std::string::npos) << logged;
  std::printf("  %s  %zu steps, %zu rejected, %zu factorisations\n", logged.c_str(), sim.stats().acceptedSteps,
              sim.stats().rejectedSteps, sim.stats().factorizations);

  settings.stiffAuto = false;
  Simulator plain(geometry::spherePositions(4), {1.0, 1.0, 1e3, 0.0}, settings, std::span(&p, 1));
  const RunReport budget = plain.advanceTo(2.0, sim.stats().acceptedSteps);
  EXPECT_EQ(budget.outcome, RunOutcome::BudgetExhausted);
  EXPECT_FALSE(plain.stats().switchedAt.has_value());
}

// The cost model decides before anything is factored. On the level-5 sphere at 1 N/m RKF45's
// steps sit at its stability limit, yet its whole run costs less than two factorisations: no
// analysis, no factorisation, and the log says why. Overdamped (zeta = 5000/s), RKF45 would
// need thousands of steps: one analysis, BDF2 from the predicted step, and a handful of
// factorisations (stiff: auto used to try BDF2 in both, and paid 5 and 14 factorisations).
TEST(Simulator, TheStiffnessSwitchDecidesFromItsCostModelBeforeItFactors) {
  const protocol::Poke p = stabilityBenchPoke();
  const SimulationSettings settings = stabilityBenchSettings("auto");
  for (const double damping : {0.1, 1e4}) {
    Simulator sim(geometry::spherePositions(5), {1.0, 1.0, damping, 0.0}, settings, std::span(&p, 1));
    std::string logged;
    sim.log = [&](const std::string& line) { logged += line + "\n"; };
    const RunReport r = sim.advanceTo(1.0);
    ASSERT_EQ(r.outcome, RunOutcome::Completed) << r.message << logged;
    const SimulationStats& stats = sim.stats();
    std::printf("  damping %g: %zu steps, %zu factorisations, %zu analyses\n%s", damping, stats.acceptedSteps, stats.factorizations,
                stats.analyses, logged.c_str());
    if (damping < 1) {
      EXPECT_FALSE(stats.switchedAt.has_value()) << logged;
      EXPECT_EQ(stats.factorizations, 0u) << logged;
      EXPECT_EQ(stats.analyses, 0u) << logged;
      EXPECT_NE(logged.find("stays: over the horizon"), std::string::npos) << logged;
    } else {
      ASSERT_TRUE(stats.switchedAt.has_value()) << logged;
      EXPECT_LT(*stats.switchedAt, 0.05) << logged;
      EXPECT_EQ(sim.method(), "implicit_bdf2");
      EXPECT_EQ(stats.analyses, 1u) << "the cost model's analysis is BDF2's";
      EXPECT_LE(stats.factorizations, 10u) << logged;  // 7 (from v's own differences: 12)
      EXPECT_LE(stats.acceptedSteps, 100u) << logged;
      EXPECT_NE(logged.find("predicted"), std::string::npos) << logged;
      EXPECT_NE(logged.find("keeps"), std::string::npos) << logged;
    }
  }
}

// The switch's prediction reads x alone: on x = q t^4 / 24 + c t^3 / 6 (unequally spaced
// samples) it gives the exact local errors of that solution, BDF2's (2/9) h^3 |y'''| with x'''
// and v''' = x'''', and backward Euler's h^2 |y''| / 2, whatever v's samples ring with. The
// ringing (a thousand times the tolerance) is what RKF45's stability-bound modes put in v.
TEST(SwitchPrediction, ReadsTheSmoothSolutionFromXWhateverVRingsWith) {
  const double q = 40, c = 3;
  Tolerances tol;
  tol.absolute = 1e-4;
  tol.relative = 0;  // (the scales then do not depend on v's ringing)
  tol.maxStep = 10;
  const std::array<double, 5> times{0.10, 0.113, 0.121, 0.137, 0.150};  // oldest first
  std::array<State, 5> states;
  const std::size_t n = 3;
  for (std::size_t k = 0; k < 5; ++k) {
    const double t = times[k];
    states[k].t = t;
    for (std::size_t i = 0; i < n; ++i) {
      const double s = 1.0 + double(i);  // a different amplitude a node
      states[k].x.push_back(s * (q * t * t * t * t / 24 + c * t * t * t / 6));
      states[k].v.push_back(s * (q * t * t * t / 6 + c * t * t / 2) + (k % 2 ? 1 : -1) * 1e3 * tol.absolute);
    }
  }
  const detail::StepPrediction p = detail::predictSteps(states, tol);
  // Exact divided differences over t0 (the newest) .. tp: of t^m, the complete homogeneous
  // symmetric polynomial of degree m - p in those nodes.
  const std::array<double, 5> t{times[4], times[3], times[2], times[1], times[0]};
  double h1of3 = 0, h1of4 = 0, h2of3 = 0;
  for (int a = 0; a < 3; ++a) h1of3 += t[a];
  for (int a = 0; a < 4; ++a) h1of4 += t[a];
  for (int a = 0; a < 3; ++a) {
    for (int b = a; b < 3; ++b) h2of3 += t[a] * t[b];
  }
  const double d2 = q / 24 * h2of3 + c / 6 * h1of3;  // x[t0..t2]
  const double d3 = q / 24 * h1of4 + c / 6;          // x[t0..t3]
  const double d4 = q / 24;                          // x[t0..t4]
  double euler = 0, bdf2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double s = (1.0 + double(i)) / tol.absolute;
    euler += (s * d2) * (s * d2) + (3 * s * d3) * (3 * s * d3);
    bdf2 += (s * d3) * (s * d3) + (4 * s * d4) * (4 * s * d4);
  }
  euler = std::sqrt(euler / double(2 * n));
  bdf2 = std::sqrt(bdf2 / double(2 * n));
  EXPECT_NEAR(p.bdf2, std::cbrt(0.5 / (4.0 / 3.0 * bdf2)), 1e-9 * p.bdf2);
  EXPECT_NEAR(p.euler, std::sqrt(0.5 / euler), 1e-9 * p.euler);

  // Nothing to read (x constant): both steps are max_step.
  for (State& s : states) std::fill(s.x.begin(), s.x.end(), 0.25);
  const detail::StepPrediction flat = detail::predictSteps(states, tol);
  EXPECT_EQ(flat.bdf2, tol.maxStep);
  EXPECT_EQ(flat.euler, tol.maxStep);
}

// BDF2 at a steady step factors once for it: its step ratio from differences of times, and a
// step that lands on a window's end (end - now), round to a g a few ulps off, which shares the
// factorisation of the g it rounds from.
TEST(Simulator, Bdf2AtASteadyStepFactorsOnce) {
  const protocol::Poke p = stabilityBenchPoke();
  const SimulationSettings settings = stabilityBenchSettings("implicit_bdf2");
  Simulator sim(geometry::spherePositions(4), {1.0, 1.0, 1e4, 0.0}, settings, std::span(&p, 1));
  ASSERT_EQ(sim.advanceTo(1.0).outcome, RunOutcome::Completed);
  ASSERT_NEAR(sim.nextStep(), settings.tolerances.maxStep, 1e-9) << "the test needs BDF2 at max_step by now";
  const std::size_t settled = sim.stats().factorizations;
  // 0.1 s steps from t = 1 to 3.7, each advanceTo landing on its end: 1.7 - 1.6 and the like
  // differ from 0.1 in their last bits.
  for (int k = 1; k <= 27; ++k) ASSERT_EQ(sim.advanceTo(1.0 + 0.1 * k).outcome, RunOutcome::Completed);
  EXPECT_EQ(sim.stats().factorizations, settled);
}

// BDF2's factorisations, one per step size, share one analysis of K's pattern, also when the
// cache's six slots turn over.
TEST(Simulator, Bdf2AnalysesOncePerPattern) {
  const protocol::Poke p = poke(1.0, 0.3, 0.0, 0.3);
  SimulationSettings settings;
  settings.method = "implicit_bdf2";
  settings.tolerances.absolute = settings.tolerances.relative = 1e-4;
  Simulator sim(geometry::spherePositions(4), {1.0, 1.0, 0.1, 0.0}, settings, std::span(&p, 1));
  ASSERT_EQ(sim.advanceTo(1.0).outcome, RunOutcome::Completed);
  EXPECT_GT(sim.stats().factorizations, 6u) << "the test needs more step sizes than the cache has slots";
  EXPECT_EQ(sim.stats().analyses, 1u);
}

// A new interface damping changes BDF2's matrix: the factorisations made before it go, and the
// next step is the one a simulator made with that damping takes.
TEST(Simulator, ANewInterfaceDampingRefactors) {
  const auto sphere = geometry::spherePositions(4);
  const protocol::Poke p = poke(1.0, 0.3, 0.0, 1.0);
  SimulationSettings settings;
  settings.method = "implicit_bdf2";
  std::vector<std::uint32_t> half(sphere.grid().distinctNodeCount() / 2);
  std::iota(half.begin(), half.end(), 0u);
  Simulator sim(sphere, {1.0, 1.0, 0.1, 0.0}, settings, std::span(&p, 1));
  sim.setDomain(NodeDomain::of(half));
  sim.setInterfaceDelay(0.01);
  ASSERT_EQ(sim.advanceTo(0.05).outcome, RunOutcome::Completed);
  const State before = sim.state();
  settings.dt = sim.nextStep();  // the fresh one's first step: the one sim takes next
  sim.setInterfaceDelay(0.2);
  ASSERT_EQ(sim.advanceTo(0.1).outcome, RunOutcome::Completed);
  EXPECT_GT(sim.stats().factorizations, 0u);

  Simulator fresh(sphere, {1.0, 1.0, 0.1, 0.0}, settings, std::span(&p, 1));
  fresh.setDomain(NodeDomain::of(half));
  fresh.setInterfaceDelay(0.2);
  fresh.setState(before);
  ASSERT_EQ(fresh.advanceTo(0.1).outcome, RunOutcome::Completed);
  EXPECT_EQ(sim.state().x, fresh.state().x);
  EXPECT_EQ(sim.state().v, fresh.state().v);
}

TEST(Simulator, ReassemblesStiffness) {
  const protocol::Poke p = poke(5.0, 0.4, 0.0, 0.3);
  SimulationSettings settings;
  settings.method = "implicit_trapezoid";
  settings.dt = 0.01;
  settings.stiffnessUpdateSteps = 5;
  Simulator sim(geometry::spherePositions(4), {1.0, 1.0, 0.5, 1.0}, settings, std::span(&p, 1));
  ASSERT_EQ(sim.advanceTo(0.5).outcome, RunOutcome::Completed);
  EXPECT_EQ(sim.stats().stiffnessAssemblies, 1u + 50u / 5u);
  // The deformed surface moved where the poke pushed.
  double largest = 0;
  for (double x : sim.state().x) largest = std::max(largest, std::abs(x));
  EXPECT_GT(largest, 1e-3);
}

TEST(Simulator, RejectsBadInput) {
  const auto sphere = geometry::spherePositions(3);
  SimulationSettings settings;
  settings.method = "rk45";
  EXPECT_THROW(Simulator(sphere, {}, settings), std::invalid_argument);
  settings.method = "rk4";
  settings.dt = -1;
  EXPECT_THROW(Simulator(sphere, {}, settings), std::invalid_argument);
  settings.dt = 1e-3;
  Simulator sim(sphere, {}, settings);
  State bad{std::vector<double>(sim.size(), 0.0), std::vector<double>(sim.size(), 0.0), 0.0};
  bad.x[5] = std::nan("");
  EXPECT_THROW(sim.setState(bad), std::invalid_argument);
  EXPECT_THROW(sim.advanceTo(-1.0), std::invalid_argument);
  EXPECT_THROW(sim.advanceTo(std::nan("")), std::invalid_argument);
}

// What a few written nodes change of the energy, energyOf over the rows they reach, must be the
// whole difference (the fast replica write's bookkeeping rests on it), whatever the domain and
// wherever the nodes lie: inside it, next to it, far from it.
TEST(MembraneModel, EnergyOfTheRowsReachedIsTheEnergysChange) {
  const auto sphere = geometry::spherePositions(5);
  MembraneModel model(sphere, {1.0, 1.0, 0.3, 0.5});
  const std::size_t n = model.size();
  std::vector<std::uint32_t> inside;
  for (std::uint32_t i = 0; i < n; ++i) {
    if ((i / 97) % 3 != 0) inside.push_back(i);  // ranges with gaps between them
  }
  model.setDomain(NodeDomain::of(inside));
  std::vector<double> x(n), v(n);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = 0.01 * std::sin(0.37 * double(i));
    v[i] = 0.02 * std::cos(0.11 * double(i));
  }
  const double before = model.energy(x, v);
  std::vector<char> reached(n, 0);
  for (const std::uint32_t node : {0u, 96u, 97u, 500u, 1234u, std::uint32_t(n - 1)}) {
    x[node] += 0.003;
    v[node] -= 0.05;
    reached[node] = 1;
    const auto& ring = model.stiffness().rings()[node];
    for (int k = 0; k < ring.count; ++k) reached[ring.ids[std::size_t(k)]] = 1;
  }
  std::vector<std::uint32_t> rows;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (reached[i]) rows.push_back(i);
  }
  std::vector<double> x0(n), v0(n);
  for (std::size_t i = 0; i < n; ++i) {
    x0[i] = 0.01 * std::sin(0.37 * double(i));
    v0[i] = 0.02 * std::cos(0.11 * double(i));
  }
  const double change = model.energyOf(rows, x, v) - model.energyOf(rows, x0, v0);
  const double whole = model.energy(x, v) - before;
  ASSERT_NE(whole, 0.0);
  EXPECT_NEAR(change, whole, 1e-12 * std::abs(before));
}

// The replica write: values land where named and nowhere else, bad input changes nothing, and
// energy brought in by another peer's tiles raises the guard's bound: a run that follows a
// large incoming displacement is not mistaken for a blow-up.
TEST(Simulator, ReplicaWriteTakesTheNamedNodesAndRaisesTheBound) {
  const auto sphere = geometry::spherePositions(4);
  SimulationSettings settings;
  settings.method = "rk4";
  Simulator sim(sphere, {1.0, 1.0, 0.1, 0.0}, settings);
  const std::size_t n = sim.size();
  std::vector<std::uint32_t> mine, theirs;
  for (std::uint32_t i = 0; i < n; ++i) (i < n / 2 ? mine : theirs).push_back(i);
  sim.setDomain(NodeDomain::of(mine));
  ASSERT_EQ(sim.advanceTo(0.01).outcome, RunOutcome::Completed);

  std::vector<double> x(n, 0.0), v(n, 0.0);
  for (const auto i : theirs) {
    x[i] = 0.05;  // a large displacement of the other half, at rest
    v[i] = 0.5;
  }
  const State before = sim.state();
  const std::vector<std::uint32_t> outOfRange{std::uint32_t(n)};
  EXPECT_THROW(sim.updateReplica(outOfRange, {}, x, v), std::invalid_argument);
  std::vector<double> bad = x;
  bad[theirs.back()] = std::nan("");
  EXPECT_THROW(sim.updateReplica(theirs, {}, bad, v), std::invalid_argument);
  EXPECT_THROW(sim.updateReplica(theirs, {}, std::vector<double>(3), v), std::invalid_argument);
  EXPECT_EQ(sim.state().x, before.x);
  EXPECT_EQ(sim.state().v, before.v);

  const std::vector<std::uint32_t> vOnly{theirs.front()};
  sim.updateReplica(theirs, vOnly, x, v);
  for (const auto i : theirs) EXPECT_EQ(sim.state().x[i], 0.05);
  EXPECT_EQ(sim.state().v[theirs.front()], 0.5);
  EXPECT_EQ(sim.state().v[theirs.back()], before.v[theirs.back()]);
  for (const auto i : mine) ASSERT_EQ(sim.state().x[i], before.x[i]);
  // The energy it brought is many times the (tiny) energy the run had: without the raised
  // bound, the guard would stop the next step.
  const RunReport r = sim.advanceTo(0.2);
  EXPECT_EQ(r.outcome, RunOutcome::Completed) << r.message;
}

// Outside the domain a step keeps the values the replica writes left, whichever of the step
// buffers the state lands in: written before a run of steps, between single steps, not at all
// for a while, after the domain changed, with explicit and implicit methods (the latter solve
// the whole surface, and their outside is put back every step).
TEST(Simulator, OutsideTheDomainTheLastReplicaWriteStandsOverEveryStep) {
  const auto sphere = geometry::spherePositions(4);
  for (const char* method : {"rk4", "rkf45", "implicit_bdf2"}) {
    SimulationSettings settings;
    settings.method = method;
    const std::vector<protocol::Poke> pokes{{4, 7, {0.2, 0.3, 0.5}, 1.0, 0.0, 0.0, 1.0}};
    Simulator sim(sphere, {1.0, 1.0, 0.1, 0.0}, settings, pokes);
    const std::size_t n = sim.size();
    std::vector<std::uint32_t> mine, theirs;
    for (std::uint32_t i = 0; i < n; ++i) (i < n / 2 ? mine : theirs).push_back(i);
    sim.setDomain(NodeDomain::of(mine));
    std::vector<double> x(n, 0.0), v(n, 0.0);
    double t = 0;
    for (int round = 0; round < 12; ++round) {
      if (round == 7) {  // the domain moves: what was inside is a replica now, and back
        mine.resize(mine.size() - 40);
        sim.setDomain(NodeDomain::of(mine));
        theirs.clear();
        for (std::uint32_t i = std::uint32_t(mine.size()); i < n; ++i) theirs.push_back(i);
      }
      if (round % 3 != 2) {  // every third round writes nothing
        for (const auto i : theirs) {
          x[i] = 1e-3 * std::sin(0.1 * double(i) + round);
          v[i] = 1e-2 * std::cos(0.2 * double(i) - round);
        }
        sim.updateReplica(theirs, theirs, x, v);
      }
      const int steps = round % 2 ? 1 : 4;  // one step a call, or several
      for (int k = 0; k < steps; ++k) {
        t += 0.004;
        const RunReport r = sim.advanceTo(t);
        ASSERT_EQ(r.outcome, RunOutcome::Completed) << method << ": " << r.message;
        for (const auto i : theirs) {
          ASSERT_EQ(sim.state().x[i], x[i]) << method << " round " << round << " node " << i;
          ASSERT_EQ(sim.state().v[i], v[i]) << method << " round " << round << " node " << i;
        }
      }
    }
    EXPECT_GT(sim.stats().acceptedSteps, 12u);
  }
}

// domainEnergy: the domain's terms of energy(), the whole of it bit for bit on one peer.
TEST(MembraneModel, DomainEnergyIsTheDomainsShareOfTheEnergy) {
  const auto sphere = geometry::spherePositions(4);
  MembraneModel model(sphere, {1.0, 1.0, 0.1, 0.5});
  const std::size_t n = model.size();
  std::vector<double> x(n), v(n);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = 1e-3 * std::sin(0.3 * double(i));
    v[i] = 1e-2 * std::cos(0.7 * double(i));
  }
  EXPECT_EQ(model.domainEnergy(x, v), model.energy(x, v));
  std::vector<std::uint32_t> half, rest;
  for (std::uint32_t i = 0; i < n; ++i) (i % 3 ? half : rest).push_back(i);
  model.setDomain(NodeDomain::of(half));
  const double inside = model.domainEnergy(x, v);
  model.setDomain(NodeDomain::of(rest));
  const double outside = model.domainEnergy(x, v);
  EXPECT_NEAR(inside + outside, model.energy(x, v), 1e-12 * model.energy(x, v));
  EXPECT_NEAR(inside, model.energyOf(half, x, v), 1e-12 * std::abs(inside));
}

}  // namespace
}  // namespace membrane::physics
