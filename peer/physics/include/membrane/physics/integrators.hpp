#pragma once
// Time integrators behind one interface (DESIGN.md, "Physics"), on y = (x, v),
// y' = (v, M^-1 (-B v - (K + F) x + f)). Integrators know the model only through
// MembraneModel (its acceleration; the implicit ones also its matrices).
//
//   rkf45               Runge-Kutta-Fehlberg 4(5), adaptive: the 4th-order solution is
//                       propagated (as Fehlberg and the paper do), the 5th-order one only
//                       estimates the error; steps are accepted when the RMS of
//                       (y5 - y4) / (abs + rel |y|) is at most 1.
//   rkf54               the same pair propagating its 5th-order solution (local extrapolation):
//                       the error then falls in proportion to the tolerance, not as tol^(4/5).
//   dopri5              Dormand and Prince's 5(4) pair, 5th order propagated, first stage same
//                       as last (6 evaluations a step); same error norm and controller.
//   rk4                 classical fourth order, fixed step.
//   symplectic_euler    v += h a(x, v); x += h v: first order, fixed step, energy bounded.
//   stormer_verlet      Stormer-Verlet (kick, drift, kick), second order, fixed step, one
//                       right-hand side a step (the closing sweep makes the next step's opening
//                       kick and drift), h omega <= 2.
//   verlet4             Stormer-Verlet on the modified equation's force u'' + h^2/12 u'''':
//                       fourth order in x and in the v it hands out, two right-hand sides a
//                       step, fixed step, h omega <= sqrt(12).
//   nystrom4            Nystrom's fourth-order Runge-Kutta-Nystrom method, three right-hand
//                       sides a step, fixed step, h omega <= 2.586.
//                       Both integrate, a step at a time, the undamped system of
//                       u = e^(c tau / 2) x (c = B / M, the same at every node; tau from the
//                       step's start), so the damping is exact and what is left has no velocity
//                       in it, as a Nystrom method needs; each stage is one pass over memory
//                       (nystrom_kernels.hpp). Loose coupling's interface damping, not
//                       proportional to M, decays those nodes' v by e^(-r h) after the step.
//                       Overdamped modes (w < c/2) grow in u, and are stable at any step, but
//                       accurate only while h c / 2 stays small: for heavy damping, stableStep
//                       bounds stability, not accuracy (the stiff methods are the ones to use).
//   implicit_euler      backward Euler: (M + hB + h^2 K') v1 = M v0 + h (f - K' x0), fixed step.
//   implicit_trapezoid  the trapezoidal rule (Newmark's average acceleration), second order,
//                       A-stable, energy-conserving: (M + h/2 B + h^2/4 K') v1 =
//                       (M - h/2 B - h^2/4 K') v0 - h K' x0 + h f; fixed step.
//   implicit_bdf2       variable-step BDF2, second order, L-stable (stiff modes are damped),
//                       adaptive on the same error norm as rkf45: the stiff method, the one
//                       "auto" and stiff: auto switch to.
// The explicit methods compute over model.domain() only (a partitioned peer's tiles and ghost
// rings, NodeDomain): entries of `to` and of their stages outside it are neither read for the
// result nor written, and the error norm is the RMS over the domain. The implicit methods solve
// the whole surface whatever the domain. K' = K + F. The implicit methods factor their matrix with SparseCholesky, once per step size
// and K (the symbolic analysis once per pattern), and keep the last few factorisations.

#include <cstddef>
#include <memory>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "membrane/physics/membrane_model.hpp"

namespace membrane::physics {

struct State {
  std::vector<double> x;  // displacement along the rest normal, per distinct node
  std::vector<double> v;  // its rate
  double t = 0;
};

struct Tolerances {
  double absolute = 1e-6;  // m (x) and m/s (v)
  double relative = 1e-6;
  double minStep = 1e-9;   // s; an adaptive method that would go below it fails (runtime_error)
  double maxStep = 0.1;    // s
};

/// The cost model of the implicit methods' linear algebra, in right-hand sides of the whole
/// surface (one MembraneModel::acceleration over every node: what the explicit methods pay a
/// stage), from the symbolic analysis of the model's matrix: the nonzeros of its Cholesky
/// factor L and the flops of one factorisation. A solve reads L twice; a factorisation runs
/// faster the larger its supernodes. The two laws are fitted to spheres of levels 4 to 9 on the
/// development machine; measured beside them in one run (membrane-bench stability prints both
/// for every case), they are within a factor 2 at levels 4 to 8, and at level 9 the
/// factorisation's is 2.7 times what was measured (there the right-hand side has left the
/// cache, which makes it dearer, and so the factorisation cheaper in its units):
///   solve = kSolveRhsPerNonzero * nnz(L) / n,  factorization = kFactorRhs * (flops / n)^kFactorExponent.
struct SolveCosts {
  double factorNonzeros = 0, factorFlops = 0;  // CHOLMOD's analysis
  double solve = 0;                            // right-hand sides, one forward and back substitution
  double factorization = 0;                    // right-hand sides, one numeric factorisation
};
inline constexpr double kSolveRhsPerNonzero = 0.6;
inline constexpr double kFactorRhs = 60;
inline constexpr double kFactorExponent = 0.3;
/// A factorisation's cost before the analysis, from the node count alone: the least flops seen
/// for a surface grid's nested-dissection factor, 24 n^1.5, through the law above (below the
/// analysed figure on every sphere and sliver of the bench: the switch uses it to skip an
/// analysis that could not pay).
double leastFactorizationRhs(std::size_t nodes);

/// What one attempted step did. Fixed-step methods always accept.
struct StepResult {
  bool accepted = true;
  double error = 0;   // the adaptive methods' error norm (accepted when <= 1); 0 for fixed steps
  double nextDt = 0;  // the step the method proposes next (fixed: the same dt)
  /// The energy of `from` (model.energy), computed in the same sweep as the first stage, so
  /// the simulator's blow-up guard costs no extra pass.
  double startEnergy = 0;
};

class Integrator {
 public:
  virtual ~Integrator() = default;
  virtual std::string_view name() const = 0;
  virtual bool adaptive() const { return false; }
  virtual bool implicit() const { return false; }

  /// Attempts one step of size dt from `from` with forces f (empty: none) held over it, and
  /// writes the new state to `to` (sized like from; not aliasing it). On rejection `to` is
  /// unspecified. Double buffering: the simulator keeps the last states for rollback without
  /// copying them.
  virtual StepResult attempt(const MembraneModel& model, const State& from, State& to, double dt,
                             std::span<const double> f) = 0;

  /// Advances state by exactly dt, accepted whatever an adaptive method's estimate says
  /// (fixed-step use: tests, references).
  void step(const MembraneModel& model, State& state, double dt, std::span<const double> f = {});

  /// Allocates (and touches) the working vectors for this model's size, so that stepping
  /// allocates nothing; attempt() does it on first use otherwise.
  virtual void prepare(const MembraneModel& model) { (void)model; }
  /// The model's K changed (re-assembled): drop what was computed from it.
  virtual void modelChanged() {}
  /// Forget the step history (after a rollback or a new state).
  virtual void restart() {}
  /// The forces f differ from the last step's (a poke started or stopped): drop what was
  /// evaluated with them (dopri5's last stage).
  virtual void forcesChanged() {}

  /// The largest step at which the method is stable on every mode of a model with this
  /// spectrum (MembraneModel::Spectrum); +infinity for the A-stable implicit methods.
  virtual double stableStep(const MembraneModel::Spectrum& spectrum) const = 0;

  std::size_t rhsEvaluations() const { return rhsEvaluations_; }
  std::size_t factorizations() const { return factorizations_; }
  /// The implicit methods' symbolic analyses: one per pattern of K, shared by every factorisation.
  virtual std::size_t analyses() const { return 0; }
  /// The implicit methods: what their linear algebra would cost on this model, before any of
  /// it is paid (SolveCosts); the symbolic analysis this needs is kept for their steps.
  /// nullopt for the explicit methods.
  virtual std::optional<SolveCosts> solveCosts(const MembraneModel& model) {
    (void)model;
    return std::nullopt;
  }

 protected:
  std::size_t rhsEvaluations_ = 0;
  std::size_t factorizations_ = 0;

 private:
  State scratch_;
};

/// One of the names above (not "auto", which is the simulator's); invalid_argument naming the
/// value and listing the names otherwise. The adaptive methods use the tolerances.
std::unique_ptr<Integrator> makeIntegrator(std::string_view name, const Tolerances& tolerances = {});

/// The names makeIntegrator knows, in the order reports list them.
std::span<const std::string_view> integratorNames();

/// The largest stable step of `method` on an undamped membrane of unit wave speed (tension
/// 1 N/m, density 1 kg/m^2) over `rest`: what a grid's smallest triangles cost an explicit
/// method (the step scales with the wave speed: divide by sqrt(tension / density)).
double unitWaveStableStep(const geometry::GridField& rest, std::string_view method = "rkf45");

}  // namespace membrane::physics
