#pragma once
// One peer's simulation of the membrane (DESIGN.md, "Physics"): the model, an integrator, the
// pokes, and what keeps a run honest:
// - guards: after every step x and v are checked for NaN and infinity, and the energy against
//   the physical bound E(t) <= E(t0) + W(t) (W the work done by the pokes; damping only takes
//   energy away): more than kBlowUpFactor times that bound is a blow-up. Either stops the run
//   with step, time and node, and rolls the state back to the last good step. Never silent.
// - stiffness: the stability limit of RKF45's step comes from the model's spectrum (once per
//   K). When its accepted steps sit within a factor 2 of that limit for kStiffSteps steps in a
//   row, its step is bound by stability. Whether BDF2 (L-stable, adaptive) would then be
//   cheaper, RKF45's error estimate cannot say (at the boundary the stiff modes are held at the
//   tolerance), so with stiff: auto (or the method "auto") the simulator decides from a cost
//   model before it factors anything, in right-hand sides (SolveCosts, from the symbolic
//   analysis of BDF2's matrix, which BDF2 then keeps):
//     RKF45 over the horizon: 6 stages a step at its steps of the stiff run so far, each
//       counted up to the stability limit (a step beyond it lasts only until the mode it does
//       not damp grows), the domain's share of a whole-surface right-hand side a stage;
//     BDF2 over the horizon: the factorisations to reach its step (2 at the first step, 2 a
//       doubling) and, each step, a solve and kBdf2StepRhs right-hand sides, at the step its
//       own error formula (2/9) h^3 |y'''| allows, with y''' from divided differences of x
//       over five RKF45 states three times the step it needs apart: x''' for x, x'''' for
//       v = x'. (The modes that bind RKF45's step ring at the tolerance in v, and in x only
//       1/|lambda| as much: v's own differences measured that ringing, which BDF2 damps, and
//       predicted steps a few times too short.) Its first step is that one, or less where
//       backward Euler's error (h^2 |y''| / 2) needs less.
//   The horizon is the longer of what is left of this advanceTo and the stiff run so far. It
//   switches when BDF2 comes out kSwitchMargin times cheaper, and logs the figures either way;
//   after a "no" the next decision waits for a stiff run twice as long. On trial: if BDF2's
//   step falls short of break-even by the model (a step costing what RKF45's do) after
//   kTrialSteps steps and has not grown for 5, or is still below RKF45's after 5, RKF45
//   returns and the next try needs 4x the stability-bound run; unless RKF45's steps went past
//   its stability limit in the stiff run: a mode it amplifies is growing there (the bench's
//   rkf45 runs of that kind end in the guard), and BDF2 keeps after 5 steps whatever its gain. "auto" also switches, for good, when a guard fires (after
//   rolling back) and when RKF45's step falls below min_step.
// - K re-assembly every k steps from the deformed surface (rest + x along the rest normal).
// - steps end exactly where a poke starts or stops (its force is a square pulse).

#include <array>
#include <cstddef>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "membrane/geometry/grid_field.hpp"
#include "membrane/physics/integrators.hpp"
#include "membrane/physics/membrane_model.hpp"
#include "membrane/physics/poke_loads.hpp"

namespace membrane::physics {

inline constexpr double kBlowUpFactor = 10;
inline constexpr int kStiffSteps = 15;
inline constexpr double kSwitchMargin = 1.3;  // BDF2 must come out this much cheaper than RKF45
inline constexpr double kBdf2StepRhs = 3;      // a BDF2 step beside its solve: two operator applications and the vector passes
inline constexpr int kTrialSteps = 20;

struct SimulationSettings {
  std::string method = "rkf45";  // integratorNames() or "auto"
  Tolerances tolerances{};       // adaptive methods (rkf45, implicit_bdf2, auto)
  std::optional<double> dt;      // s: the step of fixed-step methods; the first step of adaptive ones.
                                 // Absent: explicit fixed-step methods take 0.8 of their stability
                                 // limit, the implicit ones 1e-2 s, adaptive ones start at 1e-3 s.
  bool stiffAuto = true;         // switch rkf45 to implicit_bdf2 when stiffness is detected
  int stiffnessUpdateSteps = 0;  // re-assemble K from the deformed surface every k steps; 0 = never
};

enum class RunOutcome {
  Completed,         // reached the requested time
  UnstableDetected,  // a guard fired; state rolled back to the last good step
  BudgetExhausted,   // the step budget ran out first
};
std::string_view toString(RunOutcome outcome);

struct RunReport {
  RunOutcome outcome = RunOutcome::Completed;
  std::string message;    // for UnstableDetected: what, step, time, node
  std::size_t steps = 0;  // accepted steps in this call
};

struct SimulationStats {
  std::size_t acceptedSteps = 0, rejectedSteps = 0, rhsEvaluations = 0, factorizations = 0, stiffnessAssemblies = 1;
  std::size_t analyses = 0;  // the implicit methods' symbolic analyses (the switch's cost model's included)
  double smallestStep = std::numeric_limits<double>::infinity(), largestStep = 0;
  // The adaptive methods' error estimate over the accepted steps: the sum of each step's error
  // norm (the estimate over the tolerance, RMS over the domain: accepted when <= 1) and its
  // largest. 0 while a fixed-step method runs. The difference of two sums over the difference of
  // their steps is the mean estimate in between (the observer page's chart).
  double errorNormSum = 0, largestErrorNorm = 0;
  std::optional<double> switchedAt;  // simulated time of the switch to the implicit method
};

class Simulator {
 public:
  /// invalid_argument for a bad method name, setting, material or poke (naming it).
  Simulator(const geometry::GridField& rest, const Material& material, SimulationSettings settings,
            std::span<const protocol::Poke> pokes = {});
  ~Simulator();

  /// Advances to simulated time t (>= now), taking at most stepBudget more accepted steps.
  RunReport advanceTo(double t, std::size_t stepBudget = std::numeric_limits<std::size_t>::max());

  const State& state() const { return state_; }
  /// Replaces the state (x, v of size() entries, finite); invalid_argument otherwise.
  void setState(State state);
  /// The nodes this simulator integrates (a partitioned peer: its tiles and ghost rings;
  /// default every node). The explicit integrators compute only these; the implicit ones solve
  /// the whole surface. Either way, after each step the nodes outside the domain keep the
  /// values they had (the replicas other peers send, written with updateReplica).
  /// invalid_argument for a node beyond size().
  void setDomain(NodeDomain domain);
  /// Loose coupling's delay compensation on the domain's interface (MembraneModel::setInterfaceDelay).
  void setInterfaceDelay(double tau);
  const NodeDomain& domain() const { return model_.domain(); }
  /// Writes other peers' values into the current state (their tiles: ghosts and replicas): x
  /// at nodesX takes x's entries there, v at nodesV v's (x and v: size() entries each, the rest
  /// unread). Checks first: invalid_argument for a node beyond size() or a value not finite,
  /// and then nothing changes. Then forgets the integrator's history (a first-same-as-last stage
  /// is stale now) and raises the blow-up guard's bound by any energy the new values brought:
  /// energy flows in from the other peers' pokes, which this peer's work does not count. Costs
  /// what the nodes' rows cost, not the surface: a peer takes its neighbours' tiles many times
  /// a second.
  void updateReplica(std::span<const std::uint32_t> nodesX, std::span<const std::uint32_t> nodesV, std::span<const double> x,
                     std::span<const double> v);
  void addPoke(const protocol::Poke& poke) {
    loads_.add(poke);
    forcesValidUntil_ = -std::numeric_limits<double>::infinity();
  }

  std::size_t size() const { return model_.size(); }
  const MembraneModel& model() const { return model_; }
  const SimulationStats& stats() const { return stats_; }
  std::string_view method() const;  // the integrator running now (after a switch: the implicit one)
  bool adaptive() const;            // whether it estimates its error (stats().errorNormSum grows)
  /// The step the next advance starts with: a fixed-step method's dt (the scene's, or 0.8 of the
  /// stability limit), an adaptive one's proposal.
  double nextStep() const { return dt_; }
  /// The pokes' forces at time t into f (size() entries); false when none acts.
  bool forcesAt(double t, std::span<double> f) const { return loads_.forcesAt(t, f); }
  /// The first time after t at which a poke starts or stops (steps end there exactly).
  std::optional<double> nextForceChange(double t) const { return loads_.nextChange(t); }
  double energy() const { return model_.energy(state_.x, state_.v); }
  /// rest + x along the rest normals, duplicates in sync.
  geometry::GridField deformed() const;

  /// Receives one line per event worth a log line (switches, re-assemblies, guard stops).
  std::function<void(const std::string&)> log;

 private:
  /// Makes `name` the running integrator: the standby one when it has that name (it keeps its
  /// analysis and factorisations), else a new one; the one it replaces becomes the standby.
  void replaceIntegrator(std::string_view name);
  /// firstStep: BDF2's first step (default: RKF45's step now). onTrial: BDF2's step must
  /// reach keepGain times explicitStep (default: RKF45's step now) within kTrialSteps, or RKF45 returns.
  void switchToImplicit(const std::string& why, bool onTrial, std::optional<double> firstStep = std::nullopt, double keepGain = 0,
                        std::optional<double> explicitStep = std::nullopt);
  void judgeTrial();
  /// After an accepted stability-bound RKF45 step: the cost model (header), one decision per
  /// stiff run of stiffRequired_ steps. end: where this advanceTo stops (the horizon).
  void considerSwitch(double end);
  /// RKF45's right-hand sides per simulated second over the stiff run, in whole surfaces.
  double explicitRate() const;
  double domainShare() const;  // the domain's nodes over the surface's: an explicit stage's cost in whole right-hand sides
  void forgetStiffRun();
  /// The damping diagonal changed (the interface's): what was factored with it goes.
  void dampingChanged();
  /// The guard: nullopt when `energy` (of s) is within kBlowUpFactor of the bound, else what
  /// is wrong and where.
  std::optional<std::string> checkEnergy(double energy, const State& s) const;

  geometry::GridField rest_, normals_;
  SimulationSettings settings_;
  MembraneModel model_;
  PokeLoads loads_;
  std::unique_ptr<Integrator> integrator_;
  State state_, previous_, next_;  // now, before the last accepted step, being computed
  // The nodes outside the domain keep their values over a step: next_ must hold state_'s there
  // before it becomes state_. Each buffer remembers which version of state_'s outside it holds
  // (updateReplica writes the same values into the buffers that are current, so a partitioned
  // peer copies the outside only after setState, setDomain or a roll-back, not every step);
  // an implicit method writes the whole of next_, which then is copied every step.
  std::uint64_t outsideVersion_ = 0, previousOutside_ = 0, nextOutside_ = 0;
  SimulationStats stats_;
  bool started_ = false;
  std::unique_ptr<Integrator> standby_;  // the integrator switched from, or BDF2 analysed for the cost model
  // The counts of the integrators switched from, and the running one's when it began to run.
  std::size_t retiredRhs_ = 0, retiredFactorizations_ = 0, startRhs_ = 0, startFactorizations_ = 0;
  double dt_ = 0;               // the next step
  double lastStep_ = 0;
  double stableStep_ = 0;       // the integrator's stability limit for the model
  double energyBound_ = 0;      // E(t0) + W since the last K assembly
  double peakBound_ = 0;        // its largest value: the guard's reference
  // f_ holds the forces on [forcesFrom_, forcesValidUntil_): pokes change only at their ends.
  double forcesFrom_ = 0, forcesValidUntil_ = -std::numeric_limits<double>::infinity();
  bool forced_ = false;
  int stiffRun_ = 0;            // consecutive stability-bound steps
  int stiffRequired_ = kStiffSteps;  // how many make a decision (grows after a "no" or a failed trial)
  double stiffSpan_ = 0;             // simulated time of the stiff run, each step counted up to the stability limit
  bool stiffBeyond_ = false;         // a step of the stiff run went past the stability limit
  std::size_t stiffRejected_ = 0;    // stats_.rejectedSteps when it began
  // The cost model's decision in progress: RKF45 states at least sampleSpacing_ apart.
  std::vector<State> samples_;
  std::optional<SolveCosts> costs_;  // of the standby BDF2 on this model (its analysis), once per K and damping
  double sampleSpacing_ = 0, requiredStep_ = 0;
  struct Trial {
    double since;                // simulated time of the switch
    std::size_t acceptedSteps;   // stats_.acceptedSteps then
    double explicitStep;         // RKF45's step then
    double keepGain;             // the gain over it BDF2's step must reach
    bool explicitBeyond = false; // RKF45's stiff run had steps past its stability limit
    double lastStep = 0;         // BDF2's proposed step at the last accepted step
    std::size_t grewAt = 0;      // the trial's step count when that last grew
  };
  std::optional<Trial> trial_;   // BDF2 on trial after a stiffness switch
  std::size_t stepsSinceAssembly_ = 0;
  std::vector<double> f_;
  NodeDomain outside_;  // the complement of the domain: copied forward over each step
  std::vector<char> mark_;             // updateReplica's scratch: rows already gathered
  std::vector<std::uint32_t> rows_;    // updateReplica's scratch: the rows a change reaches
};

}  // namespace membrane::physics
