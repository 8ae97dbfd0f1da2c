#include "membrane/bench/network_session_bench.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "membrane/bench/stream.hpp"
#include "membrane/geometry/sphere.hpp"
#include "membrane/session/local_session.hpp"
#include "membrane/session/network_session.hpp"
#include "membrane/session/region.hpp"

namespace membrane::bench {
namespace {

using Clock = std::chrono::steady_clock;
using protocol::PeerId;

constexpr double kIpUdpHeaderBytes = 28;
constexpr double kSleepSeconds = 1.5;     // simulated; the poke acts from 0.05 to 0.15 s
constexpr double kSleepChunk = 0.01;      // the actor's advanceTo steps
constexpr double kCouplingSeconds = 0.3;  // simulated (and, for loose, wall) time
constexpr double kLockstepChunk = 0.01;
constexpr PeerId kViewer = 3;

double since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

protocol::SessionKey sessionKey() { return *protocol::SessionKey::fromHex(std::string(64, 'b')); }

protocol::Scene makeScene(int level, protocol::Coupling coupling, const std::string& method, double hz,
                          const std::vector<std::string>& roles, int bits) {
  nlohmann::json j = {{"name", "network bench"},
                      {"geometry", {{"source", "sphere"}, {"level", level}}},
                      {"levels", {{"physics", level}}},
                      {"material", {{"damping", 0.2}}},
                      {"integrator", {{"method", method}, {"stiff", "off"}}},
                      {"peers", {{"expected", roles.size()}, {"roles", roles}}},
                      {"network", {{"coupling", protocol::toString(coupling)}, {"replication_hz", hz}, {"bits", bits}}}};
  if (method == "rk4" && level == kCouplingLevel) j["integrator"]["dt"] = 2e-3;
  return protocol::parseScene(j);
}

// Tiles of the planning depth split in two halves by index: the first half (root 0) to actor
// 1, the rest to actor 2.
protocol::PartitionPlan halvesPlan(int level, const std::vector<PeerId>& actors) {
  protocol::PartitionPlan plan;
  plan.version = 1;
  plan.level = level;
  plan.tileDepth = protocol::planningTileDepth(level);
  plan.actors = actors;
  const std::size_t tiles = 2 * (std::size_t(1) << (2 * plan.tileDepth));
  for (std::size_t i = 0; i < tiles; ++i) plan.owners.push_back(actors.size() == 1 || i < tiles / 2 ? actors[0] : actors[1]);
  return plan;
}

// Tiles of the planning depth split by tile row, both roots: the upper half of the rows to
// actor 1, the lower to actor 2. Distinct node ids run row by row across both roots, so each
// actor's nodes are one range of ids (a root each is 257 ranges of 256 ids: every stream of
// the sweep restarts every 2 KiB, 24% slower per node, measured on one thread at level 8).
protocol::PartitionPlan rowsPlan(int level, const std::vector<PeerId>& actors) {
  protocol::PartitionPlan plan = halvesPlan(level, actors);
  const protocol::TetraGrid grid(level);
  const auto tiles = protocol::TileTree(grid).tilesAtDepth(plan.tileDepth);
  const int half = 1 << (plan.tileDepth - 1);
  for (std::size_t i = 0; i < tiles.size(); ++i) plan.owners[i] = tiles[i].row < half ? actors[0] : actors[1];
  return plan;
}

// A poke on a face touching each actor's ghost ring: on the boundary between the two.
std::vector<protocol::Poke> boundaryPokes(const protocol::PartitionPlan& plan) {
  const protocol::TetraGrid grid(plan.level);
  const protocol::TileTree tree(grid);
  std::vector<protocol::Poke> out;
  for (const PeerId peer : plan.actors) {
    const session::Region region = session::regionOf(tree, plan, peer, 1);
    const auto ghost = region.ghosts.ids().at(region.ghosts.count() / 3);
    for (protocol::FaceId f = 0; f < protocol::FaceId(grid.triangleCount()); ++f) {
      const auto nodes = grid.faceNodes(f);
      if (std::any_of(nodes.begin(), nodes.end(), [&](const auto& n) { return grid.distinctId(n) == ghost; })) {
        const bool first = peer == plan.actors.front();
        out.push_back(protocol::Poke{plan.level, f, {0.25, 0.25, 0.5}, first ? 2.0 : -1.0, 0.2, first ? 0.0 : 0.02, 0.05});
        break;
      }
    }
  }
  return out;
}

double largest(const std::vector<double>& values) {
  double m = 0;
  for (const double v : values) m = std::max(m, std::abs(v));
  return m;
}

// Actors (each in its own thread) and an optional viewer, each a NetworkSession on its own
// socket on 127.0.0.1.
struct Cluster {
  std::vector<PeerId> actors;
  std::optional<PeerId> viewer;
  std::map<PeerId, std::unique_ptr<net::UdpSocket>> sockets;
  std::map<PeerId, std::unique_ptr<session::NetworkSession>> peers;

  // faults: in front of each actor's socket (both ways between the actors, and to the viewer).
  Cluster(const protocol::Scene& scene, const geometry::GridField& rest, const protocol::PartitionPlan& plan,
          std::optional<PeerId> viewerId, std::optional<net::FaultConfig> faults = std::nullopt)
      : actors(plan.actors), viewer(viewerId) {
    std::vector<PeerId> ids = actors;
    if (viewer) ids.push_back(*viewer);
    std::map<PeerId, net::UdpEndpoint> endpoints;
    for (const PeerId id : ids) {
      sockets[id] = std::make_unique<net::UdpSocket>("127.0.0.1:0", "bench network");
      endpoints[id] = sockets[id]->localEndpoint();
    }
    for (const PeerId id : ids) {
      session::Membership m;
      m.session = 0x6e6574776f726b32ULL;
      m.self = id;
      m.role = viewer && id == *viewer ? protocol::PeerRole::Viewer : protocol::PeerRole::Actor;
      m.peers = endpoints;
      m.peers.erase(id);
      m.plan = plan;
      session::NetworkSession::Options options;
      if (faults && m.role == protocol::PeerRole::Actor) {
        options.faults = faults;
        options.faults->seed = faults->seed + id;
      }
      peers[id] = std::make_unique<session::NetworkSession>(scene, rest, sessionKey(), m, *sockets[id], options);
    }
  }

  // The actors advance to `end` (paced: to the wall clock's time since the start; otherwise in
  // calls of `chunk`), flush, and keep answering until all are done; the viewer receives
  // meanwhile and drains a while after. Returns the wall time until the last actor reached end.
  double run(double end, double chunk, bool paced) {
    std::atomic<int> running{int(actors.size())};
    std::vector<std::thread> threads;
    std::vector<std::string> errors(actors.size());
    std::vector<double> finished(actors.size(), 0.0);
    const auto start = Clock::now();
    for (std::size_t a = 0; a < actors.size(); ++a) {
      threads.emplace_back([&, a] {
        const PeerId id = actors[a];
        try {
          if (paced) {
            while (peers[id]->time() < end) {
              peers[id]->advanceTo(std::min(end, since(start)));
              sockets[id]->wait(std::chrono::milliseconds(1));
            }
          } else {
            for (double t = chunk; t <= end + 1e-12; t += chunk) peers[id]->advanceTo(t);
            if (peers[id]->time() < end) peers[id]->advanceTo(end);
          }
          finished[a] = since(start);
          peers[id]->flush();
          const auto until = Clock::now() + std::chrono::seconds(10);
          --running;
          while (running > 0 && Clock::now() < until) {
            peers[id]->receive();
            peers[id]->flush();
            sockets[id]->wait(std::chrono::milliseconds(5));
          }
        } catch (const std::exception& e) {
          errors[a] = e.what();
          --running;
        }
      });
    }
    while (running > 0) {
      if (viewer) {
        peers[*viewer]->receive();
        sockets[*viewer]->wait(std::chrono::milliseconds(2));
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
    }
    for (auto& t : threads) t.join();
    for (std::size_t a = 0; a < actors.size(); ++a) {
      if (!errors[a].empty()) throw std::runtime_error("bench network: actor " + std::to_string(actors[a]) + ": " + errors[a]);
    }
    if (viewer) {
      const auto until = Clock::now() + std::chrono::milliseconds(200);
      while (Clock::now() < until) {
        peers[*viewer]->receive();
        sockets[*viewer]->wait(std::chrono::milliseconds(5));
      }
    }
    return *std::max_element(finished.begin(), finished.end());
  }

  double ownedError(const physics::State& ref) const {
    double worst = 0;
    for (const PeerId id : actors) {
      const auto& state = peers.at(id)->replica();
      for (const auto node : peers.at(id)->region().owned.ids()) worst = std::max(worst, std::abs(state.x[node] - ref.x[node]));
    }
    return worst;
  }
};

struct Reference {
  physics::State state;
  double seconds = 0;
  std::uint64_t steps = 0;
};

// The one-peer run: lockstep's targets one step at a time (at most maxSteps, up to end), or
// loose's advanceTo(end), in calls of `chunk` when given (as Cluster::run's actors call it, so
// that both land on the same times and take the same steps).
Reference onePeer(const protocol::Scene& scene, const geometry::GridField& rest, double end, bool stepwise,
                  std::uint64_t maxSteps = UINT64_MAX, double chunk = 0) {
  physics::Simulator sim(rest, session::material(scene.material), session::simulationSettings(scene.integrator), scene.pokes);
  Reference r;
  const auto start = Clock::now();
  if (stepwise) {
    const double dt = sim.nextStep();
    while (r.steps < maxSteps && session::lockstepTarget(sim, dt) <= end * (1 + 1e-12)) {
      const physics::RunReport report = sim.advanceTo(session::lockstepTarget(sim, dt));
      if (report.outcome != physics::RunOutcome::Completed) throw std::runtime_error("bench network: one peer: " + report.message);
      ++r.steps;
    }
  } else {
    std::vector<double> targets;
    if (chunk > 0) {
      for (double t = chunk; t <= end + 1e-12; t += chunk) targets.push_back(t);
    }
    if (targets.empty() || targets.back() < end) targets.push_back(end);
    for (const double t : targets) {
      const physics::RunReport report = sim.advanceTo(std::min(t, end));
      if (report.outcome != physics::RunOutcome::Completed) throw std::runtime_error("bench network: one peer: " + report.message);
    }
    r.steps = sim.stats().acceptedSteps;
  }
  r.seconds = since(start);
  r.state = sim.state();
  return r;
}

template <class T, class Key>
const T& median(const std::vector<T>& items, Key key) {
  std::vector<const T*> sorted;
  for (const T& item : items) sorted.push_back(&item);
  std::sort(sorted.begin(), sorted.end(), [&](const T* a, const T* b) { return key(*a) < key(*b); });
  return *sorted[sorted.size() / 2];
}

void couplingLines(std::ostream& out, std::ostream& log) {
  const int level = kCouplingLevel;
  const geometry::GridField rest = geometry::spherePositions(level);
  const protocol::PartitionPlan plan = halvesPlan(level, {1, 2});
  const std::vector<std::string> roles{"actor", "actor", "viewer"};
  struct Run {
    protocol::Coupling coupling;
    std::string method;
    std::optional<double> hz;
    std::chrono::milliseconds delay{0}, jitter{0};  // each way, by the fault injector
    struct Measured {
      double seconds = 0, error = 0;
    };
    std::vector<Measured> repetitions{};
  };
  std::vector<Run> runs{{protocol::Coupling::Lockstep, "rk4", std::nullopt},
                        {protocol::Coupling::Lockstep, "symplectic_euler", std::nullopt}};
  for (const double hz : kLooseRatesHz) runs.push_back({protocol::Coupling::Loose, "rkf45", hz});
  // A continental internet path, which the paper left as future work.
  runs.push_back({protocol::Coupling::Loose, "rkf45", 30, kPathDelay, kPathJitter});
  const auto sceneOf = [&](const Run& run) {
    protocol::Scene scene = makeScene(level, run.coupling, run.method, run.hz.value_or(30), roles, 20);
    scene.pokes = boundaryPokes(plan);
    return scene;
  };
  std::vector<Reference> refs;
  for (const Run& run : runs) refs.push_back(onePeer(sceneOf(run), rest, kCouplingSeconds, run.coupling == protocol::Coupling::Lockstep));
  // Paced runs depend on the scheduler (an actor held off the CPU for 20 ms lets the other run
  // on stale ghosts): repeated, interleaved over the rates, the median reported. Lockstep is
  // deterministic and runs once.
  for (int r = 0; r < kCouplingRepetitions; ++r) {
    for (std::size_t i = 0; i < runs.size(); ++i) {
      Run& run = runs[i];
      const bool lockstep = run.coupling == protocol::Coupling::Lockstep;
      if (lockstep && r > 0) continue;
      std::optional<net::FaultConfig> faults;
      if (run.delay.count() > 0) {
        faults.emplace();
        faults->delay = run.delay;
        faults->jitter = run.jitter;
      }
      Cluster cluster(sceneOf(run), rest, plan, kViewer, faults);
      const double seconds = cluster.run(kCouplingSeconds, kLockstepChunk, !lockstep);
      run.repetitions.push_back({seconds, cluster.ownedError(refs[i].state)});
    }
  }
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const Run& run = runs[i];
    const bool lockstep = run.coupling == protocol::Coupling::Lockstep;
    const auto& [seconds, error] = median(run.repetitions, [](const Run::Measured& m) { return m.error; });
    nlohmann::json errors = nlohmann::json::array();
    for (const auto& each : run.repetitions) errors.push_back(each.error);
    const double scale = largest(refs[i].state.x);
    out << nlohmann::json{{"bench", "network"},
                          {"case", "coupling"},
                          {"coupling", protocol::toString(run.coupling)},
                          {"integrator", run.method},
                          {"replication_hz", run.hz ? nlohmann::json(*run.hz) : nlohmann::json(nullptr)},
                          {"paced", !lockstep},
                          {"delay_ms", run.delay.count()},
                          {"jitter_ms", run.jitter.count()},
                          {"level", level},
                          {"actors", 2},
                          {"simulated_seconds", kCouplingSeconds},
                          {"repetitions", run.repetitions.size()},
                          {"max_errors", errors},
                          {"seconds", seconds},
                          {"one_peer_seconds", refs[i].seconds},
                          {"max_error", error},
                          {"relative_error", error / scale},
                          {"largest_displacement", scale}}
               .dump()
        << std::endl;
    log << "bench network: coupling " << protocol::toString(run.coupling) << " " << run.method
        << (run.hz ? " at " + std::to_string(int(*run.hz)) + " Hz" : std::string())
        << (run.delay.count() ? ", " + std::to_string(run.delay.count()) + " ms delay and " + std::to_string(run.jitter.count()) + " ms jitter each way" : std::string())
        << ": max error " << error << " m (" << error / scale << " of the largest displacement"
        << (run.repetitions.size() > 1 ? ", the median of " + std::to_string(run.repetitions.size()) + " runs" : std::string()) << "), " << seconds
        << " s against " << refs[i].seconds << " s\n";
  }
}

struct SleepLine {
  double threshold = 0, awake = 1, seconds = 0, error = 0, relative = 0, mbps = 0;
  std::uint64_t fell = 0, woke = 0;
  std::vector<double> x;
};

SleepLine sleepRun(int level, double threshold, const geometry::GridField& rest) {
  protocol::Scene scene = makeScene(level, protocol::Coupling::Loose, "rkf45", 30, {"actor", "viewer"}, 16);
  scene.network.sleepThreshold = threshold;
  scene.pokes = {protocol::Poke{level, 100, {0.25, 0.25, 0.5}, 2.0, 0.2, 0.05, 0.1}};
  Cluster cluster(scene, rest, halvesPlan(level, {1}), kViewer);
  SleepLine line;
  line.threshold = threshold;
  line.seconds = cluster.run(kSleepSeconds, kSleepChunk, false);
  const session::NetworkSession& actor = *cluster.peers.at(1);
  const session::NetworkSession& viewer = *cluster.peers.at(kViewer);
  line.awake = actor.stats().meanAwakeFraction();
  line.fell = actor.stats().tilesFellAsleep;
  line.woke = actor.stats().tilesWoke;
  line.x = actor.replica().x;
  const net::ExchangeCounters& s = actor.exchange().counters();
  const net::ExchangeCounters& r = viewer.exchange().counters();
  const double bytes = double(s.bytesSent + r.bytesSent) + kIpUdpHeaderBytes * double(s.datagramsSent + r.datagramsSent);
  line.mbps = bytes * 8 / kSleepSeconds / 1e6;
  return line;
}

void sleepLines(const NetworkBenchOptions& options, std::ostream& out, std::ostream& log) {
  const int level = options.level;
  const geometry::GridField rest = geometry::spherePositions(level);
  const double diagonal = session::boundingDiagonal(rest);
  std::vector<SleepLine> lines;
  for (const double threshold : kSleepThresholds) lines.push_back(sleepRun(level, threshold, rest));
  const SleepLine& off = lines.front();  // kSleepThresholds starts with 0
  std::optional<SleepLine> best;
  for (SleepLine& line : lines) {
    for (std::size_t i = 0; i < line.x.size(); ++i) line.error = std::max(line.error, std::abs(line.x[i] - off.x[i]));
    line.relative = line.error / diagonal;
    out << nlohmann::json{{"bench", "network"},
                          {"case", "sleep"},
                          {"level", level},
                          {"nodes", rest.grid().distinctNodeCount()},
                          {"coupling", "loose"},
                          {"integrator", "rkf45"},
                          {"replication_hz", 30},
                          {"encoding", "quantised"},
                          {"bits", 16},
                          {"simulated_seconds", kSleepSeconds},
                          {"sleep_threshold", line.threshold},
                          {"tiles_awake", line.awake},
                          {"tiles_fell_asleep", line.fell},
                          {"tiles_woke", line.woke},
                          {"seconds", line.seconds},
                          {"max_error", line.error},
                          {"relative_error", line.relative},
                          {"mbps", line.mbps}}
               .dump()
        << std::endl;
    log << "bench network: sleep threshold " << line.threshold << ": " << 100 * line.awake << "% awake, " << line.mbps
        << " Mbit/s, max error " << line.error << " m (" << line.relative << " of the diagonal), " << line.seconds << " s\n";
    if (line.mbps <= kNetworkTargetMbps && line.relative <= kNetworkTargetMaxError && (!best || line.mbps < best->mbps)) best = line;
  }
  nlohmann::json bestJson = nullptr;
  if (best) {
    bestJson = {{"sleep_threshold", best->threshold}, {"mbps", best->mbps}, {"relative_error", best->relative},
                {"tiles_awake", best->awake}};
  }
  out << nlohmann::json{{"bench", "network"},
                        {"case", "bandwidth_target_sleeping"},
                        {"level", level},
                        {"mbps_target", kNetworkTargetMbps},
                        {"max_error_target", kNetworkTargetMaxError},
                        {"met", best.has_value()},
                        {"best", bestJson},
                        {"off_mbps", off.mbps}}
             .dump()
      << std::endl;
}

// One measured repetition of a speedup case: the one-peer run, then the two actors.
struct SpeedupRun {
  double seconds = 0, onePeerSeconds = 0;
  double speedup() const { return onePeerSeconds / seconds; }
  nlohmann::json fields;  // the case's own figures
};

// Lockstep rk4: kSpeedupSteps steps, ghosts exchanged as the coupling does.
SpeedupRun lockstepSpeedup(const protocol::Scene& scene, const geometry::GridField& rest, const protocol::PartitionPlan& plan) {
  const Reference ref = onePeer(scene, rest, 1e9, true, kSpeedupSteps);
  Cluster cluster(scene, rest, plan, std::nullopt);
  SpeedupRun run;
  run.seconds = cluster.run(ref.state.t, ref.state.t, false);
  run.onePeerSeconds = ref.seconds;
  double waitSeconds = 0, sendSeconds = 0, receiveSeconds = 0, stepSeconds = 0;
  std::uint64_t waits = 0, steps = 0, datagrams = 0, retransmissions = 0, sendErrors = 0;
  for (const PeerId id : cluster.actors) {
    const session::NetworkStats& st = cluster.peers.at(id)->stats();
    sendSeconds = std::max(sendSeconds, st.lockstepSendSeconds);
    receiveSeconds = std::max(receiveSeconds, st.lockstepReceiveSeconds);
    stepSeconds = std::max(stepSeconds, st.lockstepStepSeconds);
    datagrams += cluster.peers.at(id)->exchange().counters().datagramsSent;
    retransmissions += cluster.peers.at(id)->exchange().counters().retransmissions;
    sendErrors += cluster.sockets.at(id)->counters().sendErrors;
    waitSeconds = std::max(waitSeconds, st.lockstepWaitSeconds);
    waits = std::max(waits, st.lockstepWaits);
    steps = std::max(steps, st.steps);
  }
  run.fields = {{"steps", ref.steps},
                {"actor_steps", steps},
                {"steps_per_exchange", protocol::kLockstepStepsPerExchange},
                {"lockstep_waits", waits},
                {"lockstep_wait_seconds", waitSeconds},
                {"send_seconds", sendSeconds},
                {"receive_seconds", receiveSeconds},
                {"step_seconds", stepSeconds},
                {"datagrams_sent", datagrams},
                {"retransmissions", retransmissions},
                {"send_errors", sendErrors},
                {"max_error", cluster.ownedError(ref.state)}};
  return run;
}

// Loose, the paper's coupling: the same scene and rk4 step, ghosts by replication at
// kSpeedupLooseHz; unpaced, the actors and the one peer in calls of one replication period.
SpeedupRun looseSpeedup(const protocol::Scene& scene, const geometry::GridField& rest, const protocol::PartitionPlan& plan) {
  const Reference ref = onePeer(scene, rest, kSpeedupLooseSeconds, false, UINT64_MAX, 1.0 / kSpeedupLooseHz);
  Cluster cluster(scene, rest, plan, std::nullopt);
  SpeedupRun run;
  run.seconds = cluster.run(kSpeedupLooseSeconds, 1.0 / kSpeedupLooseHz, false);
  run.onePeerSeconds = ref.seconds;
  const double error = cluster.ownedError(ref.state);
  std::uint64_t steps = 0, datagrams = 0, sendErrors = 0;
  for (const PeerId id : cluster.actors) {
    steps = std::max(steps, cluster.peers.at(id)->stats().steps);
    datagrams += cluster.peers.at(id)->exchange().counters().datagramsSent;
    sendErrors += cluster.sockets.at(id)->counters().sendErrors;
  }
  run.fields = {{"replication_hz", kSpeedupLooseHz},
                {"simulated_seconds", kSpeedupLooseSeconds},
                {"steps", ref.steps},
                {"actor_steps", steps},
                {"datagrams_sent", datagrams},
                {"send_errors", sendErrors},
                {"max_error", error},
                {"relative_error", error / std::max(largest(ref.state.x), 1e-300)}};
  return run;
}

// The two-thread STREAM triad (two copies at once, summed) over the one-thread one.
struct StreamRatio {
  double oneGBs = 0, twoGBs = 0;
  double ratio() const { return twoGBs / oneGBs; }
};
StreamRatio measureStreamRatio() {
  const StreamTriadResult one = measureStreamTriad();
  StreamTriadResult two[2];
  std::thread other([&two] { two[1] = measureStreamTriad(); });
  two[0] = measureStreamTriad();
  other.join();
  return {one.medianGBs, two[0].medianGBs + two[1].medianGBs};
}


void speedupLine(std::ostream& out, std::ostream& log) {
  const int level = kSpeedupLevel;
  const geometry::GridField rest = geometry::spherePositions(level);
  const protocol::PartitionPlan plan = rowsPlan(level, {1, 2});
  protocol::Scene lockstep = makeScene(level, protocol::Coupling::Lockstep, "rk4", 30, {"actor", "actor"}, 20);
  lockstep.pokes = boundaryPokes(plan);
  for (protocol::Poke& p : lockstep.pokes) p.durationSeconds = 1;  // acting over the whole run
  protocol::Scene loose = makeScene(level, protocol::Coupling::Loose, "rk4", kSpeedupLooseHz, {"actor", "actor"}, 16);
  loose.pokes = lockstep.pokes;
  // Interleaved, so that the machine's moods fall on every figure alike; medians reported.
  std::vector<SpeedupRun> lockstepRuns, looseRuns;
  std::vector<StreamRatio> streams;
  for (int r = 0; r < kSpeedupRepetitions; ++r) {
    lockstepRuns.push_back(lockstepSpeedup(lockstep, rest, plan));
    looseRuns.push_back(looseSpeedup(loose, rest, plan));
    streams.push_back(measureStreamRatio());
    log << "bench network: speedup repetition " << r + 1 << " of " << kSpeedupRepetitions << ": lockstep "
        << lockstepRuns.back().speedup() << "x, loose " << looseRuns.back().speedup() << "x, STREAM ratio "
        << streams.back().ratio() << "\n";
  }
  const StreamRatio& stream = median(streams, [](const StreamRatio& s) { return s.ratio(); });
  const double target = 0.9 * std::min(stream.ratio(), 2.0);
  nlohmann::json ratios = nlohmann::json::array();
  for (const auto& s : streams) ratios.push_back(s.ratio());
  for (const auto& [coupling, runs] : {std::pair{"lockstep", &lockstepRuns}, std::pair{"loose", &looseRuns}}) {
    const SpeedupRun& run = median(*runs, [](const SpeedupRun& s) { return s.speedup(); });
    nlohmann::json speedups = nlohmann::json::array();
    for (const auto& each : *runs) speedups.push_back(each.speedup());
    nlohmann::json line = {{"bench", "network"},
                           {"case", "speedup"},
                           {"coupling", coupling},
                           {"integrator", "rk4"},
                           {"level", level},
                           {"nodes", rest.grid().distinctNodeCount()},
                           {"actors", 2},
                           {"plan", "half the tile rows each"},
                           {"repetitions", kSpeedupRepetitions},
                           {"seconds", run.seconds},
                           {"one_peer_seconds", run.onePeerSeconds},
                           {"speedup", run.speedup()},
                           {"speedups", speedups},
                           {"stream_one_thread_gbs", stream.oneGBs},
                           {"stream_two_threads_gbs", stream.twoGBs},
                           {"stream_ratio", stream.ratio()},
                           {"stream_ratios", ratios},
                           {"target", target},
                           {"met", run.speedup() >= target}};
    line.update(run.fields);
    out << line.dump() << std::endl;
    log << "bench network: " << coupling << " speedup at level " << level << ", median of " << kSpeedupRepetitions << ": "
        << run.onePeerSeconds << " s on one peer, " << run.seconds << " s on two (" << run.speedup() << "x; target " << target
        << " from STREAM's median ratio " << stream.ratio() << "); max error " << run.fields["max_error"].get<double>() << " m\n";
  }
}

}  // namespace

void runNetworkSessionBench(const NetworkBenchOptions& options, std::ostream& out, std::ostream& log) {
  if (options.wants("coupling")) couplingLines(out, log);
  if (options.wants("sleep")) sleepLines(options, out, log);
  if (options.wants("speedup")) speedupLine(out, log);
}

}  // namespace membrane::bench
