// Loose coupling's delay compensation (MembraneModel::setInterfaceDelay): two simulators, each
// integrating half the sphere against the other's x as it was at the last exchange, 30 times a
// simulated second (what two loose peers do), against one simulator doing the whole; and the
// damping's place: the domain nodes that read a ghost, nowhere else.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "membrane/geometry/sphere.hpp"
#include "membrane/physics/simulator.hpp"

namespace membrane::physics {
namespace {

constexpr int kLevel = 6;  // level 5's high modes are slow enough for the material's damping to hold them
constexpr double kHz = 30;
// The age the damping is for, in replication intervals: the mean of a sample held for one
// interval (peer/session uses the same, kLooseInterfaceDelayIntervals).
constexpr double kDelayIntervals = 0.5;

struct LooseRun {
  double largest = 0;       // max |x| over the run
  double fromOnePeer = 0;   // max |x - x_one_peer| at the exchanges
  bool guardTripped = false;
};

LooseRun looseHalves(double tau, double seconds) {
  const geometry::GridField rest = geometry::spherePositions(kLevel);
  const Material material{1.0, 1.0, 0.4, 0.0};
  SimulationSettings settings;
  settings.tolerances.absolute = settings.tolerances.relative = 1e-5;
  settings.stiffAuto = true;  // the scenes' default: rkf45, and BDF2 when its cost model says so at the stability limit
  const std::vector<protocol::Poke> pokes{{kLevel, 2080, {0.25, 0.25, 0.5}, -0.5, 0.15, 0.1, 0.5}};
  Simulator one(rest, material, settings, pokes);
  Simulator a(rest, material, settings, pokes), b(rest, material, settings, pokes);
  const auto n = std::uint32_t(one.size());
  std::vector<std::uint32_t> left, right;
  for (std::uint32_t i = 0; i < n; ++i) (i < n / 2 ? left : right).push_back(i);
  a.setDomain(NodeDomain::of(left));
  b.setDomain(NodeDomain::of(right));
  a.setInterfaceDelay(tau);
  b.setInterfaceDelay(tau);
  LooseRun run;
  for (int k = 1; k <= int(seconds * kHz); ++k) {
    const double t = k / kHz;
    for (Simulator* s : {&one, &a, &b}) run.guardTripped |= s->advanceTo(t).outcome == RunOutcome::UnstableDetected;
    if (run.guardTripped) break;
    // The exchange: each takes the other's owned x (v is not replicated in loose coupling).
    const std::vector<double> ax = a.state().x, bx = b.state().x;
    a.updateReplica(right, {}, bx, a.state().v);
    b.updateReplica(left, {}, ax, b.state().v);
    for (std::uint32_t i = 0; i < n; ++i) {
      const double x = i < n / 2 ? ax[i] : bx[i];
      if (!std::isfinite(x)) return {HUGE_VAL, HUGE_VAL, run.guardTripped};
      run.largest = std::max(run.largest, std::abs(x));
      run.fromOnePeer = std::max(run.fromOnePeer, std::abs(x - one.state().x[i]));
    }
    if (run.largest > 10) break;  // blown up: no need to go on
  }
  return run;
}

// In this process the two halves step in turn with no wall clock between them, and the delayed
// coupling alone does not blow up within the run (real peers, exchanging asynchronously over
// UDP, did: integration.peers bounds it); what is checked here is that the damping costs little
// against loose coupling's own error.
TEST(InterfaceDamping, CostsLittleAgainstLooseCouplingsOwnError) {
  const LooseRun plain = looseHalves(0, 4);
  const LooseRun damped = looseHalves(kDelayIntervals / kHz, 4);
  std::printf("loose halves at 30 Hz, 4 s: largest |x| %.4g / %.4g m, from the one-peer run %.4g m without interface damping, %.4g m with\n",
              plain.largest, damped.largest, plain.fromOnePeer, damped.fromOnePeer);
  EXPECT_FALSE(plain.guardTripped || damped.guardTripped);
  EXPECT_GT(plain.fromOnePeer, 0) << "the halves see each other late";
  // 1.53 here (0.053 m and 0.081 m), all three runs on rkf45 throughout: the stiffness switch's
  // cost model keeps BDF2 out of this case (its steps would be 0.5 to 4 times rkf45's). When
  // written, failed BDF2 trials ran in between and raised both errors (0.076 m and 0.098 m: 1.28).
  EXPECT_LT(damped.fromOnePeer, 1.6 * plain.fromOnePeer);
  EXPECT_LT(damped.fromOnePeer, 0.09);
  EXPECT_LT(damped.largest, 1.05 * plain.largest);
}

TEST(InterfaceDamping, DampsOnlyTheDomainNodesThatReadAGhost) {
  const geometry::GridField rest = geometry::spherePositions(kLevel);
  MembraneModel model(rest, {1.0, 1.0, 0.4, 0.0});
  const auto base = model.dampingDiagonal();
  model.setInterfaceDelay(0.05);
  EXPECT_TRUE(model.interfaceDamping().empty()) << "every node its own: no interface";
  EXPECT_EQ(model.dampingDiagonal(), base);
  std::vector<std::uint32_t> half;
  for (std::uint32_t i = 0; i < model.size() / 2; ++i) half.push_back(i);
  model.setDomain(NodeDomain::of(half));
  ASSERT_FALSE(model.interfaceDamping().empty());
  for (const auto& [i, rate] : model.interfaceDamping()) {
    EXPECT_TRUE(model.domain().contains(i));
    EXPECT_GT(rate, 0);
    EXPECT_NEAR(model.dampingDiagonal()[i] - base[i], rate * model.mass()[i], 1e-15);
  }
  EXPECT_LT(model.interfaceDamping().size(), half.size() / 4) << "the boundary, not the domain";
  model.setInterfaceDelay(0);
  EXPECT_EQ(model.dampingDiagonal(), base);
  EXPECT_THROW(model.setInterfaceDelay(-1), std::invalid_argument);
}

}  // namespace
}  // namespace membrane::physics
