#pragma once
// bench/physics, speed (issue 4, section 6): the right-hand side's sweep against the machine's
// memory bandwidth and against Eigen's sparse product with the same K, and how fast each
// integrator runs the bench-sphere scene against wall time, at what error.
//
// The scene (scenes/bench-sphere.json unless given): the unit sphere refined from the level-2
// grid with every node projected back onto the sphere after each level
// (geometry::subdividedSpherePositions; the scene's sphere_base_level), wave speed
// sqrt(T / rho) = 1, light damping, one poke; run at each of `levels` (the scene's own level is
// only what a plain simulate uses), at rest at t = 0.
//
// Per level, measured in the same run:
//   sweep: MembraneModel::acceleration(x, v, no forces, a) on a smooth x and v, timed in
//   batches of at least 1 ms, median over `sweepSamples` batches (taking turns with the
//   stencil's and Eigen's batches below, so that a busy machine slows all three alike);
//   ns_per_node_rhs = its time / distinct nodes. bytes_per_node = 80, what one sweep must
//   move from memory: x, v and a (8 bytes each), 6 off-diagonal weights (48, as six columns;
//   the diagonal is their negated sum, not read) and M^-1's diagonal (8; M^-1 B and M^-1 F
//   are constants). The rings cost nothing a node: they are runs of one offset pattern, about
//   a grid row each (StencilRun), and each node's neighbours' x are counted once, with x
//   (they are rows of the grid apart: in cache). Before the runs the sweep read 6 int16
//   offsets a node too (92 bytes).
//   The sweep is one fused pass (the kernel of peer/physics/src/sweep_kernels.hpp, AVX2 where
//   the CPU has it), so this is also what it moves.
//   gbytes_per_s = bytes_per_node * distinct nodes / sweep time (1e9 bytes per second).
//   stencil_ms: StiffnessStencil::apply alone (y = K x, 64 bytes a node; the generic sweep, not vectorised), the same timing.
//   eigen_spmv_ms: y = K x with K = model.stiffnessMatrix() copied into an
//   Eigen::SparseMatrix<double, RowMajor>, the same timing (eigen_gbytes_per_s counts its
//   values, inner and outer indices, x and y once).
//   stream_gbs: bench::measureStreamTriad (median), once per level just before these timings
//   (on a shared machine it varies by 2x over minutes; stream_best_gbs is its best run).
//   shortest_edge (m) of the surface, lambda_max (1/s^2): the largest eigenvalue of
//   M^-1 (K + F) by 120 steps of Lanczos on M^-1/2 (K + F) M^-1/2 (lambda_max_bound: the Ritz
//   value's residual bound), beside MembraneModel::spectrum()'s estimate (lambda_max_model).
//   reference: bench::referenceSolution (odeint_rkf78 at abs = rel = referenceTolerance) at
//   t = duration, once per level.
// Per level and method: physics::Simulator from rest with the method's settings (stiffness
// switch off), advanceTo(duration) timed alone (median of repeated runs below 0.5 s, up to 5 of
// them); realtime_factor = duration / that wall time; rel_error = |x - x_ref|_2 / |x_ref|_2 at
// t = duration.
// duration is 1 s except at the levels of shorterDuration (none by default: the level-9
// reference over 1 s took 49 s, level 8's 7 to 9 s, on one core): the lines say which
// (duration, duration_note). The full bench takes about 5 minutes, most of it level 9's runs.
//
// One JSON object per line, bench "physics", and kind:
//   "level"    level, grid_nodes, distinct_nodes, shortest_edge, lambda_max, lambda_max_bound,
//              lambda_max_model, omega_max (sqrt lambda_max), sweep_ms, ns_per_node_rhs,
//              bytes_per_node, gbytes_per_s, stencil_ms, stencil_gbytes_per_s,
//              eigen_spmv_ms, eigen_gbytes_per_s, eigen_over_sweep (> 1: the sweep is faster),
//              stream_gbs, stream_best_gbs, stream_ratio = gbytes_per_s / stream_gbs,
//              duration, duration_note, reference {method, tolerance, seconds, steps},
//              targets {sweep_ge_0_7_stream: stream_ratio >= 0.7,
//              sweep_1_25x_eigen_spmv: eigen_over_sweep >= 1.25} (issue 16 §2).
//   "run"      level, integrator, setting ("tol 0.0001", "dt 0.8 x stable", "dt 0.01 s"),
//              tolerance (null unless adaptive), dt (null unless fixed), grid_nodes,
//              distinct_nodes, ns_per_node_rhs, gbytes_per_s, stream_gbs, eigen_spmv_ms (the
//              level's), duration, duration_note, wall_seconds, min_wall_seconds, runs,
//              realtime_factor, rel_error, outcome ("completed" or the simulator's), message,
//              steps, rejected_steps, rhs_evals, factorizations.
//   "summary"  size, scene, stream_gbs {level: GB/s}, targets: sweep_ge_0_7_stream and
//              sweep_1_25x_eigen_spmv {level: bool}, rkf45_realtime_l7 {realtime_factor, met}
//              (null without level 7 or rkf45 at 1e-4), l8_fastest_accurate {integrator,
//              setting, realtime_factor, rel_error, met} (the level-8 run with rel_error
//              <= 0.01 and the highest realtime_factor; null without level 8; met false when
//              no run is that accurate), and notes.

#include <filesystem>
#include <iosfwd>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "membrane/bench/bench_problems.hpp"
#include "membrane/bench/stream.hpp"

namespace membrane::bench {

/// How one integrator runs: an adaptive one at a tolerance, a fixed-step one at a step or at a
/// fraction of its stability limit (Integrator::stableStep of the level's spectrum).
struct PhysicsBenchMethod {
  std::string integrator;                // physics::integratorNames()
  std::optional<double> tolerance;       // adaptive: abs = rel
  std::optional<double> dt;              // fixed: s
  std::optional<double> stableFraction;  // fixed, explicit: dt = this * the stability limit
};

enum class PhysicsBenchSize { Full, Quick };

/// rkf45 at 1e-4; rk4 and symplectic_euler at 0.8 and symplectic_euler at 0.4 of their limit;
/// implicit_trapezoid at 0.01 s and 0.03 s; implicit_bdf2 at 1e-4.
std::vector<PhysicsBenchMethod> physicsBenchMethods();

struct PhysicsBenchOptions {
  PhysicsBenchSize size = PhysicsBenchSize::Full;
  std::filesystem::path scene = "scenes/bench-sphere.json";
  std::vector<int> levels{6, 7, 8, 9};  // each in 3 .. 9
  std::vector<PhysicsBenchMethod> methods = physicsBenchMethods();
  double duration = 1.0;                                // s simulated
  std::map<int, double> shorterDuration;               // level -> s, where the reference would be too slow
  double referenceTolerance = kReferenceTolerance;
  int sweepSamples = 31;  // timed batches of the sweep, the stencil and Eigen's product, >= 5
  StreamTriadOptions stream{};
};

/// The defaults of one size. Quick (CI): levels 6 and 7.
PhysicsBenchOptions physicsBenchOptions(PhysicsBenchSize size);

/// Writes the JSON lines to jsonLines (flushed per line), progress (the STREAM figure, each
/// level's surface, sweep and reference, each run) to progress when non-null. invalid_argument
/// naming the option for no levels, a level outside 3 .. 9, no methods, an unknown integrator,
/// a method without the one setting its integrator needs, a non-positive duration or reference
/// tolerance, or sweepSamples < 5; SceneError / runtime_error from loading the scene, and
/// invalid_argument when its geometry is not the sphere.
void runPhysicsBench(const PhysicsBenchOptions& options, std::ostream& jsonLines, std::ostream* progress);

}  // namespace membrane::bench
