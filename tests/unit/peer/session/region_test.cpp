// peer/session/region.hpp: a peer's tiles, ghost rings and integration domain; and the claims
// they exist for: with as many ghost rings as the method needs exchanged every step, peers that
// each integrate only their domain reproduce the one-peer run bit for bit (lockstep), one ring
// fewer is visibly wrong, and ghosts frozen between exchanges (loose) converge to the one-peer
// run at first order in the time between exchanges.
#include "membrane/session/region.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <map>
#include <memory>
#include <set>
#include <vector>

#include "membrane/geometry/sphere.hpp"
#include "membrane/physics/simulator.hpp"
#include "membrane/protocol/poke.hpp"
#include "membrane/protocol/scene.hpp"

#include "two_actor_fixture.hpp"

namespace membrane::session {
namespace {

using protocol::PeerId;
using protocol::TileId;

TEST(Region, EveryNodeIsOwnedByExactlyOnePeerAndGhostRingsAreAtTheirDistance) {
  const protocol::TetraGrid grid(5);
  const protocol::TileTree tree(grid);
  const auto plan = test_support::twoActorPlan(5);
  const Region a = regionOf(tree, plan, 1, 4), b = regionOf(tree, plan, 2, 4);
  EXPECT_EQ(a.owned.count() + b.owned.count(), grid.distinctNodeCount());
  for (std::size_t id = 0; id < grid.distinctNodeCount(); ++id) {
    EXPECT_NE(a.owned.contains(id), b.owned.contains(id)) << id;
  }
  EXPECT_EQ(a.tiles.size() + b.tiles.size(), plan.owners.size());
  // Ghosts are never owned, the domain is owned plus all rings but the last.
  for (const auto id : a.ghosts.ids()) EXPECT_FALSE(a.owned.contains(id));
  const auto rings = ghostRings(grid, a.owned, 4);
  ASSERT_EQ(rings.size(), 4u);
  EXPECT_EQ(a.domain.count(), a.owned.count() + rings[0].size() + rings[1].size() + rings[2].size());
  EXPECT_EQ(a.ghosts.count(), rings[0].size() + rings[1].size() + rings[2].size() + rings[3].size());
  // Ring k's nodes each have a neighbour in ring k - 1 (ring 0: the owned nodes), none in k - 2.
  std::vector<std::set<protocol::DistinctId>> byRing{std::set<protocol::DistinctId>()};
  for (const auto id : a.owned.ids()) byRing[0].insert(id);
  for (const auto& ring : rings) byRing.emplace_back(ring.begin(), ring.end());
  for (std::size_t k = 1; k < byRing.size(); ++k) {
    for (const auto id : byRing[k]) {
      const auto n = grid.neighbours(id);
      bool previous = false, older = false;
      for (int j = 0; j < n.count; ++j) {
        previous |= byRing[k - 1].count(n.ids[std::size_t(j)]) > 0;
        if (k >= 2) older |= byRing[k - 2].count(n.ids[std::size_t(j)]) > 0;
      }
      EXPECT_TRUE(previous) << "ring " << k << " node " << id;
      EXPECT_FALSE(older) << "ring " << k << " node " << id;
    }
  }
  // The ghosts lie in peer 2's tiles, which are the tiles touching them.
  for (const auto& tile : tilesTouching(tree, plan.tileDepth, a.ghosts)) {
    EXPECT_EQ(std::count(b.tiles.begin(), b.tiles.end(), tile), 1);
  }
}

TEST(Region, AViewerAndAPlanWithoutActorsOwnNothing) {
  const protocol::TetraGrid grid(4);
  const protocol::TileTree tree(grid);
  const auto plan = test_support::twoActorPlan(4);
  EXPECT_TRUE(regionOf(tree, plan, 9, 2).owned.empty());
  EXPECT_TRUE(regionOf(tree, plan, 9, 2).tiles.empty());
  protocol::PartitionPlan empty;
  empty.level = 4;
  empty.tileDepth = 1;
  EXPECT_TRUE(regionOf(tree, empty, 1, 1).domain.empty());
  EXPECT_THROW(regionOf(tree, test_support::twoActorPlan(5), 1, 1), std::invalid_argument);
  EXPECT_THROW(regionOf(tree, plan, 1, 0), std::invalid_argument);
}

// --- partitioned simulation, peers in one process ------------------------------------------

struct PeerRun {
  std::unique_ptr<physics::Simulator> reference;
  std::map<PeerId, std::unique_ptr<physics::Simulator>> peers;
  std::map<PeerId, Region> regions;
};

PeerRun makeRun(const std::string& method, int rings, double dt) {
  const geometry::GridField rest = geometry::spherePositions(5);
  physics::SimulationSettings settings;
  settings.method = method;
  settings.dt = dt;
  settings.stiffAuto = false;
  const physics::Material material{1.0, 1.0, 0.2, 0.0};
  const auto p = test_support::boundaryPokes(5);
  PeerRun run;
  run.reference = std::make_unique<physics::Simulator>(rest, material, settings, p);
  const protocol::TileTree tree(rest.grid());
  const auto plan = test_support::twoActorPlan(5);
  for (const PeerId peer : plan.actors) {
    run.regions[peer] = regionOf(tree, plan, peer, rings);
    auto sim = std::make_unique<physics::Simulator>(rest, material, settings, p);
    sim->setDomain(run.regions[peer].domain);
    run.peers[peer] = std::move(sim);
  }
  return run;
}

// Each peer's ghosts take the other peer's owned values (what the exchange delivers).
void exchange(PeerRun& run) {
  for (auto& [peer, sim] : run.peers) {
    const PeerId other = peer == 1 ? 2 : 1;
    const physics::State& theirs = run.peers[other]->state();
    const auto ghosts = run.regions[peer].ghosts.ids();
    sim->updateReplica(ghosts, ghosts, theirs.x, theirs.v);
  }
}

// The largest |x_peer - x_reference| over each peer's owned nodes (and v in m/s).
double ownedError(const PeerRun& run) {
  double worst = 0;
  for (const auto& [peer, sim] : run.peers) {
    for (const auto id : run.regions.at(peer).owned.ids()) {
      worst = std::max({worst, std::abs(sim->state().x[id] - run.reference->state().x[id]),
                        std::abs(sim->state().v[id] - run.reference->state().v[id])});
    }
  }
  return worst;
}

double largestDisplacement(const physics::Simulator& sim) {
  double largest = 0;
  for (const double x : sim.state().x) largest = std::max(largest, std::abs(x));
  return largest;
}

struct LockstepCase {
  const char* method;
  int rings;
};

class Lockstep : public ::testing::TestWithParam<LockstepCase> {};

TEST_P(Lockstep, PeersWithRingsAsWideAsTheStagesEqualOnePeerBitForBit) {
  const auto [method, rings] = GetParam();
  const double dt = 2e-3;
  PeerRun run = makeRun(method, rings, dt);
  for (int step = 1; step <= 60; ++step) {
    exchange(run);
    const double t = step * dt;
    ASSERT_EQ(run.reference->advanceTo(t).outcome, physics::RunOutcome::Completed);
    for (auto& [peer, sim] : run.peers) ASSERT_EQ(sim->advanceTo(t).outcome, physics::RunOutcome::Completed);
    ASSERT_EQ(ownedError(run), 0.0) << method << " step " << step;
  }
  // The pokes moved the boundary itself: each peer's result depended on the other's ghosts.
  for (const auto& [peer, sim] : run.peers) {
    double ghostMotion = 0;
    for (const auto id : run.regions[peer].ghosts.ids()) ghostMotion = std::max(ghostMotion, std::abs(sim->state().x[id]));
    EXPECT_GT(ghostMotion, 1e-3) << "peer " << peer;
  }
}

INSTANTIATE_TEST_SUITE_P(Methods, Lockstep,
                         ::testing::Values(LockstepCase{"rk4", protocol::lockstepGhostRings(protocol::IntegratorMethod::Rk4)}, LockstepCase{"symplectic_euler", protocol::lockstepGhostRings(protocol::IntegratorMethod::SymplecticEuler)}),
                         [](const auto& info) { return std::string(info.param.method); });

TEST(Lockstep, OneRingShortIsWrong) {
  const double dt = 2e-3;
  PeerRun run = makeRun("rk4", protocol::lockstepGhostRings(protocol::IntegratorMethod::Rk4) - 1, dt);
  for (int step = 1; step <= 40; ++step) {
    exchange(run);
    run.reference->advanceTo(step * dt);
    for (auto& [peer, sim] : run.peers) sim->advanceTo(step * dt);
  }
  EXPECT_GT(ownedError(run), 1e-12);
}

// Loose coupling, adaptive RKF45 on each peer with its own steps, ghosts exchanged every
// `interval` s of simulated time over 0.1 s: the largest error of x on the owned nodes against
// the one-peer run, relative to the largest displacement.
double looseError(double interval) {
  const geometry::GridField rest = geometry::spherePositions(5);
  physics::SimulationSettings settings;
  settings.method = "rkf45";
  settings.stiffAuto = false;
  const physics::Material material{1.0, 1.0, 0.2, 0.0};
  const auto p = test_support::boundaryPokes(5);
  physics::Simulator reference(rest, material, settings, p);
  const protocol::TileTree tree(rest.grid());
  const auto plan = test_support::twoActorPlan(5);
  PeerRun run;
  for (const PeerId peer : plan.actors) {
    run.regions[peer] = regionOf(tree, plan, peer, 1);
    run.peers[peer] = std::make_unique<physics::Simulator>(rest, material, settings, p);
    run.peers[peer]->setDomain(run.regions[peer].owned);
  }
  const int exchanges = int(std::lround(0.1 / interval));
  for (int k = 1; k <= exchanges; ++k) {
    exchange(run);
    reference.advanceTo(k * interval);
    for (auto& [peer, sim] : run.peers) sim->advanceTo(k * interval);
  }
  double error = 0;
  for (const auto& [peer, sim] : run.peers) {
    for (const auto id : run.regions.at(peer).owned.ids()) error = std::max(error, std::abs(sim->state().x[id] - reference.state().x[id]));
  }
  return error / largestDisplacement(reference);
}

TEST(Loose, GhostsOfTheLastExchangeConvergeToOnePeerAsExchangesQuicken) {
  // The pokes sit on the boundary, the hardest case for stale ghosts.
  const double slow = looseError(4e-3), fast = looseError(1e-3), faster = looseError(2.5e-4);
  EXPECT_GT(faster, 0.0);
  EXPECT_LT(fast, slow / 2) << slow << " " << fast;
  EXPECT_LT(faster, fast / 2) << fast << " " << faster;
  EXPECT_LT(faster, 0.05) << faster;
  std::printf("loose coupling, relative error of x at 4, 1, 0.25 ms between exchanges: %.3g %.3g %.3g\n", slow, fast, faster);
}

TEST(Domain, TheWholeDomainIsTheDefaultAndChangesNothing) {
  const geometry::GridField rest = geometry::spherePositions(4);
  physics::SimulationSettings settings;
  settings.method = "dopri5";
  const physics::Material material{1.0, 1.0, 0.2, 0.0};
  const std::vector<protocol::Poke> p{protocol::Poke{4, 10, {0.25, 0.25, 0.5}, 1.0, 0.2, 0.0, 0.1}};
  physics::Simulator plain(rest, material, settings, p), whole(rest, material, settings, p);
  whole.setDomain(physics::NodeDomain::all(whole.size()));
  plain.advanceTo(0.2);
  whole.advanceTo(0.2);
  EXPECT_EQ(plain.state().x, whole.state().x);
  EXPECT_EQ(plain.stats().acceptedSteps, whole.stats().acceptedSteps);
}

}  // namespace
}  // namespace membrane::session
