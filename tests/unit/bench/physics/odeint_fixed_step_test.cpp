// Odeint's fixed-step second-order steppers as bench work-precision runs them: their stability
// limits, and their order against the damped mode's closed form (the damping taken out by the
// exact transformation of odeint_peers.hpp).
#include "membrane/bench/odeint_peers.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "membrane/bench/bench_problems.hpp"

namespace membrane::bench {
namespace {

double maxError(const std::vector<double>& x, const std::vector<double>& reference) {
  double worst = 0;
  for (std::size_t i = 0; i < x.size(); ++i) worst = std::max(worst, std::abs(x[i] - reference[i]));
  return worst;
}

TEST(OdeintFixedStep, StableStepsAreTheSteppersOwn) {
  const BenchProblem problem = modeProblem(4);
  const physics::MembraneModel model(problem.rest, problem.material);
  const double gamma = 0.5 * problem.material.damping / problem.material.density;
  const double omega = std::sqrt(model.spectrum().omegaMaxSquared - gamma * gamma);
  // Leapfrog's limit is h omega = 2, which the scan finds to its resolution (1e-3 in h omega).
  EXPECT_NEAR(odeintFixedStepStableStep("odeint_velocity_verlet", model) * omega, 2.0, 1.5e-3);
  // The six-stage method reaches further a step, less far an evaluation.
  const double mclachlan = odeintFixedStepStableStep("odeint_mclachlan_sb3a", model) * omega;
  EXPECT_GT(mclachlan, 2.0);
  EXPECT_LT(mclachlan, 6 * 2.0);
  EXPECT_THROW(odeintFixedStepStableStep("odeint_rkf78", model), std::invalid_argument);
}

TEST(OdeintFixedStep, EachShowsItsOrderOnTheDampedMode) {
  const BenchProblem problem = modeProblem(4);
  const physics::MembraneModel model(problem.rest, problem.material);
  const physics::PokeLoads loads(problem.rest, problem.pokes);
  const Reference reference = referenceSolution(problem);
  const double end = problem.start.t + problem.duration;
  for (const auto& [name, order] : {std::pair{"odeint_velocity_verlet", 2.0}, std::pair{"odeint_mclachlan_sb3a", 4.0}}) {
    const double dt = 0.5 * odeintFixedStepStableStep(name, model);
    const OdeintRun coarse = runOdeintFixedStepPeer(name, model, loads, problem.start, end, dt);
    const OdeintRun fine = runOdeintFixedStepPeer(name, model, loads, problem.start, end, dt / 2);
    const double e1 = maxError(coarse.x, reference.x), e2 = maxError(fine.x, reference.x);
    EXPECT_NEAR(std::log2(e1 / e2), order, 0.3) << name << ": errors " << e1 << " and " << e2;
    EXPECT_LT(e2, 1e-3) << name;
    // One evaluation a step and one to start (velocity_verlet), six a step (McLachlan).
    const std::size_t perStep = order == 2.0 ? 1 : 6;
    EXPECT_EQ(fine.rhsEvaluations, perStep * fine.acceptedSteps + (perStep == 1 ? 1 : 0)) << name;
    // The velocity comes back too: its error is of the same order.
    EXPECT_LT(maxError(fine.v, reference.v), 100 * e2 + 1e-12) << name;
  }
  EXPECT_THROW(runOdeintFixedStepPeer("odeint_velocity_verlet", model, loads, problem.start, end, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace membrane::bench
