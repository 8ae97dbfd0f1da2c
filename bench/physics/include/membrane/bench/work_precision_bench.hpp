#pragma once
// bench/physics, work-precision (issue 4): the error each integrator leaves at the final time
// against the time it takes, ours (physics::Simulator) beside Boost.Odeint's controlled
// steppers on the same right-hand side (odeint_peers.hpp), on the problems of
// bench_problems.hpp (mode_l6 and mode_l7 with their exact solution, poked_blob against
// odeint_rkf78 at 1e-12).
//
// Integrators and their settings (tolerance_or_dt), ours in physics::integratorNames() order:
//   the adaptive ones (rkf45, implicit_bdf2) and odeint_rkf78, odeint_dopri5, odeint_cash_karp54:
//   at each of `tolerances`, abs = rel = tol, first step kFirstStep, maxStep 0.1 s, the
//   simulator's stiffness switch off (rkf45 stays rkf45).
//   rk4, symplectic_euler, stormer_verlet, verlet4 and nystrom4: fixedSteps steps from 0.9 of
//   the model's stability limit (Integrator::stableStep of MembraneModel::spectrum) down by
//   sqrt(2) (rk4), 2.5 (symplectic_euler), 3 (stormer_verlet) or 1.8 (verlet4, nystrom4) each; no step above the
//   limit is run (it only blows up), the problem line gives the limits.
//   implicit_euler: from 0.02 s down by 2.5; implicit_trapezoid: from 0.1 s down by 3.
//   odeint_velocity_verlet and odeint_mclachlan_sb3a (odeint's fixed-step steppers for
//   second-order systems, odeint_peers.hpp, damping as said there): fixedSteps steps from 0.9 of
//   their own limit (odeintFixedStepStableStep) down by 3 and 1.8.
// Only the integration is timed (advanceTo, or the odeint loop), not building the model, the
// simulator or the reference. A point that takes >= repeatBelowSeconds runs once; a faster one
// runs at least `repetitions` times and on until its runs add up to repeatBelowSeconds (at most
// 15 runs), and reports the median (seconds) and the best (min_seconds).
//
// One JSON object per line, bench "work_precision", and kind:
//   "problem"  one per problem, before its points: problem, level, nodes, description, duration,
//              material {tension, density, damping, foundation}, foundation_note, reference
//              {method, tolerance, seconds, steps}, mode {index, lambda, residual} (mode problems),
//              omega_max, stable_dt {rk4, symplectic_euler, stormer_verlet, verlet4, nystrom4, rkf45,
//              odeint_velocity_verlet, odeint_mclachlan_sb3a}, explicit_note, damping_note.
//   "point"    problem, level, nodes, integrator, family ("ours" or "odeint"), control
//              ("tolerance" or "dt"), tolerance_or_dt, seconds, min_seconds, runs, steps (accepted),
//              rejected_steps, rhs_evals, factorizations, max_error (max over nodes of |x - x_ref|
//              at the final time, m; relative for the modes, whose max |x0| = 1), rms_error,
//              outcome ("completed", or the simulator's outcome, or "failed") and message.
//   "summary"  per problem and error level of errorLevels, what each family needs to reach the
//              level: ours_* and odeint_* (integrator, tolerance_or_dt, seconds, max_error,
//              interpolated; null when none reaches it), speedup = odeint_seconds / ours_seconds,
//              target_met (ours at least as fast; false when only odeint reaches the level, null
//              when neither does), target_1_5x (the same for ours at least 1.5 times as fast). criterion: along each integrator's points sorted by max_error,
//              log seconds (and log tolerance_or_dt) piecewise linear in log max_error between the
//              two points that bracket the level, never past its most accurate point; a measured
//              point with max_error <= level counts where it is faster. The same from measured
//              points alone (the fastest with max_error <= level): ours_point_* and odeint_point_*
//              (integrator, tolerance_or_dt, seconds, max_error), point_speedup, target_met_points.
// csvPath: the points as CSV. plotPath: a PNG of max error against seconds, log-log, one panel per
// problem and one line per integrator, drawn by gnuplot (pngcairo) from a script written beside it
// (the same name with .gp).

#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

namespace membrane::bench {

inline constexpr double kFirstStep = 1e-3;  // s, the adaptive methods' first try

enum class WorkPrecisionSize { Full, Quick };

struct WorkPrecisionOptions {
  std::vector<std::string> problems{"mode_l6", "mode_l7", "poked_blob"};    // bench_problems.hpp names
  std::vector<double> tolerances{1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9};  // >= 5, each in (0, 0.1]
  int fixedSteps = 6;                                                       // steps per fixed-step method, >= 5
  std::vector<double> errorLevels{1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8};      // of the summary lines, > 0
  std::vector<std::string> integrators;  // only these (ours or odeint's names); empty: every one
  double repeatBelowSeconds = 0.2;  // points faster than this are repeated
  int repetitions = 3;              // runs of such a point (the median is reported), >= 3
  std::optional<std::string> csvPath;
  std::optional<std::string> plotPath;
};

/// The defaults of one size. Quick (CI, well under a minute) is Full on small problems:
/// mode_l5 and poked_blob_l5 (2,050 nodes each).
WorkPrecisionOptions workPrecisionOptions(WorkPrecisionSize size);

/// Writes the JSON lines to jsonLines (flushed per line), one progress line per point and per
/// reference to progress when non-null, then the CSV and the plot. invalid_argument naming the
/// option for an unknown problem, fewer than 5 tolerances or fixed steps, a tolerance outside
/// (0, 0.1], no or a non-positive error level, repetitions < 3 or a negative repeatBelowSeconds;
/// runtime_error when the CSV, the script or the PNG cannot be written (checked before the run),
/// or gnuplot is missing or fails.
void runWorkPrecisionBench(const WorkPrecisionOptions& options, std::ostream& jsonLines, std::ostream* progress);

}  // namespace membrane::bench
