// peer/session/network_session.hpp: two actors and a viewer, each a NetworkSession with its own
// UDP socket on 127.0.0.1, the actors in their own threads. Lockstep equals the one-peer run bit
// for bit at the end, with and without 10% loss each way (retransmission); loose, the actors
// taking turns in one thread, stays close to it and stable under loss; the viewer integrates
// nothing and holds the surface within half a quantum.
#include "membrane/session/network_session.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdio>
#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <thread>
#include <vector>

#include "membrane/geometry/sphere.hpp"

#include "two_actor_fixture.hpp"

namespace membrane::session {
namespace {

using protocol::PeerId;

constexpr int kLevel = 5;

protocol::SessionKey sessionKey() { return *protocol::SessionKey::fromHex(std::string(64, 'c')); }

protocol::Scene scene(protocol::Coupling coupling, const char* method) {
  nlohmann::json j = {{"name", "network test"},
                      {"geometry", {{"source", "sphere"}, {"level", kLevel}}},
                      {"levels", {{"physics", kLevel}}},
                      {"material", {{"damping", 0.2}}},
                      {"integrator", {{"method", method}, {"stiff", "off"}}},
                      {"peers", {{"expected", 3}, {"roles", {"actor", "actor", "viewer"}}}},
                      {"network", {{"coupling", protocol::toString(coupling)}, {"replication_hz", 200}, {"bits", 20}}}};
  if (std::string(method) == "rk4") j["integrator"]["dt"] = 2e-3;
  protocol::Scene s = protocol::parseScene(j);
  s.pokes = test_support::boundaryPokes(kLevel);
  return s;
}

struct Cluster {
  geometry::GridField rest = geometry::spherePositions(kLevel);
  std::map<PeerId, std::unique_ptr<net::UdpSocket>> sockets;
  std::map<PeerId, std::unique_ptr<NetworkSession>> peers;

  Cluster(const protocol::Scene& s, std::optional<net::FaultConfig> faults = std::nullopt,
          int stepsPerExchange = protocol::kLockstepStepsPerExchange) {
    std::map<PeerId, net::UdpEndpoint> endpoints;
    for (const PeerId id : {PeerId(1), PeerId(2), PeerId(3)}) {
      sockets[id] = std::make_unique<net::UdpSocket>("127.0.0.1:0");
      endpoints[id] = sockets[id]->localEndpoint();
    }
    for (const PeerId id : {PeerId(1), PeerId(2), PeerId(3)}) {
      Membership m;
      m.session = 42;
      m.self = id;
      m.role = id == 3 ? protocol::PeerRole::Viewer : protocol::PeerRole::Actor;
      m.peers = endpoints;
      m.peers.erase(id);
      m.plan = test_support::twoActorPlan(kLevel);
      NetworkSession::Options options;
      options.lockstepStepsPerExchange = stepsPerExchange;
      if (faults && id != 3) {
        faults->seed = id;
        options.faults = faults;
      }
      peers[id] = std::make_unique<NetworkSession>(s, rest, sessionKey(), m, *sockets[id], options);
    }
  }

  // Loose peers do not wait for each other: one thread can take turns with them, every actor
  // advancing `chunk` s of simulated time in turn, which keeps the run independent of the
  // machine's load (the peer command paces by the wall clock instead).
  void runAlternating(double end, double chunk) {
    for (double t = chunk; t <= end + 1e-12; t += chunk) {
      for (const PeerId id : {PeerId(1), PeerId(2)}) peers[id]->advanceTo(t);
      sockets[1]->wait(std::chrono::milliseconds(1));
      peers[3]->receive();
    }
    for (const PeerId id : {PeerId(1), PeerId(2)}) {
      if (peers[id]->faults()) peers[id]->faults()->setEnabled(false);
      peers[id]->flush();
    }
  }

  // Each actor in its own thread: drive(id), then flush and keep answering (acks,
  // retransmissions) until the other actor is done too; meanwhile() runs in this thread until
  // both are. Each actor's error, "" for none.
  std::vector<std::string> inThreads(const std::function<void(PeerId)>& drive, const std::function<void()>& meanwhile) {
    std::atomic<int> running{2};
    std::vector<std::thread> threads;
    std::vector<std::string> errors(2);
    for (const PeerId id : {PeerId(1), PeerId(2)}) {
      threads.emplace_back([&, id] {
        try {
          drive(id);
          peers[id]->flush();
          const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
          --running;
          while (running > 0 && std::chrono::steady_clock::now() < until) {
            peers[id]->receive();
            peers[id]->flush();
            sockets[id]->wait(std::chrono::milliseconds(5));
          }
        } catch (const std::exception& e) {
          errors[id - 1] = e.what();
          --running;
        }
      });
    }
    while (running > 0) meanwhile();
    for (auto& t : threads) t.join();
    return errors;
  }

  // Lockstep, one step a call: each actor advances to targets[k - 1] for k = 1, 2, ..., with
  // before(id, k) ahead of each call and after(id, k) behind it, in its own thread (inThreads).
  std::vector<std::string> stepEach(const std::vector<double>& targets, const std::function<void(PeerId, int)>& before,
                                    const std::function<void(PeerId, int)>& after) {
    return inThreads(
        [&](PeerId id) {
          for (int k = 1; k <= int(targets.size()); ++k) {
            before(id, k);
            const std::uint64_t step = peers[id]->step();
            peers[id]->advanceTo(targets[std::size_t(k - 1)]);
            if (peers[id]->step() != step + 1) throw std::runtime_error("one step a call expected");
            after(id, k);
          }
        },
        [] { std::this_thread::sleep_for(std::chrono::milliseconds(2)); });
  }

  // The actors advance to `end` in calls of `chunk` s of simulated time, each in its own thread
  // (lockstep peers wait for each other); the viewer receives meanwhile. Then everyone flushes and the viewer catches up.
  // paced: each actor advances to the wall clock's time since the start instead (as the peer
  // command does; a delayed path only means something in wall time).
  void run(double end, double chunk, bool paced = false) {
    const auto start = std::chrono::steady_clock::now();
    const auto errors = inThreads(
        [&](PeerId id) {
          if (paced) {
            while (peers[id]->time() < end) {
              const double now = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
              peers[id]->advanceTo(std::min(end, now));
              sockets[id]->wait(std::chrono::milliseconds(1));
            }
          } else {
            for (double t = chunk; t <= end + 1e-12; t += chunk) peers[id]->advanceTo(t);
          }
        },
        [&] {
          peers[3]->receive();
          sockets[3]->wait(std::chrono::milliseconds(2));
        });
    ASSERT_EQ(errors[0], "");
    ASSERT_EQ(errors[1], "");
    // The loss stops and the last flush reaches the viewer: replicas agree again at once.
    for (const PeerId id : {PeerId(1), PeerId(2)}) {
      if (peers[id]->faults()) peers[id]->faults()->setEnabled(false);
      peers[id]->flush();
    }
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(300);
    while (std::chrono::steady_clock::now() < until) {
      peers[3]->receive();
      sockets[3]->wait(std::chrono::milliseconds(5));
    }
  }
};

// Lockstep's step ends, as the one-peer reference takes them: the targets of `steps` calls of
// advanceTo that take one step each.
std::vector<double> lockstepTargets(const protocol::Scene& s, const geometry::GridField& rest, int steps) {
  physics::Simulator sim(rest, material(s.material), simulationSettings(s.integrator), s.pokes);
  const double dt = sim.nextStep();
  std::vector<double> targets;
  for (int k = 0; k < steps; ++k) {
    sim.advanceTo(lockstepTarget(sim, dt));
    targets.push_back(sim.state().t);
  }
  return targets;
}

physics::State reference(const protocol::Scene& s, double end, double chunk, bool stepwise) {
  physics::Simulator sim(geometry::spherePositions(kLevel), material(s.material), simulationSettings(s.integrator), s.pokes);
  if (stepwise) {  // lockstep's sequence of advanceTo calls: one step each
    const double dt = sim.nextStep();
    while (lockstepTarget(sim, dt) <= end * (1 + 1e-12)) sim.advanceTo(lockstepTarget(sim, dt));
  } else {
    for (double t = chunk; t <= end + 1e-12; t += chunk) sim.advanceTo(t);
  }
  return sim.state();
}

// The largest |x| difference over each actor's owned nodes against the reference.
double ownedError(Cluster& c, const physics::State& ref) {
  double worst = 0;
  for (const PeerId id : {PeerId(1), PeerId(2)}) {
    const auto& state = c.peers[id]->replica();
    for (const auto node : c.peers[id]->region().owned.ids()) {
      worst = std::max({worst, std::abs(state.x[node] - ref.x[node]), std::abs(state.v[node] - ref.v[node])});
    }
  }
  return worst;
}

double largest(const std::vector<double>& values) {
  double m = 0;
  for (const double v : values) m = std::max(m, std::abs(v));
  return m;
}

struct LockstepCase {
  const char* method;
  double loss;
  int stepsPerExchange = protocol::kLockstepStepsPerExchange;
};

class Lockstep : public ::testing::TestWithParam<LockstepCase> {};

TEST_P(Lockstep, OverUdpEqualsOnePeerBitForBit) {
  const auto [method, loss, stepsPerExchange] = GetParam();
  const protocol::Scene s = scene(protocol::Coupling::Lockstep, method);
  std::optional<net::FaultConfig> faults;
  if (loss > 0) {
    faults.emplace();
    faults->loss = loss;
  }
  Cluster c(s, faults, stepsPerExchange);
  c.run(0.06, 0.01);
  const physics::State ref = reference(s, 0.06, 0.01, true);
  EXPECT_EQ(c.peers[1]->time(), ref.t);
  EXPECT_EQ(c.peers[2]->time(), ref.t);
  EXPECT_EQ(ownedError(c, ref), 0.0);
  EXPECT_GT(largest(ref.x), 1e-3);
  if (loss > 0) {
    EXPECT_GT(c.peers[1]->faults()->counters().dropped, 0u);
    EXPECT_GT(c.peers[1]->exchange().counters().retransmissions + c.peers[2]->exchange().counters().retransmissions, 0u);
  }
  // The viewer integrated nothing and holds every node within half a quantum of its owner.
  EXPECT_EQ(c.peers[3]->simulator(), nullptr);
  const double halfQuantum = 0.5 * c.peers[3]->exchange().quantum();
  double viewerError = 0;
  for (std::size_t i = 0; i < ref.x.size(); ++i) viewerError = std::max(viewerError, std::abs(c.peers[3]->replica().x[i] - ref.x[i]));
  const auto& vc = c.peers[3]->exchange().counters();
  EXPECT_LE(viewerError, halfQuantum * (1 + 1e-9))
      << "viewer error " << viewerError << "; viewer: " << vc.tilesApplied << " applied, " << vc.stale << " stale, "
      << vc.missingBase << " missing bases, " << vc.droppedTotal() << " dropped, " << vc.replays << " replays, " << vc.deferred
      << " deferred";
}

INSTANTIATE_TEST_SUITE_P(MethodsAndLoss, Lockstep,
                         // Ghosts every step, every 2 (the default), and every 3 (rk4: 9 rings, past one tile).
                         ::testing::Values(LockstepCase{"rk4", 0}, LockstepCase{"symplectic_euler", 0}, LockstepCase{"rk4", 0.1},
                                           LockstepCase{"symplectic_euler", 0.1}, LockstepCase{"rk4", 0, 1},
                                           LockstepCase{"symplectic_euler", 0, 1}, LockstepCase{"rk4", 0, 3},
                                           LockstepCase{"rk4", 0.1, 3}),
                         [](const auto& info) {
                           return std::string(info.param.method) + (info.param.loss > 0 ? "_lossy" : "") + "_every_" +
                                  std::to_string(info.param.stepsPerExchange);
                         });

TEST(NetworkSession, LooseStaysCloseToOnePeerAndStableUnderLoss) {
  for (const double loss : {0.0, 0.1}) {
    const protocol::Scene s = scene(protocol::Coupling::Loose, "rkf45");
    std::optional<net::FaultConfig> faults;
    if (loss > 0) {
      faults.emplace();
      faults->loss = loss;
    }
    Cluster c(s, faults);
    c.runAlternating(0.2, 0.005);  // 200 Hz replication: an exchange every 5 ms of simulated time
    const physics::State ref = reference(s, 0.2, 0.2, false);
    double error = 0;
    for (const PeerId id : {PeerId(1), PeerId(2)}) {
      for (const auto node : c.peers[id]->region().owned.ids()) {
        error = std::max(error, std::abs(c.peers[id]->replica().x[node] - ref.x[node]));
      }
    }
    const double scale = largest(ref.x);
    EXPECT_GT(error, 0.0);
    EXPECT_LT(error, 0.25 * scale) << "loss " << loss << ": error " << error << " against a largest displacement of " << scale;
    std::printf("loose, loss %.0f%%: relative error of x against one peer %.3g\n", 100 * loss, error / scale);
  }
}

// Loss for 0.3 s, then none: every replica (the viewer's, and each actor's of the other's tiles)
// agrees with the owners' states within half a quantum again within 0.5 s. The actors take
// turns at 32 Hz ticks (exact in binary), each check right after a tick, when every replica
// should hold that tick's states.
TEST(NetworkSession, ReplicasAgreeAgainWithinHalfASecondAfterLossStops) {
  protocol::Scene s = scene(protocol::Coupling::Loose, "rkf45");
  s.network.replicationHz = 32;
  net::FaultConfig faults;
  faults.loss = 0.1;
  Cluster c(s, faults);
  const double period = 1.0 / 32, lossEnds = 0.3;
  const double halfQuantum = 0.5 * c.peers[1]->exchange().quantum() * (1 + 1e-9);
  const auto disagreement = [&] {
    double worst = 0;
    for (const PeerId owner : {PeerId(1), PeerId(2)}) {
      const auto& truth = c.peers[owner]->replica().x;
      for (const PeerId holder : {PeerId(1), PeerId(2), PeerId(3)}) {
        if (holder == owner) continue;
        const auto& held = c.peers[holder]->replica().x;
        for (const auto node : c.peers[owner]->region().owned.ids()) worst = std::max(worst, std::abs(held[node] - truth[node]));
      }
    }
    return worst;
  };
  bool disagreedUnderLoss = false;
  std::optional<double> agreedAt;
  for (int k = 1; k <= 32; ++k) {  // 1 s
    const double t = k * period;
    if (t > lossEnds) {
      for (const PeerId id : {PeerId(1), PeerId(2)}) c.peers[id]->faults()->setEnabled(false);
    }
    for (const PeerId id : {PeerId(1), PeerId(2)}) c.peers[id]->advanceTo(t);
    c.sockets[1]->wait(std::chrono::milliseconds(1));
    for (const PeerId id : {PeerId(1), PeerId(2), PeerId(3)}) c.peers[id]->receive();  // what each tick sent
    const double worst = disagreement();
    if (t <= lossEnds && worst > halfQuantum) disagreedUnderLoss = true;
    if (t > lossEnds && !agreedAt && worst <= halfQuantum) agreedAt = t;
    if (agreedAt) {
      ASSERT_LE(worst, halfQuantum) << "replicas drifted apart again at t = " << t;
    }
  }
  EXPECT_TRUE(disagreedUnderLoss) << "10% loss should leave some replica behind at some tick";
  ASSERT_TRUE(agreedAt) << "replicas never agreed again after the loss stopped";
  EXPECT_LE(*agreedAt - lossEnds, 0.5);
  std::printf("replicas agree within half a quantum %.3f s after 10%% loss stops (replication at 32 Hz)\n", *agreedAt - lossEnds);
}

// A dead actor (as after SIGKILL: it simply stops) at t = 0.1 s: the survivor hears of it (a
// peer list without it, a plan giving it every tile), resumes the dead actor's tiles from its
// replica at once and goes on; the viewer follows. The cost, measured: the replica's age (the
// simulated time lost) and the state error against the one-peer run at 0.2 s. Replication
// carries x only: the survivor takes v from the replica's last two states (restarting the
// tiles at rest instead left 0.59 of the largest displacement as error; with the estimate 0.06).
TEST(NetworkSession, ADeadActorsTilesResumeFromTheSurvivorsReplica) {
  const protocol::Scene s = scene(protocol::Coupling::Loose, "rkf45");
  Cluster c(s);
  const double chunk = 0.005, death = 0.1, end = 0.2;
  for (int k = 1; k * chunk <= death + 1e-12; ++k) {
    for (const PeerId id : {PeerId(1), PeerId(2)}) c.peers[id]->advanceTo(k * chunk);
    c.sockets[1]->wait(std::chrono::milliseconds(1));
    c.peers[3]->receive();
  }
  protocol::PartitionPlan survivor = test_support::twoActorPlan(kLevel);
  const std::size_t lost = std::size_t(std::count(survivor.owners.begin(), survivor.owners.end(), 2u));
  survivor.version = 2;
  survivor.actors = {1};
  std::fill(survivor.owners.begin(), survivor.owners.end(), 1u);
  for (const PeerId id : {PeerId(1), PeerId(3)}) {
    const PeerId other = id == 1 ? 3 : 1;
    c.peers[id]->setPeers({{other, c.sockets[other]->localEndpoint()}});
    c.peers[id]->setPlan(survivor);
  }
  for (int k = 1; death + k * chunk <= end + 1e-12; ++k) {
    c.peers[1]->advanceTo(death + k * chunk);
    c.sockets[3]->wait(std::chrono::milliseconds(1));
    c.peers[3]->receive();
  }
  c.peers[1]->flush();
  c.sockets[3]->wait(std::chrono::milliseconds(20));
  c.peers[3]->receive();

  const NetworkStats& stats = c.peers[1]->stats();
  EXPECT_EQ(stats.takeovers, lost);
  EXPECT_EQ(stats.handoffsIn, 0u);
  EXPECT_LE(stats.takeoverAgeSeconds, 2 * chunk + 1e-12) << "the replica was at most a tick or two old at 200 Hz";
  const physics::State ref = reference(s, end, end, false);
  double error = 0, viewerError = 0;
  for (std::size_t i = 0; i < ref.x.size(); ++i) {
    ASSERT_TRUE(std::isfinite(c.peers[1]->replica().x[i]));
    error = std::max(error, std::abs(c.peers[1]->replica().x[i] - ref.x[i]));
    viewerError = std::max(viewerError, std::abs(c.peers[3]->replica().x[i] - c.peers[1]->replica().x[i]));
  }
  const double scale = largest(ref.x);
  EXPECT_LT(error, 0.15 * scale) << "the resumed tiles lost their momentum";
  EXPECT_LE(viewerError, 0.5 * c.peers[1]->exchange().quantum() * (1 + 1e-9));
  std::printf("a dead actor at t = %.2f s: %zu tiles resumed from a replica %.4f s old; error against one peer at %.2f s: "
              "%.3g m (%.3g of the largest displacement)\n",
              death, lost, stats.takeoverAgeSeconds, end, error, error / scale);
}

// A continental path: 50 ms delay and 20 ms jitter each way between the actors, paced by the
// wall clock. Loose coupling stays stable (no guard fires, every value finite and of the
// motion's size); its error is the bench's to report (membrane-bench network, coupling lines).
TEST(NetworkSession, LooseStaysStableOverADelayedPath) {
  const protocol::Scene s = scene(protocol::Coupling::Loose, "rkf45");
  net::FaultConfig path;
  path.delay = std::chrono::milliseconds(50);
  path.jitter = std::chrono::milliseconds(20);
  Cluster c(s, path);
  c.run(0.4, 0.005, /*paced=*/true);
  const physics::State ref = reference(s, 0.4, 0.4, false);
  double error = 0, biggest = 0;
  for (const PeerId id : {PeerId(1), PeerId(2)}) {
    for (const auto node : c.peers[id]->region().owned.ids()) {
      const double x = c.peers[id]->replica().x[node];
      ASSERT_TRUE(std::isfinite(x));
      biggest = std::max(biggest, std::abs(x));
      error = std::max(error, std::abs(x - ref.x[node]));
    }
    EXPECT_GT(c.peers[id]->faults()->counters().delayed, 0u);
  }
  const double scale = largest(ref.x);
  // Stale ghosts put the error at 0.6 to 0.8 of the largest displacement (the bench's figure);
  // an instability grows without bound, and the guard would have stopped the run first.
  EXPECT_LT(biggest, 4 * scale) << "a delayed path must not pump energy into the surface";
  std::printf("loose over 50 ms delay and 20 ms jitter each way: relative error of x against one peer %.3g\n", error / scale);
}

// Sleeping: one actor owning everything and a viewer, a poke on one side of the sphere. Far
// tiles sleep from the start, the poke's tiles wake before it pushes, the wave wakes more; the
// cost is measured against the run with sleeping off.
struct SleepRun {
  double meanAwake = 0, error = 0, largest = 0;
  std::uint64_t woke = 0;
};

SleepRun runSleeping(double threshold) {
  protocol::Scene s = scene(protocol::Coupling::Loose, "rkf45");
  s.network.sleepThreshold = threshold;
  s.network.replicationHz = 100;
  s.pokes = {protocol::Poke{kLevel, 100, {0.25, 0.25, 0.5}, 2.0, 0.2, 0.05, 0.1}};
  const geometry::GridField rest = geometry::spherePositions(kLevel);
  net::UdpSocket socket("127.0.0.1:0"), viewerSocket("127.0.0.1:0");
  protocol::PartitionPlan plan = test_support::twoActorPlan(kLevel);
  plan.actors = {1};
  std::fill(plan.owners.begin(), plan.owners.end(), 1u);
  Membership m{42, 1, protocol::PeerRole::Actor, {{3, viewerSocket.localEndpoint()}}, plan};
  NetworkSession actor(s, rest, sessionKey(), m, socket, {});
  Membership v{42, 3, protocol::PeerRole::Viewer, {{1, socket.localEndpoint()}}, plan};
  NetworkSession viewer(s, rest, sessionKey(), v, viewerSocket, {});
  for (int k = 1; k <= 40; ++k) {
    actor.advanceTo(k * 0.01);
    viewerSocket.wait(std::chrono::milliseconds(1));
    viewer.receive();
  }
  const physics::State ref = reference(s, 0.4, 0.01, false);
  SleepRun run;
  run.meanAwake = actor.stats().meanAwakeFraction();
  run.woke = actor.stats().tilesWoke;
  for (std::size_t i = 0; i < ref.x.size(); ++i) run.error = std::max(run.error, std::abs(actor.replica().x[i] - ref.x[i]));
  run.largest = largest(ref.x);
  return run;
}

TEST(NetworkSession, TilesAtRestSleepAndWakeWhenDisturbed) {
  const SleepRun off = runSleeping(0), on = runSleeping(1e-5);
  EXPECT_EQ(off.meanAwake, 1.0);
  EXPECT_LT(off.error, 1e-9 * off.largest + 1e-12) << "without sleeping the actor is the one-peer run";
  EXPECT_LT(on.meanAwake, 0.8) << "far tiles should sleep";
  EXPECT_GT(on.meanAwake, 0.0);
  EXPECT_GT(on.woke, 0u) << "the poke and its wave wake tiles";
  EXPECT_LT(on.error, 0.05 * on.largest) << "sleeping at 1e-5 m cost " << on.error << " m";
  std::printf("sleeping at 1e-5 m: %.0f%% of tiles awake on average, largest error %.3g m (%.3g of the largest displacement)\n",
              100 * on.meanAwake, on.error, on.error / on.largest);
}

// Re-planning with loose coupling: actor 1 owns everything, then the plan splits the tiles;
// actor 1 hears of it first, actor 2 some steps later. At every step no tile is integrated by
// both; one integrated by neither is in transit to its new owner, and the new owner starts it
// from the old owner's exact x and v.
TEST(NetworkSession, HandoffsMoveTheExactStateAndNoTileIsEverIntegratedTwice) {
  protocol::Scene s = scene(protocol::Coupling::Loose, "rkf45");
  const geometry::GridField rest = geometry::spherePositions(kLevel);
  net::UdpSocket socket1("127.0.0.1:0"), socket2("127.0.0.1:0");
  protocol::PartitionPlan before = test_support::twoActorPlan(kLevel);
  std::fill(before.owners.begin(), before.owners.end(), 1u);
  protocol::PartitionPlan after = test_support::twoActorPlan(kLevel);
  after.version = 2;
  NetworkSession a1(s, rest, sessionKey(), {42, 1, protocol::PeerRole::Actor, {{2, socket2.localEndpoint()}}, before}, socket1, {});
  NetworkSession a2(s, rest, sessionKey(), {42, 2, protocol::PeerRole::Actor, {{1, socket1.localEndpoint()}}, before}, socket2, {});
  const protocol::TileTree tree(rest.grid());
  const auto tiles = tree.tilesAtDepth(after.tileDepth);
  std::vector<protocol::TileId> moved;
  for (std::size_t i = 0; i < tiles.size(); ++i) {
    if (after.owners[i] == 2) moved.push_back(tiles[i]);
  }
  physics::State handedOver;
  bool a2HasPlan = false;
  for (int k = 1; k <= 60; ++k) {
    if (k == 20) {
      a1.setPlan(after);
      handedOver = a1.replica();
    }
    if (k == 23) {
      a2.setPlan(after);
      a2HasPlan = true;
      // Until the hand-offs are in, the gained tiles wait; then they hold actor 1's exact state.
      const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(2);
      while (a2.awaitingHandoffs() > 0 && std::chrono::steady_clock::now() < until) {
        a1.advanceTo(a1.time());  // actor 1 lives on meanwhile: its retransmissions bring the deferred hand-offs
        socket2.wait(std::chrono::milliseconds(2));
        a2.receive();
      }
      EXPECT_EQ(a2.stats().handoffTimeouts, 0u);
      ASSERT_EQ(a2.awaitingHandoffs(), 0u);
      for (const auto& tile : moved) {
        for (const auto id : tree.ownedNodes(tile)) {
          ASSERT_EQ(a2.replica().x[id], handedOver.x[id]) << "tile " << tile.code();
          ASSERT_EQ(a2.replica().v[id], handedOver.v[id]) << "tile " << tile.code();
        }
      }
    }
    a1.advanceTo(k * 0.005);
    a2.advanceTo(k * 0.005);
    socket1.wait(std::chrono::milliseconds(1));
    for (const auto& tile : tiles) {
      const int integrating = int(a1.integrates(tile)) + int(a2.integrates(tile));
      ASSERT_LE(integrating, 1) << "tile " << tile.code() << " integrated twice at step " << k;
      if (integrating == 0) {  // in transit: handed to actor 2, which has not the plan or the hand-off yet
        ASSERT_EQ(after.owners[tile.code() - tiles.front().code()], 2u) << "tile " << tile.code() << " lost at step " << k;
        ASSERT_TRUE(!a2HasPlan || a2.awaitingHandoffs() > 0) << "tile " << tile.code() << " lost at step " << k;
      }
    }
  }
  EXPECT_EQ(a1.stats().handoffsOut, moved.size());
  EXPECT_EQ(a2.stats().handoffsIn, moved.size());
  EXPECT_EQ(a2.stats().handoffTimeouts, 0u);
  EXPECT_GT(largest(a2.replica().x), 1e-3);
}

// Lockstep re-planning, each actor stepping in its own thread and hearing of each new plan at a
// step of its own (actor 1 first, actor 2 a few steps later, then the other way round): the
// actors switch at one agreed step, the moved tiles travel as hand-offs of their exact state, at
// every step each tile is integrated by exactly one actor, and the run ends bit for bit equal to
// the one-peer run. With 10% loss each way too (re-plans, hand-offs and ghosts retransmitted).
class LockstepReplan : public ::testing::TestWithParam<double> {};

TEST_P(LockstepReplan, SwitchesAtOneAgreedStepWithExactHandoffs) {
  const double loss = GetParam();
  const protocol::Scene s = scene(protocol::Coupling::Lockstep, "rk4");
  std::optional<net::FaultConfig> faults;
  if (loss > 0) {
    faults.emplace();
    faults->loss = loss;
  }
  Cluster c(s, faults);
  const protocol::TileTree tree(c.rest.grid());
  const auto tiles = tree.tilesAtDepth(test_support::twoActorPlan(kLevel).tileDepth);
  std::vector<protocol::PartitionPlan> plans(3, test_support::twoActorPlan(kLevel));
  for (std::size_t i = 0; i < tiles.size(); ++i) {
    if (i % 4 == 1) plans[1].owners[i] = plans[1].owners[i] == 1 ? 2 : 1;  // a quarter changes hands
    plans[2].owners[i] = i % 3 == 0 ? 2 : 1;                               // most of them
  }
  plans[1].version = 2;
  plans[2].version = 3;
  // The steps (1-based calls) at which each actor hears of plan 2 and plan 3, unless it hears of
  // it earlier while it waits (its wait hook: the coordinator told both, the other took it first).
  const std::map<PeerId, std::array<int, 2>> hears{{1, {10, 41}}, {2, {17, 33}}};
  std::array<std::atomic<bool>, 2> published{};
  std::map<PeerId, std::array<bool, 2>> taken{{1, {false, false}}, {2, {false, false}}};
  for (const PeerId id : {PeerId(1), PeerId(2)}) {
    c.peers[id]->setWaitHook([&, id] {
      for (std::size_t p = 0; p < 2; ++p) {
        if (published[p] && !taken[id][p]) {
          taken[id][p] = true;
          c.peers[id]->setPlan(plans[p + 1]);
        }
      }
    });
  }
  const int steps = 60;
  const std::vector<double> targets = lockstepTargets(s, c.rest, steps);
  // owned[id][k]: the tiles actor id integrated in step k (its region when the step was taken).
  // (Each map holds both keys before the threads start: each thread touches its own entry only.)
  std::map<PeerId, std::vector<std::vector<std::uint32_t>>> owned{{1, {}}, {2, {}}};
  std::map<PeerId, std::vector<std::uint64_t>> versions{{1, {}}, {2, {}}};
  const auto errors = c.stepEach(
      targets,
      [&](PeerId id, int k) {
        for (std::size_t p = 0; p < 2; ++p) {
          if (k == hears.at(id)[p] && !taken[id][p]) {
            taken[id][p] = true;
            published[p] = true;
            c.peers[id]->setPlan(plans[p + 1]);
          }
        }
      },
      [&](PeerId id, int) {
        std::vector<std::uint32_t> mine;
        for (const auto& tile : c.peers[id]->region().tiles) mine.push_back(tile.code());
        owned[id].push_back(std::move(mine));
        versions[id].push_back(c.peers[id]->plan().version);
      });
  ASSERT_EQ(errors[0], "");
  ASSERT_EQ(errors[1], "");
  ASSERT_EQ(owned[1].size(), std::size_t(steps));
  ASSERT_EQ(owned[2].size(), std::size_t(steps));
  std::set<std::uint64_t> switched;
  for (int k = 0; k < steps; ++k) {
    ASSERT_EQ(versions[1][std::size_t(k)], versions[2][std::size_t(k)]) << "the actors took step " << k << " under different plans";
    std::vector<int> count(tiles.size(), 0);
    for (const PeerId id : {PeerId(1), PeerId(2)}) {
      for (const auto code : owned[id][std::size_t(k)]) ++count[code - tiles.front().code()];
    }
    for (std::size_t i = 0; i < tiles.size(); ++i) ASSERT_EQ(count[i], 1) << "tile " << tiles[i].code() << " at step " << k;
    if (k > 0 && versions[1][std::size_t(k)] != versions[1][std::size_t(k - 1)]) switched.insert(std::uint64_t(k));
  }
  EXPECT_EQ(switched.size(), 2u) << "plans 2 and 3 each took effect once";
  EXPECT_EQ(versions[1].back(), 3u);
  for (const auto at : switched) EXPECT_EQ(at % std::uint64_t(protocol::kLockstepStepsPerExchange), 0u) << "a switch between exchanges";
  std::size_t moved = 0;
  for (std::size_t i = 0; i < tiles.size(); ++i) moved += (plans[0].owners[i] != plans[1].owners[i]) + (plans[1].owners[i] != plans[2].owners[i]);
  EXPECT_EQ(c.peers[1]->stats().handoffsOut + c.peers[2]->stats().handoffsOut, moved);
  EXPECT_EQ(c.peers[1]->stats().handoffsIn + c.peers[2]->stats().handoffsIn, moved);
  EXPECT_EQ(c.peers[1]->stats().takeovers + c.peers[2]->stats().takeovers, 0u);
  const physics::State ref = reference(s, targets.back(), 0, true);
  EXPECT_EQ(c.peers[1]->time(), ref.t);
  EXPECT_EQ(ownedError(c, ref), 0.0);
  EXPECT_GT(largest(ref.x), 1e-3);
  std::printf("lockstep re-plans at steps %llu and %llu (heard at 10 and 33 first), %zu tiles handed over, loss %.0f%%: bit for bit\n",
              static_cast<unsigned long long>(*switched.begin()), static_cast<unsigned long long>(*switched.rbegin()), moved, 100 * loss);
}

INSTANTIATE_TEST_SUITE_P(Loss, LockstepReplan, ::testing::Values(0.0, 0.1),
                         [](const auto& info) { return info.param > 0 ? std::string("TenPercentLoss") : std::string("NoLoss"); });

// Pokes in lockstep (from REST or another actor: onsets already past): actor 1 hears of the
// first at its 12th step, actor 2 later (at its 19th, or while it waits); only actor 2 hears of
// the second, at its 30th, and actor 1 learns of it from actor 2's proposal. Both start each
// poke at one agreed step, from that step's time, and the run ends bit for bit equal to one peer
// that adds the same pokes at those steps.
TEST(NetworkSession, LockstepPokesStartAtOneAgreedStep) {
  const protocol::Scene s = scene(protocol::Coupling::Lockstep, "rk4");
  Cluster c(s);
  const auto late = test_support::boundaryPokes(kLevel);
  std::array<protocol::Poke, 2> pokes{late[0], late[1]};
  for (auto& p : pokes) {
    p.onsetSeconds = 0;  // past by the time anyone hears of it
    p.durationSeconds = 0.03;
  }
  pokes[1].forceNewtons = 1.5;
  const int steps = 60;
  const std::vector<double> targets = lockstepTargets(s, c.rest, steps);
  std::atomic<bool> published{false};
  std::map<PeerId, bool> heard{{1, false}, {2, false}};
  c.peers[2]->setWaitHook([&] {
    if (published && !heard[2]) {
      heard[2] = true;
      c.peers[2]->addPoke(pokes[0]);
    }
  });
  // (Each map holds both keys before the threads start: each thread touches its own entry only.)
  std::map<PeerId, std::vector<std::uint64_t>> started{{1, {}}, {2, {}}};  // the steps at which a poke started
  std::map<PeerId, std::pair<std::size_t, std::uint64_t>> before{{1, {}}, {2, {}}};  // pending pokes and the step, before a call
  const auto errors = c.stepEach(
      targets,
      [&](PeerId id, int k) {
        if (id == 1 && k == 12) {
          heard[1] = true;
          published = true;
          c.peers[1]->addPoke(pokes[0]);
        }
        if (id == 2 && k == 19 && !heard[2]) {
          heard[2] = true;
          c.peers[2]->addPoke(pokes[0]);
        }
        if (id == 2 && k == 30) c.peers[2]->addPoke(pokes[1]);
        before[id] = {c.peers[id]->pendingPokes(), c.peers[id]->step()};
      },
      [&](PeerId id, int) {
        for (std::size_t n = c.peers[id]->pendingPokes(); n < before[id].first; ++n) started[id].push_back(before[id].second);
      });
  ASSERT_EQ(errors[0], "");
  ASSERT_EQ(errors[1], "");
  ASSERT_EQ(started[1].size(), 2u);
  EXPECT_EQ(started[1], started[2]) << "the actors started the pokes at different steps";
  EXPECT_EQ(c.peers[1]->pendingPokes() + c.peers[2]->pendingPokes(), 0u);
  // One peer, the same pokes at the same steps.
  physics::Simulator one(c.rest, material(s.material), simulationSettings(s.integrator), s.pokes);
  const double dt = one.nextStep();
  for (std::uint64_t k = 0; k < std::uint64_t(steps); ++k) {
    for (std::size_t p = 0; p < 2; ++p) {
      if (started[1][p] == k) {
        protocol::Poke poke = pokes[p];
        poke.onsetSeconds = one.state().t;
        one.addPoke(poke);
      }
    }
    one.advanceTo(lockstepTarget(one, dt));
  }
  EXPECT_EQ(c.peers[1]->time(), one.state().t);
  EXPECT_EQ(ownedError(c, one.state()), 0.0);
  // Against the run without them: the pokes did something.
  const physics::State without = reference(s, one.state().t, 0, true);
  double moved = 0;
  for (std::size_t i = 0; i < without.x.size(); ++i) moved = std::max(moved, std::abs(without.x[i] - one.state().x[i]));
  EXPECT_GT(moved, 1e-4);
  std::printf("lockstep pokes started at steps %llu and %llu on both actors: bit for bit, %.3g m from the run without them\n",
              static_cast<unsigned long long>(started[1][0]), static_cast<unsigned long long>(started[1][1]), moved);
}

// A lockstep actor joining a running session: actor 1 steps alone (owning every tile) and takes
// a poke from REST, then hears of the plan that gives actor 2 its tiles; actor 2, started later,
// hears of the poke in force, waits for the hand-offs, takes their step and time, and the pair
// ends bit for bit equal to the one-peer run with the poke where actor 1 started it.
TEST(NetworkSession, ALockstepJoinerTakesItsStepFromItsHandoffs) {
  const protocol::Scene s = scene(protocol::Coupling::Lockstep, "rk4");
  const geometry::GridField rest = geometry::spherePositions(kLevel);
  net::UdpSocket socket1("127.0.0.1:0"), socket2("127.0.0.1:0");
  protocol::PartitionPlan alone = test_support::twoActorPlan(kLevel);
  alone.actors = {1};
  std::fill(alone.owners.begin(), alone.owners.end(), 1u);
  protocol::PartitionPlan pair = test_support::twoActorPlan(kLevel);
  pair.version = 2;
  const int steps = 50, heard = 21;
  const std::vector<double> targets = lockstepTargets(s, rest, steps);
  NetworkSession a1(s, rest, sessionKey(), {42, 1, protocol::PeerRole::Actor, {{2, socket2.localEndpoint()}}, alone}, socket1, {});
  std::string error2;
  std::optional<std::uint64_t> joinedAt;
  std::atomic<bool> done{false};
  std::unique_ptr<NetworkSession> a2;
  std::thread joiner;
  protocol::Poke poke = test_support::boundaryPokes(kLevel)[1];
  poke.onsetSeconds = 0;  // past: it starts at the step actor 1 agrees with itself on
  poke.durationSeconds = 0.5;  // acting still when actor 2 joins
  std::optional<std::uint64_t> pokeStep;
  for (int k = 1; k <= steps; ++k) {
    if (k == 10) a1.addPoke(poke);
    if (k == heard) {
      a1.setPlan(pair);
      joiner = std::thread([&] {
        try {
          NetworkSession::Options options;
          options.joiningRunningSession = true;
          a2 = std::make_unique<NetworkSession>(s, rest, sessionKey(), Membership{42, 2, protocol::PeerRole::Actor, {{1, socket1.localEndpoint()}}, pair},
                                                socket2, options);
          a2->awaitJoin();
          joinedAt = a2->step();
          for (std::size_t j = std::size_t(*joinedAt); j < targets.size(); ++j) a2->advanceTo(targets[j]);
          a2->flush();
          while (!done) {
            a2->receive();
            socket2.wait(std::chrono::milliseconds(5));
          }
        } catch (const std::exception& e) {
          error2 = e.what();
        }
      });
    }
    const std::size_t pending = a1.pendingPokes();
    const std::uint64_t step = a1.step();
    a1.advanceTo(targets[std::size_t(k - 1)]);
    if (a1.pendingPokes() < pending) pokeStep = step;
  }
  a1.flush();
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(300);
  while (std::chrono::steady_clock::now() < until) {
    a1.receive();
    socket1.wait(std::chrono::milliseconds(5));
  }
  done = true;
  joiner.join();
  ASSERT_EQ(error2, "");
  ASSERT_TRUE(joinedAt);
  EXPECT_GT(*joinedAt, std::uint64_t(heard));
  EXPECT_EQ(a1.plan().version, 2u);
  EXPECT_EQ(a2->stats().handoffsIn, std::size_t(std::count(pair.owners.begin(), pair.owners.end(), 2u)));
  ASSERT_TRUE(pokeStep);
  physics::Simulator one(rest, material(s.material), simulationSettings(s.integrator), s.pokes);
  const double dt = one.nextStep();
  for (int k = 0; k < steps; ++k) {
    if (std::uint64_t(k) == *pokeStep) {
      protocol::Poke started = poke;
      started.onsetSeconds = one.state().t;
      one.addPoke(started);
    }
    one.advanceTo(lockstepTarget(one, dt));
  }
  EXPECT_EQ(a1.time(), one.state().t);
  EXPECT_EQ(a2->time(), one.state().t);
  double error = 0;
  for (const NetworkSession* peer : {&a1, a2.get()}) {
    for (const auto node : peer->region().owned.ids()) {
      error = std::max({error, std::abs(peer->replica().x[node] - one.state().x[node]), std::abs(peer->replica().v[node] - one.state().v[node])});
    }
  }
  EXPECT_EQ(error, 0.0);
  std::printf("a lockstep joiner heard of at step %d joined at step %llu, told of a poke started at step %llu: bit for bit\n", heard,
              static_cast<unsigned long long>(*joinedAt), static_cast<unsigned long long>(*pokeStep));
}

// A lockstep actor whose partner is dead (it never sends a ghost): the plan without the dead one
// takes effect at this peer's own proposal (nobody else stays), the dead one's ghosts are not
// awaited past the hand-off patience meanwhile, and its tiles resume from the replica.
TEST(NetworkSession, ALockstepSurvivorDoesNotWaitForADroppedActor) {
  const protocol::Scene s = scene(protocol::Coupling::Lockstep, "rk4");
  const geometry::GridField rest = geometry::spherePositions(kLevel);
  net::UdpSocket socket1("127.0.0.1:0"), dead("127.0.0.1:0");
  NetworkSession::Options options;
  options.handoffPatience = std::chrono::milliseconds(50);
  options.lockstepPatience = std::chrono::milliseconds(2000);
  NetworkSession a1(s, rest, sessionKey(), {42, 1, protocol::PeerRole::Actor, {{2, dead.localEndpoint()}}, test_support::twoActorPlan(kLevel)},
                    socket1, options);
  protocol::PartitionPlan survivor = test_support::twoActorPlan(kLevel);
  const std::size_t lost = std::size_t(std::count(survivor.owners.begin(), survivor.owners.end(), 2u));
  survivor.version = 2;
  survivor.actors = {1};
  std::fill(survivor.owners.begin(), survivor.owners.end(), 1u);
  a1.setPlan(survivor);
  a1.setPeers({});
  EXPECT_EQ(a1.agreedSwitchStep(), std::optional<std::uint64_t>(2 * protocol::kLockstepStepsPerExchange));
  const auto start = std::chrono::steady_clock::now();
  a1.advanceTo(0.02);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(a1.plan().version, 2u);
  EXPECT_EQ(a1.upcomingPlans(), 0u);
  EXPECT_EQ(a1.region().tiles.size(), survivor.owners.size());
  EXPECT_EQ(a1.stats().takeovers, lost);
  EXPECT_LT(seconds, 1.0) << "two exchanges of 50 ms patience, not the 2 s lockstep patience";
  for (const double x : a1.replica().x) ASSERT_TRUE(std::isfinite(x));
}

}  // namespace
}  // namespace membrane::session
