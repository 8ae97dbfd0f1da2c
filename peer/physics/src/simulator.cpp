#include "membrane/physics/simulator.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <tuple>

#include "membrane/geometry/surface.hpp"
#include "switch_prediction.hpp"

namespace membrane::physics {
namespace {

std::string seconds(double t) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g s", t);
  return buffer;
}

std::string number(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.4g", value);
  return buffer;
}

std::string nodeName(const protocol::TetraGrid& grid, std::size_t id) {
  const auto node = grid.canonicalNode(protocol::DistinctId(id));
  return "node " + std::to_string(id) + " (grid " + std::to_string(node.r) + ", " + std::to_string(node.c) + ")";
}

}  // namespace

namespace detail {

StepPrediction predictSteps(std::span<const State, 5> samples, const Tolerances& tol) {
  std::array<double, 5> t{};
  for (std::size_t k = 0; k < 5; ++k) t[k] = samples[4 - k].t;  // newest first
  const State& newest = samples[4];
  const std::size_t n = newest.x.size();
  double sumEuler = 0, sumBdf2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    std::array<double, 5> d{}, order{};  // order[p] = x[t0 .. tp]
    for (std::size_t k = 0; k < 5; ++k) d[k] = samples[4 - k].x[i];
    for (std::size_t p = 1; p < 5; ++p) {  // in place: d[k] becomes x[tk .. tk+p]
      for (std::size_t k = 0; k + p < 5; ++k) d[k] = (d[k] - d[k + 1]) / (t[k] - t[k + p]);
      order[p] = d[0];
    }
    const double sx = tol.absolute + tol.relative * std::abs(newest.x[i]);
    const double sv = tol.absolute + tol.relative * std::abs(newest.v[i]);
    const double ex = order[2] / sx, ev = 3 * order[3] / sv;   // backward Euler's, over h^2
    const double bx = order[3] / sx, bv = 4 * order[4] / sv;   // BDF2's, over (4/3) h^3
    sumEuler += ex * ex + ev * ev;
    sumBdf2 += bx * bx + bv * bv;
  }
  const double euler = std::sqrt(sumEuler / double(2 * n)), bdf2 = std::sqrt(sumBdf2 / double(2 * n));
  StepPrediction p;
  p.bdf2 = bdf2 > 0 ? std::min(std::cbrt(0.5 / (4.0 / 3.0 * bdf2)), tol.maxStep) : tol.maxStep;
  p.euler = euler > 0 ? std::min(std::sqrt(0.5 / euler), tol.maxStep) : tol.maxStep;
  return p;
}

}  // namespace detail

std::string_view toString(RunOutcome outcome) {
  switch (outcome) {
    case RunOutcome::Completed: return "completed";
    case RunOutcome::UnstableDetected: return "unstable_detected";
    case RunOutcome::BudgetExhausted: return "budget_exhausted";
  }
  return "?";
}

Simulator::Simulator(const geometry::GridField& rest, const Material& material, SimulationSettings settings,
                     std::span<const protocol::Poke> pokes)
    : rest_(rest),
      normals_(geometry::vertexNormals(rest)),
      settings_(std::move(settings)),
      model_(rest, material),
      loads_(rest, pokes) {
  if (settings_.dt && !(*settings_.dt > 0 && std::isfinite(*settings_.dt))) {
    throw std::invalid_argument("integrator.dt must be positive and finite, got " + number(*settings_.dt));
  }
  if (settings_.stiffnessUpdateSteps < 0) {
    throw std::invalid_argument("integrator.stiffness_update_steps must be >= 0, got " +
                                std::to_string(settings_.stiffnessUpdateSteps));
  }
  const bool isAuto = settings_.method == "auto";
  integrator_ = makeIntegrator(isAuto ? "rkf45" : settings_.method, settings_.tolerances);
  const std::size_t n = model_.size();
  state_ = {std::vector<double>(n, 0.0), std::vector<double>(n, 0.0), 0.0};
  previous_ = next_ = state_;  // the step loop's buffers, allocated once
  f_.assign(n, 0.0);
  if (settings_.dt) {
    dt_ = *settings_.dt;
  } else if (integrator_->adaptive()) {
    dt_ = std::min(settings_.tolerances.maxStep, 1e-3);
  } else if (integrator_->implicit()) {
    dt_ = 1e-2;
  } else {
    dt_ = 0.8 * integrator_->stableStep(model_.spectrum());
  }
  stableStep_ = integrator_->stableStep(model_.spectrum());
  integrator_->prepare(model_);
}

Simulator::~Simulator() = default;

std::string_view Simulator::method() const { return integrator_->name(); }
bool Simulator::adaptive() const { return integrator_->adaptive(); }

void Simulator::setState(State state) {
  if (state.x.size() != size() || state.v.size() != size()) {
    throw std::invalid_argument("setState: x and v need " + std::to_string(size()) + " entries");
  }
  for (std::size_t i = 0; i < size(); ++i) {
    if (!std::isfinite(state.x[i]) || !std::isfinite(state.v[i])) {
      throw std::invalid_argument("setState: x or v is not finite at " + nodeName(rest_.grid(), i));
    }
  }
  if (!std::isfinite(state.t)) throw std::invalid_argument("setState: t is not finite");
  state_ = std::move(state);
  ++outsideVersion_;
  integrator_->restart();
  forcesValidUntil_ = -std::numeric_limits<double>::infinity();
  energyBound_ = peakBound_ = energy();
}

void Simulator::setDomain(NodeDomain domain) {
  NodeDomain outside = domain.complement(size());  // throws for a node beyond size()
  model_.setDomain(std::move(domain));
  outside_ = std::move(outside);
  ++outsideVersion_;  // nodes that were the domain's are outside now
  // The interface moved with the domain, and its damping with it: the implicit methods' matrix.
  if (model_.interfaceDelay() > 0) dampingChanged();
  integrator_->restart();
  forgetStiffRun();
}

void Simulator::setInterfaceDelay(double tau) {
  model_.setInterfaceDelay(tau);
  dampingChanged();
  integrator_->restart();
}

void Simulator::dampingChanged() {
  integrator_->prepare(model_);
  integrator_->modelChanged();  // the implicit methods' factorisations hold the old damping
  if (standby_) standby_->modelChanged();
  costs_.reset();
}

void Simulator::updateReplica(std::span<const std::uint32_t> nodesX, std::span<const std::uint32_t> nodesV, std::span<const double> x,
                              std::span<const double> v) {
  const std::size_t n = size();
  if (x.size() != n || v.size() != n) throw std::invalid_argument("updateReplica: x and v need " + std::to_string(n) + " entries");
  for (const auto& [nodes, values, name] : {std::tuple{nodesX, x, "x"}, std::tuple{nodesV, v, "v"}}) {
    for (const std::uint32_t i : nodes) {
      if (i >= n) throw std::invalid_argument("updateReplica: node " + std::to_string(i) + " is beyond the model's " + std::to_string(n));
      if (!std::isfinite(values[i])) throw std::invalid_argument(std::string("updateReplica: ") + name + " is not finite at " + nodeName(rest_.grid(), i));
    }
  }
  if (nodesX.empty() && nodesV.empty()) return;
  // The guard's energy is the whole surface's, the replicas' included: energy flows across the
  // boundary between peers all the time, and their writes bring it in. A changed x reaches its
  // own row and its neighbours', a changed v its own row only.
  mark_.resize(n, 0);
  rows_.clear();
  const auto gather = [&](std::uint32_t i) {
    if (!mark_[i]) {
      mark_[i] = 1;
      rows_.push_back(i);
    }
  };
  const auto& rings = model_.stiffness().rings();
  for (const std::uint32_t i : nodesX) {
    gather(i);
    for (int k = 0; k < rings[i].count; ++k) gather(rings[i].ids[std::size_t(k)]);
  }
  for (const std::uint32_t i : nodesV) gather(i);
  const double before = model_.energyOf(rows_, state_.x, state_.v);
  // Into the state, and into the other buffers that hold its outside as it is: they stay so.
  for (State* s : {&state_, previousOutside_ == outsideVersion_ ? &previous_ : nullptr, nextOutside_ == outsideVersion_ ? &next_ : nullptr}) {
    if (!s) continue;
    for (const std::uint32_t i : nodesX) s->x[i] = x[i];
    for (const std::uint32_t i : nodesV) s->v[i] = v[i];
  }
  const double gained = model_.energyOf(rows_, state_.x, state_.v) - before;
  for (const std::uint32_t i : rows_) mark_[i] = 0;
  integrator_->restart();
  if (gained > 0) {
    energyBound_ += gained;
    peakBound_ = std::max(peakBound_, energyBound_);
  }
}

geometry::GridField Simulator::deformed() const { return geometry::displacedAlongNormals(rest_, normals_, state_.x); }

void Simulator::replaceIntegrator(std::string_view name) {
  retiredRhs_ += integrator_->rhsEvaluations() - startRhs_;
  retiredFactorizations_ += integrator_->factorizations() - startFactorizations_;
  std::unique_ptr<Integrator> next =
      standby_ && standby_->name() == name ? std::move(standby_) : makeIntegrator(name, settings_.tolerances);
  standby_ = std::move(integrator_);
  integrator_ = std::move(next);
  integrator_->prepare(model_);
  integrator_->restart();
  startRhs_ = integrator_->rhsEvaluations();
  startFactorizations_ = integrator_->factorizations();
  stableStep_ = integrator_->stableStep(model_.spectrum());
  forgetStiffRun();
}

void Simulator::forgetStiffRun() {
  stiffRun_ = 0;
  stiffSpan_ = 0;
  stiffBeyond_ = false;
  stiffRejected_ = stats_.rejectedSteps;
  samples_.clear();
}

double Simulator::domainShare() const { return double(model_.domain().count()) / double(std::max<std::size_t>(size(), 1)); }

double Simulator::explicitRate() const {
  const double attempts = double(stiffRun_) + double(stats_.rejectedSteps - stiffRejected_);
  return stiffSpan_ > 0 ? 6 * domainShare() * attempts / stiffSpan_ : 0.0;
}

void Simulator::switchToImplicit(const std::string& why, bool onTrial, std::optional<double> firstStep, double keepGain,
                                 std::optional<double> explicitStep) {
  const double h = explicitStep.value_or(dt_);
  const bool beyond = stiffBeyond_;  // (replaceIntegrator forgets the stiff run)
  replaceIntegrator("implicit_bdf2");
  if (firstStep) dt_ = *firstStep;
  stats_.switchedAt = state_.t;
  trial_ = onTrial ? std::optional<Trial>(Trial{state_.t, stats_.acceptedSteps, h, keepGain, beyond, dt_, 0}) : std::nullopt;
  if (log) {
    log("t = " + seconds(state_.t) + ": " + why + "; switching to implicit_bdf2 (first step " + seconds(dt_) + ")" +
        (onTrial ? ", on trial for " + std::to_string(kTrialSteps) + " steps" : ""));
  }
}

void Simulator::judgeTrial() {
  if (!trial_) return;
  const std::size_t steps = stats_.acceptedSteps - trial_->acceptedSteps;
  // BDF2's step now (the one it proposes), against RKF45's: decided once BDF2 has settled
  // (kTrialSteps steps), or early when it is already far enough ahead or still behind after 5.
  // (A step still doubling is not judged short: BDF2 started where the prediction could vouch
  // for, which the stiff modes' ringing in RKF45's states may have held below its reach.)
  const double gain = dt_ / trial_->explicitStep;
  if (dt_ > trial_->lastStep) trial_->grewAt = steps;
  trial_->lastStep = dt_;
  const bool settled = steps >= std::size_t(kTrialSteps) && steps - trial_->grewAt >= 5;
  const bool keep = (gain >= trial_->keepGain || trial_->explicitBeyond) && steps >= 5;
  const bool drop = (steps >= 5 && gain < 1) || (settled && gain < trial_->keepGain);
  if (keep) {
    if (log) {
      log("t = " + seconds(state_.t) + ": implicit_bdf2 keeps: its step is " + seconds(dt_) + ", " + number(gain) + "x rkf45's" +
          (gain < trial_->keepGain ? " (below break-even, " + number(trial_->keepGain) + "x, but rkf45's steps went past its stability limit)" : ""));
    }
    trial_.reset();
    return;
  }
  if (!drop) return;
  // Not worth a solve per step: back to RKF45, and ask for a longer stiff run before trying again.
  const double explicitStep = trial_->explicitStep, implicitStep = dt_, needed = trial_->keepGain;
  trial_.reset();
  replaceIntegrator("rkf45");
  dt_ = explicitStep;
  stats_.switchedAt.reset();
  stiffRequired_ *= 4;
  if (log) {
    log("t = " + seconds(state_.t) + ": implicit_bdf2's step is " + seconds(implicitStep) + ", only " + number(gain) + "x rkf45's (" +
        number(needed) + "x needed) after " + std::to_string(steps) + " steps: back to rkf45; the next switch needs " +
        std::to_string(stiffRequired_) + " stability-bound steps");
  }
}

void Simulator::considerSwitch(double end) {
  const Tolerances& tol = settings_.tolerances;
  const double horizon = std::max(end - state_.t, stiffSpan_);
  const double explicitCost = horizon * explicitRate();
  const double explicitStep = stiffSpan_ / double(stiffRun_);
  auto stay = [&](const std::string& why) {
    stiffRequired_ = 2 * stiffRun_;
    samples_.clear();
    if (log) {
      log("t = " + seconds(state_.t) + ": rkf45's step " + seconds(explicitStep) + " has stayed within a factor 2 of its stability limit " +
          seconds(stableStep_) + " for " + std::to_string(stiffRun_) + " steps, but stays: " + why + "; the next decision after " +
          std::to_string(stiffRequired_) + " stability-bound steps");
    }
  };
  const auto take = [&] { samples_.push_back(state_); };

  if (samples_.empty() && explicitCost / kSwitchMargin <= 2 * leastFactorizationRhs(size())) {
    stay("over the horizon " + seconds(horizon) + " it costs " + number(explicitCost) +
         " right-hand sides, less than two factorisations could (" + number(leastFactorizationRhs(size())) + " each at least)");
    return;
  }
  if (!standby_ || standby_->name() != "implicit_bdf2") {
    standby_ = makeIntegrator("implicit_bdf2", tol);
    costs_.reset();
  }
  if (!costs_) costs_ = standby_->solveCosts(model_);  // the analysis, once per pattern
  const SolveCosts& costs = *costs_;
  const double stepCost = costs.solve + kBdf2StepRhs;  // a BDF2 step, in right-hand sides
  if (samples_.empty()) {
    // What BDF2's steps may cost over the horizon, its first two factorisations paid, for it
    // to come out kSwitchMargin times cheaper: the step it needs for that.
    const double budget = explicitCost / kSwitchMargin - 2 * costs.factorization;
    if (budget <= 0) {
      stay("over the horizon " + seconds(horizon) + " it costs " + number(explicitCost) +
           " right-hand sides, less than implicit_bdf2's first two factorisations (" + number(costs.factorization) + " each)");
      return;
    }
    requiredStep_ = stepCost * horizon / budget;
    if (requiredStep_ > tol.maxStep) {
      stay("implicit_bdf2 would need steps of " + seconds(requiredStep_) + ", beyond max_step");
      return;
    }
    sampleSpacing_ = 3 * requiredStep_;
    take();
    return;
  }
  if (state_.t - samples_.back().t >= sampleSpacing_) take();
  if (samples_.size() < 5) return;

  // What BDF2 and its backward-Euler start could do from here (switch_prediction.hpp).
  const detail::StepPrediction predicted =
      detail::predictSteps(std::span<const State, 5>(samples_.data(), 5), tol);
  const double bdf2Step = predicted.bdf2;
  const double firstStep = std::min(bdf2Step, predicted.euler);
  const double doublings = std::max(0.0, std::ceil(std::log2(bdf2Step / firstStep)));
  const double factorizations = 2 + 2 * doublings;
  const double implicitCost = factorizations * costs.factorization + horizon * stepCost / bdf2Step;
  const std::string figures = "over the horizon " + seconds(horizon) + ", rkf45 costs " + number(explicitCost) +
                              " right-hand sides, implicit_bdf2 " + number(implicitCost) + " (steps of " + seconds(bdf2Step) +
                              " predicted, " + number(factorizations) + " factorisations of " + number(costs.factorization) +
                              ", a step " + number(stepCost) + ")";
  if (implicitCost * kSwitchMargin > explicitCost) {
    stay(figures);
    return;
  }
  // BDF2 on trial: its step must reach break-even, where a step of it costs what RKF45's steps
  // over the same time do (the margin was for the switch: no back and forth at the edge).
  const double keepGain = stepCost / (6 * domainShare());
  switchToImplicit("rkf45's step " + seconds(explicitStep) + " has stayed within a factor 2 of its stability limit " + seconds(stableStep_) +
                       " (w_max " + number(std::sqrt(model_.spectrum().omegaMaxSquared)) + " rad/s) for " + std::to_string(stiffRun_) +
                       " steps: bound by stability; " + figures,
                   /*onTrial=*/true, firstStep, keepGain, explicitStep);
}

std::optional<std::string> Simulator::checkEnergy(double energy, const State& s) const {
  const double limit = kBlowUpFactor * peakBound_;
  if (energy <= limit || (limit == 0 && energy == 0)) return std::nullopt;
  // Name the node: the first non-finite one, or the largest displacement.
  std::size_t worst = 0;
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    if (!std::isfinite(s.x[i]) || !std::isfinite(s.v[i])) {
      return "x or v is not finite at " + nodeName(rest_.grid(), i);
    }
    if (std::abs(s.x[i]) > std::abs(s.x[worst])) worst = i;
  }
  if (!std::isfinite(energy)) return "the energy is not finite";
  return "the energy " + number(energy) + " J exceeds " + number(kBlowUpFactor) + " x its bound " + number(peakBound_) +
         " J (initial energy plus the pokes' work); largest |x| " + number(std::abs(s.x[worst])) + " m at " +
         nodeName(rest_.grid(), worst);
}

RunReport Simulator::advanceTo(double t, std::size_t stepBudget) {
  if (!std::isfinite(t) || t < state_.t) {
    throw std::invalid_argument("advanceTo: " + number(t) + " s is not a finite time at or after now (" + seconds(state_.t) + ")");
  }
  RunReport report;
  const bool isAuto = settings_.method == "auto";
  const bool watchStiffness = isAuto || settings_.stiffAuto;
  if (!started_) {
    energyBound_ = peakBound_ = energy();
    started_ = true;
  }
  bool havePrevious = false;  // previous_ holds the state before the last accepted step
  double previousWork = 0;
  const double end = t;

  // Rolls back to the state before the step that produced an over-energetic state.
  auto rollBack = [&](const std::string& what, std::size_t stepNumber) {
    const State& bad = state_;
    const double badTime = bad.t;
    if (havePrevious) {
      std::swap(state_, previous_);
      energyBound_ -= previousWork;
      ++outsideVersion_;  // the state's outside is previous_'s now: the other buffers copy it again
    }
    integrator_->restart();
    return what + " at step " + std::to_string(stepNumber) + ", t = " + seconds(badTime) + " (" +
           std::string(integrator_->name()) + ", dt " + seconds(lastStep_) + "); rolled back to t = " + seconds(state_.t);
  };

  while (end - state_.t > 1e-12 * std::max(1.0, std::abs(end))) {
    if (report.steps >= stepBudget) {
      report.outcome = RunOutcome::BudgetExhausted;
      report.message = "step budget of " + std::to_string(stepBudget) + " spent at t = " + seconds(state_.t);
      return report;
    }
    // Forces are constant until the next poke starts or stops.
    const double now = state_.t;
    if (now >= forcesValidUntil_ || now < forcesFrom_) {  // a new window of constant forces
      forced_ = loads_.forcesAt(now, f_);
      integrator_->forcesChanged();
      forcesFrom_ = now;
      forcesValidUntil_ = loads_.nextChange(now).value_or(std::numeric_limits<double>::infinity());
    }
    const bool forced = forced_;
    const double windowEnd = std::min(end, forcesValidUntil_);
    double h = dt_;
    if (integrator_->adaptive()) h = std::min(h, settings_.tolerances.maxStep);
    bool shortened = false;
    if (windowEnd - now <= h * 1.01) {  // stretch or shorten the step to land on the window's end
      h = windowEnd - now;
      shortened = h < dt_;

    }
    const StepResult result = integrator_->attempt(model_, state_, next_, h, forced ? std::span<const double>(f_) : std::span<const double>{});
    lastStep_ = h;
    stats_.rhsEvaluations = retiredRhs_ + integrator_->rhsEvaluations() - startRhs_;
    stats_.factorizations = retiredFactorizations_ + integrator_->factorizations() - startFactorizations_;
    stats_.analyses = integrator_->analyses() + (standby_ ? standby_->analyses() : 0);
    // The energy of the state this step started from: the guard on the last accepted step.
    if (auto fault = checkEnergy(result.startEnergy, state_)) {
      const std::string message = rollBack(*fault, stats_.acceptedSteps);
      if (isAuto && !integrator_->implicit()) {
        switchToImplicit("guard: " + message, /*onTrial=*/false);
        continue;
      }
      report.outcome = RunOutcome::UnstableDetected;
      report.message = message;
      if (log) log("t = " + seconds(state_.t) + ": " + message);
      return report;
    }
    if (!result.accepted) {
      ++stats_.rejectedSteps;
      dt_ = result.nextDt;
      if (dt_ < settings_.tolerances.minStep) {
        const std::string message = "step size " + seconds(dt_) + " fell below min_step " + seconds(settings_.tolerances.minStep) +
                                    " at t = " + seconds(state_.t) + " (" + std::string(integrator_->name()) + ")";
        if (isAuto && !integrator_->implicit()) {
          switchToImplicit(message, /*onTrial=*/false);
          dt_ = settings_.tolerances.minStep * 1e3;
          continue;
        }
        report.outcome = RunOutcome::UnstableDetected;
        report.message = message;
        if (log) log(message);
        return report;
      }
      continue;
    }
    // Nodes outside the domain keep their values (replicas of other peers' tiles).
    if (integrator_->implicit() || nextOutside_ != outsideVersion_) {
      outside_.forEachRange([&](std::size_t begin, std::size_t end) {
        std::copy(state_.x.begin() + std::ptrdiff_t(begin), state_.x.begin() + std::ptrdiff_t(end), next_.x.begin() + std::ptrdiff_t(begin));
        std::copy(state_.v.begin() + std::ptrdiff_t(begin), state_.v.begin() + std::ptrdiff_t(end), next_.v.begin() + std::ptrdiff_t(begin));
      });
      nextOutside_ = outsideVersion_;
    }
    // Accepted: rotate the buffers (previous <- state <- next) without copying.
    double work = 0;
    if (forced) {  // outside the domain next equals state: the domain's rows are the work
      model_.domain().forEachRange([&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) work += f_[i] * (next_.x[i] - state_.x[i]);
      });
    }
    std::swap(previous_, state_);
    std::swap(state_, next_);
    nextOutside_ = previousOutside_;  // next_ is the old previous_
    previousOutside_ = outsideVersion_;
    havePrevious = true;
    previousWork = work;
    energyBound_ += work;
    peakBound_ = std::max(peakBound_, energyBound_);
    ++report.steps;
    ++stats_.acceptedSteps;
    stats_.smallestStep = std::min(stats_.smallestStep, h);
    stats_.largestStep = std::max(stats_.largestStep, h);
    stats_.errorNormSum += result.error;
    stats_.largestErrorNorm = std::max(stats_.largestErrorNorm, result.error);
    if (integrator_->adaptive()) {
      // A step shortened to meet a window's end keeps the proposed size's ladder.
      dt_ = shortened ? std::min(dt_ * result.nextDt / h, settings_.tolerances.maxStep) : result.nextDt;
    }

    // Stiffness: RKF45's accepted steps within a factor 2 of its stability limit, many in a
    // row. Its error estimate cannot say whether accuracy would allow more (at the boundary the
    // stiff modes sit at the tolerance): the cost model decides (header, considerSwitch).
    if (watchStiffness && integrator_->name() == "rkf45" && !shortened) {
      if (h >= 0.5 * stableStep_) {
        ++stiffRun_;
        // At its stability limit, not beyond: a step past it (a mode nothing excites yet) holds
        // only until that mode grows from rounding, and then RKF45's step falls to the limit.
        stiffSpan_ += std::min(h, stableStep_);
        stiffBeyond_ = stiffBeyond_ || h > stableStep_;
        if (stiffRun_ >= stiffRequired_) considerSwitch(end);
      } else {
        forgetStiffRun();
      }
    }
    judgeTrial();

    if (settings_.stiffnessUpdateSteps > 0 && ++stepsSinceAssembly_ >= std::size_t(settings_.stiffnessUpdateSteps)) {
      stepsSinceAssembly_ = 0;
      model_.updateStiffness(deformed());
      integrator_->modelChanged();
      if (standby_) standby_->modelChanged();
      costs_.reset();
      stableStep_ = integrator_->stableStep(model_.spectrum());
      ++stats_.stiffnessAssemblies;
      energyBound_ = peakBound_ = energy();  // a new K, a new energy: the bound starts again
      havePrevious = false;
    }
  }
  // The last state's energy, which no later step has checked: the domain's terms, as each
  // step's first stage sums them (the whole surface on one peer).
  if (auto fault = checkEnergy(model_.domainEnergy(state_.x, state_.v), state_)) {
    const std::string message = rollBack(*fault, stats_.acceptedSteps);
    report.outcome = RunOutcome::UnstableDetected;
    report.message = message;
    if (log) log("t = " + seconds(state_.t) + ": " + message);
    return report;
  }
  state_.t = end;  // exactly, not within rounding
  return report;
}

}  // namespace membrane::physics
