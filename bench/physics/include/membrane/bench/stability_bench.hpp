#pragma once
// bench/physics, stability (issue 4, section 5): stiff and extreme cases, each run by every
// integrator (physics::integratorNames() and "auto") through physics::Simulator, to show that
// nothing blows up silently: a run either stays stable, or a guard stops it (unstable_detected),
// or "auto" switches to implicit_bdf2, or the step budget runs out.
//
// Cases sweep one parameter at a time around the base case: the level-5 unit sphere
// (geometry::spherePositions), tension 1 N/m, density 1 kg/m^2, damping 0.1 N s/m^3, no
// foundation, at rest, one poke of 1 N over 0.3 m (level 2, face 21, barycentric 0.25, 0.25,
// 0.5: bench-sphere's) from 0 s for 0.2 s, 1 s simulated, a budget of 20,000 steps, fixed-step
// methods at dt = 1e-2 s, adaptive ones at abs = rel = `tolerance` (1e-4, bench-sphere's and an
// interactive run's; first step 1e-3 s, max step 0.1 s, the simulator's stiffness switch off
// except for "auto"). At 1e-6, rkf45's steps on tension_1e6_l5 are bound by accuracy (the
// fast transients of the poke, 1/5 of its stability limit), so "auto" never switches and spends
// its budget there, while implicit_bdf2, which damps those transients, needs 46 steps. Names say what changed
// (stabilityCases() lists them with what each stands for):
//   base_l5; tension_<T>_l5 for T = 1e-2, 1e2, 1e4, 1e6 N/m; density_<rho>_l5 for 1e-6, 1e-4,
//   1e-2, 1e2 kg/m^2; damping_0_l5, damping_1e4_l5; poke_<F>_l5 for 1e-3, 1e3, 1e6 N;
//   dt_<h>_l5 for fixed steps 1e-4, 1e-3, 3e-2, 1e-1 s (the adaptive methods' first step) and
//   dt_stable_l5 (no dt: explicit fixed-step methods take 0.8 of their stability limit, the
//   implicit ones 1e-2 s); level_<L> for L = 4, 6, 7, 8, 9 (shorter durations and budgets above
//   level 6: 0.5 s / 10,000 steps at 7, 0.2 s / 4,000 at 8, 0.05 s / 1,000 at 9); sliver_l5 and
//   sliver_l6: the sphere with 8 nodes moved 90% to 99.999% of the way towards the middle of
//   an edge of their ring, leaving triangles with angles down to 0.0008 degrees and up to
//   179.998 degrees, none degenerate (w_max 40 times the sphere's at level 5).
// Explicit methods above their stability limit are expected to end unstable_detected.
//
// Outcomes: stable (Completed, no switch), switched_to_implicit (Completed after "auto"
// switched, SimulationStats::switchedAt), unstable_detected, budget_exhausted, failed. failed is
// checked here, apart from the simulator's guard: the final state (rolled back or not) has a NaN
// or infinity, or its energy exceeds physics::kBlowUpFactor times the physical bound below, or
// the simulator threw (the message says what).
//
// The energy bound: dE/dt = f.v - v'Bv <= |f|_{M^-1} |v|_M <= |f|_{M^-1} sqrt(2E) for the
// exact motion, so sqrt(E(t)) <= sqrt(E(0)) + (1 / sqrt 2) sum over pokes of |f_p|_{M^-1} times
// the time poke p has been active by t, |f|_{M^-1} = sqrt(sum_i f_i^2 / m_i) (exact for a net
// force on the free zero mode). E = v'Mv/2 + x'(K + F)x/2, computed here from the model's matrix.
// energy_ratio = E(t_end) / max(that bound, 1e-300), t_end the time reached.
//
// One JSON object per line, bench "stability", and kind:
//   "case"     case, parameter, value, description, level, nodes, surface ("sphere" | "sliver"),
//              material {tension, density, damping, foundation}, poke_n, dt (null: the methods'
//              default), duration, step_budget, omega_max (sqrt of Spectrum::omegaMaxSquared),
//              stable_dt {rk4, symplectic_euler, rkf45}, min_angle_deg, max_angle_deg,
//              shortest_edge.
//              With "auto" among the integrators: solve_costs {factor_nonzeros, factor_flops,
//              model {factorization_rhs, solve_rhs, least_factorization_rhs}, measured
//              {factorization_rhs, solve_rhs, rhs_seconds}}: the stiffness switch's cost model
//              (physics::SolveCosts) beside one factorisation, and the medians of 5 solves and
//              21 right-hand sides, timed here.
//   "run"      case, level, nodes, integrator, tolerance (adaptive; null otherwise), dt (the
//              fixed step run, or the adaptive first step; null when absent), duration,
//              step_budget, outcome, message, steps (accepted), rejected_steps, rhs_evals,
//              factorizations, analyses, switched_at (null: no switch), final_method, t_reached, energy,
//              energy_bound, energy_ratio, max_abs_x (null when not finite), finite, seconds (of
//              advanceTo only; the median of timed_runs runs: with repeats > 1 the case's
//              integrators run in rounds that take turns, at least `repeats` rounds and more, up to
//              15, while the fastest integrator's runs add up to under 0.2 s).
//   "summary"  size, cases, runs, outcomes {integrator: {outcome: count}}, assertions
//              {nothing_failed, implicit_always_stable (implicit_euler, implicit_trapezoid,
//              implicit_bdf2 end stable in every case), auto_completes_every_case (stable or
//              switched_to_implicit)}, violations ["case integrator: outcome (message)"], seconds;
//              with auto, rkf45 and implicit_bdf2 among the integrators, auto_vs_faster {target
//              1.2, repeats, worst_where_both_complete, within_target, cases {case: {faster,
//              both_complete, ratio}}}: auto's seconds over the faster plain method's (the one
//              that completed where only one did; a timing, so reported, not asserted).

#include <cstddef>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "membrane/physics/membrane_model.hpp"

namespace membrane::bench {

enum class StabilitySurface { Sphere, Sliver };

struct StabilityCase {
  std::string name;         // "tension_1e6_l5"
  std::string parameter;    // "base", "tension", "density", "damping", "poke", "dt", "level", "sliver"
  double value = 0;         // of the parameter (the level for "level", 0 for "dt_stable")
  std::string description;
  int level = 5;
  StabilitySurface surface = StabilitySurface::Sphere;
  physics::Material material{1.0, 1.0, 0.1, 0.0};
  double pokeNewtons = 1.0;
  std::optional<double> dt = 1e-2;  // s, fixed-step methods (the adaptive ones' first step)
  double duration = 1.0;            // s, simulated, from rest at t = 0
  std::size_t stepBudget = 20000;   // accepted steps
};

enum class StabilityBenchSize { Full, Quick };

/// The cases of the header, in its order. Quick (CI, well under a minute) is a subset at level
/// 5 and below that keeps one extreme of every parameter: base_l5, tension_1e6_l5,
/// density_1e-6_l5, damping_0_l5, damping_1e4_l5, poke_1e6_l5, dt_1e-1_l5, level_4, sliver_l5.
std::vector<StabilityCase> stabilityCases(StabilityBenchSize size);

struct StabilityBenchOptions {
  StabilityBenchSize size = StabilityBenchSize::Full;
  std::vector<StabilityCase> cases = stabilityCases(StabilityBenchSize::Full);
  std::vector<std::string> only;  // case names to run; empty: all of `cases`
  std::vector<std::string> integrators{"rkf45",          "rk4",     "symplectic_euler", "stormer_verlet",
                                       "verlet4",        "nystrom4", "implicit_euler",   "implicit_trapezoid",
                                       "implicit_bdf2",  "auto"};
  double tolerance = 1e-4;  // abs = rel of the adaptive methods, in (0, 0.1]
  int repeats = 1;          // rounds of runs of a case's integrators at least (see "run" above): seconds is their median
};

/// The defaults of one size.
StabilityBenchOptions stabilityBenchOptions(StabilityBenchSize size);

/// The sliver surface of sliver_l<level> (the header; 4 <= level <= 9).
geometry::GridField sliverSurface(int level);

/// Writes the JSON lines to jsonLines (flushed per line) and one progress line per run to
/// progress when non-null. invalid_argument naming the option for no cases, a name in `only`
/// that is not a case, an unknown integrator, no integrators, a tolerance outside (0, 0.1], or a
/// case with a level outside 4 .. 9, a non-positive duration or budget, or a bad material.
void runStabilityBench(const StabilityBenchOptions& options, std::ostream& jsonLines, std::ostream* progress);

}  // namespace membrane::bench
