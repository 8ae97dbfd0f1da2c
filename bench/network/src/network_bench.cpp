#include "membrane/bench/network_bench.hpp"

#include "membrane/bench/network_session_bench.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <optional>
#include <ostream>
#include <span>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "membrane/geometry/grid_field.hpp"
#include "membrane/net/tile_exchange.hpp"
#include "membrane/net/udp_socket.hpp"
#include "membrane/protocol/packet.hpp"
#include "membrane/protocol/partition.hpp"
#include "membrane/protocol/scene.hpp"
#include "membrane/protocol/tetra_grid.hpp"
#include "membrane/protocol/tiles.hpp"
#include "membrane/session/local_session.hpp"
#include "membrane/session/network_session.hpp"

namespace membrane::bench {
namespace {

using Clock = std::chrono::steady_clock;
using net::TileExchange;

constexpr int kMinLevel = 4;  // planning depth 1
constexpr int kMaxLevel = 8;  // 2 M values a frame already; the bench is about level 6
constexpr double kIpUdpHeaderBytes = 28;
constexpr double kFramingBytes = kIpUdpHeaderBytes + double(protocol::kPacketHeaderBytes + protocol::kPacketTagBytes);
constexpr int kDeltaOffBits = 16;  // the depth of the delta-off, zstd-off and merge-off lines
constexpr char kCounts[] =
    "UDP payload + 28 B IPv4/UDP header per datagram; data (sender to receiver) and acks (receiver to sender) both "
    "counted, per simulated second, for the one receiving peer";

struct Frames {
  std::vector<std::vector<double>> x, v;  // frame k at t = k / hz, k = 1 .. count
  double diagonal = 0;                    // the rest surface's bounding-box diagonal (m)
};

struct Case {
  std::string encoding;  // "raw", "raw_xv", "quantised"
  std::optional<int> bits;
  bool delta = false;
  bool compress = false;
  bool merge = true;  // quantised: coarse tiles where they fit (net::ExchangeSettings::merge)
  bool withV() const { return encoding == "raw_xv"; }
};

struct Result {
  Case c;
  double mbps = 0, dataMbps = 0, ackMbps = 0, framingMbps = 0;
  double maxError = 0;
  double datagramsPerFrame = 0, bytesPerFrame = 0;
  std::uint64_t keyFrames = 0, deltas = 0, raws = 0, coarse = 0, sent = 0, applied = 0, lost = 0;
  bool meetsTarget() const { return lost == 0 && mbps <= kNetworkTargetMbps && maxError <= kNetworkTargetMaxError; }
};

void checkOptions(const NetworkBenchOptions& options) {
  if (options.level < kMinLevel || options.level > kMaxLevel) {
    throw std::invalid_argument("bench network: --level " + std::to_string(options.level) + " is not " +
                                std::to_string(kMinLevel) + ".." + std::to_string(kMaxLevel));
  }
  if (!(options.hz > 0) || !std::isfinite(options.hz)) throw std::invalid_argument("bench network: --hz must be positive");
  if (!(options.seconds > 0) || !std::isfinite(options.seconds) || std::lround(options.seconds * options.hz) < 1) {
    throw std::invalid_argument("bench network: --seconds must hold at least one frame at --hz");
  }
  if (options.bits.empty()) throw std::invalid_argument("bench network: --bits is empty");
  for (const int b : options.bits) {
    if (b < protocol::kMinQuantisationBits || b > protocol::kMaxQuantisationBits) {
      throw std::invalid_argument("bench network: --bits " + std::to_string(b) + " is not 1..32");
    }
  }
  if (options.cases.empty()) throw std::invalid_argument("bench network: --cases is empty");
  for (std::size_t i = 0; i < options.cases.size(); ++i) {
    const std::string& c = options.cases[i];
    if (c != "bandwidth" && c != "coupling" && c != "sleep" && c != "speedup") {
      throw std::invalid_argument("bench network: --cases " + c + " is not bandwidth, coupling, sleep or speedup");
    }
    if (std::find(options.cases.begin(), options.cases.begin() + std::ptrdiff_t(i), c) != options.cases.begin() + std::ptrdiff_t(i)) {
      throw std::invalid_argument("bench network: --cases names " + c + " twice");
    }
  }
}

// The scene on one peer, x and v recorded every 1/hz s.
Frames simulate(const NetworkBenchOptions& options, int count, std::ostream& log) {
  const protocol::Scene scene = protocol::loadScene(options.scene);
  session::LocalSession::Options sessionOptions;
  sessionOptions.level = options.level;
  sessionOptions.log = [&log](const std::string& line) { log << "bench network: " << line << '\n'; };
  session::LocalSession session(scene, options.scene, sessionOptions);
  physics::Simulator& sim = session.simulator();
  Frames frames;
  frames.diagonal = session::boundingDiagonal(sim.deformed());
  const auto start = Clock::now();
  for (int k = 1; k <= count; ++k) {
    const physics::RunReport report = sim.advanceTo(double(k) / options.hz);
    if (report.outcome != physics::RunOutcome::Completed) {
      throw std::runtime_error("bench network: the simulation of " + options.scene.string() + " stopped: " + report.message);
    }
    frames.x.push_back(sim.state().x);
    frames.v.push_back(sim.state().v);
  }
  log << "bench network: simulated " << scene.name << " at level " << options.level << " for " << double(count) / options.hz
      << " s (" << count << " frames, " << sim.stats().acceptedSteps << " steps) in "
      << std::chrono::duration<double>(Clock::now() - start).count() << " s\n";
  return frames;
}

// Drains `receiver` until it has applied `target` tile states or the patience runs out, then
// `sender` until it has every ack the receiver sent (or the same patience).
void settle(net::UdpSocket& receiverSocket, TileExchange& receiver, std::span<double> rx, std::span<double> rv,
            net::UdpSocket& senderSocket, TileExchange& sender, std::uint64_t target) {
  const auto deadline = Clock::now() + std::chrono::milliseconds(kNetworkPatienceMs);
  for (;;) {
    receiver.receive(rx, rv);
    if (receiver.counters().tilesApplied >= target || Clock::now() >= deadline) break;
    receiverSocket.wait(std::chrono::milliseconds(1));
  }
  for (;;) {
    sender.receive({}, {});
    if (sender.counters().acksReceived >= receiver.counters().acksSent || Clock::now() >= deadline) break;
    senderSocket.wait(std::chrono::milliseconds(1));
  }
}

Result run(const Case& c, const Frames& frames, const NetworkBenchOptions& options) {
  const protocol::TetraGrid grid(options.level);
  const protocol::TileTree tree(grid);
  const int depth = protocol::planningTileDepth(options.level);
  const std::size_t n = grid.distinctNodeCount();
  const auto key = *protocol::SessionKey::fromHex(std::string(64, '5'));

  net::ExchangeSettings settings;
  settings.session = 0x6e6574776f726b31ULL;  // any id: both ends agree
  settings.encoding = c.bits ? protocol::TileEncoding::Quantised : protocol::TileEncoding::Raw;
  settings.bits = c.bits.value_or(16);
  settings.delta = c.delta;
  settings.compress = c.compress;
  settings.merge = c.merge;
  settings.scale = frames.diagonal;
  net::ExchangeSettings senderSettings = settings, receiverSettings = settings;
  senderSettings.self = 1;
  receiverSettings.self = 2;

  net::UdpSocket senderSocket("127.0.0.1:0", "bench network"), receiverSocket("127.0.0.1:0", "bench network");
  TileExchange sender(senderSocket, tree, depth, key, senderSettings);
  TileExchange receiver(receiverSocket, tree, depth, key, receiverSettings);
  sender.setPeers({{2, receiverSocket.localEndpoint()}});
  receiver.setPeers({{1, senderSocket.localEndpoint()}});

  // The tiles under each coarsest tile together, and bursts of whole such groups, so that a
  // burst's send may merge them.
  std::vector<protocol::TileId> tiles;
  for (const auto& top : tree.tilesAtDepth(sender.mergeDepth())) {
    const auto under = tree.descendants(top, depth);
    tiles.insert(tiles.end(), under.begin(), under.end());
  }
  const std::size_t group = tree.descendants(tree.tilesAtDepth(sender.mergeDepth()).front(), depth).size();
  const std::size_t fields = c.withV() ? 2 : 1;
  const std::size_t burstTiles = std::max(group, std::size_t(kNetworkBurstDatagrams) / fields / group * group);
  std::vector<double> rx(n, 0.0), rv(c.withV() ? n : 0, 0.0);
  const std::span<const double> noV;
  Result result{c};
  std::uint64_t target = 0;
  for (std::size_t k = 0; k < frames.x.size(); ++k) {
    const std::vector<double>& x = frames.x[k];
    const std::span<const double> v = c.withV() ? std::span<const double>(frames.v[k]) : noV;
    const double time = double(k + 1) / options.hz;
    for (std::size_t first = 0; first < tiles.size(); first += burstTiles) {
      const std::size_t count = std::min(burstTiles, tiles.size() - first);
      sender.send(std::span(tiles).subspan(first, count), x, v, std::uint64_t(k + 1), time, TileExchange::Mode::Replicate);
      target += count * fields;
      settle(receiverSocket, receiver, rx, rv, senderSocket, sender, target);
    }
    for (std::size_t i = 0; i < n; ++i) result.maxError = std::max(result.maxError, std::abs(rx[i] - x[i]));
  }
  result.maxError /= frames.diagonal;

  const net::ExchangeCounters& s = sender.counters();
  const net::ExchangeCounters& r = receiver.counters();
  const double seconds = double(frames.x.size()) / options.hz;
  const auto mbps = [seconds](double bytes) { return bytes * 8 / seconds / 1e6; };
  const double dataBytes = double(s.bytesSent) + kIpUdpHeaderBytes * double(s.datagramsSent);
  const double ackBytes = double(r.bytesSent) + kIpUdpHeaderBytes * double(r.datagramsSent);
  const double datagrams = double(s.datagramsSent + r.datagramsSent);
  result.dataMbps = mbps(dataBytes);
  result.ackMbps = mbps(ackBytes);
  result.mbps = mbps(dataBytes + ackBytes);
  result.framingMbps = mbps(kFramingBytes * datagrams);
  result.datagramsPerFrame = datagrams / double(frames.x.size());
  result.bytesPerFrame = (dataBytes + ackBytes) / double(frames.x.size());
  result.keyFrames = s.keyFrames;
  result.deltas = s.deltas;
  result.raws = s.raws;
  result.coarse = s.coarse;
  result.sent = s.tilesSent;
  result.applied = r.tilesApplied;
  result.lost = result.sent > result.applied ? result.sent - result.applied : 0;
  return result;
}

nlohmann::json bitsJson(const std::optional<int>& bits) { return bits ? nlohmann::json(*bits) : nlohmann::json(nullptr); }

nlohmann::json summary(const std::optional<Result>& r) {
  if (!r) return nullptr;
  return {{"encoding", r->c.encoding}, {"bits", bitsJson(r->c.bits)}, {"delta", r->c.delta}, {"compress", r->c.compress},
          {"merge", r->c.merge},       {"mbps", r->mbps},               {"max_error", r->maxError}};
}

}  // namespace

bool NetworkBenchOptions::wants(std::string_view group) const { return std::find(cases.begin(), cases.end(), group) != cases.end(); }

int runNetworkBench(const NetworkBenchOptions& options, std::ostream& out, std::ostream& log) {
  checkOptions(options);
  if (!options.wants("bandwidth")) {
    runNetworkSessionBench(options, out, log);
    return 0;
  }
  const int count = int(std::lround(options.seconds * options.hz));
  const double seconds = double(count) / options.hz;
  const Frames frames = simulate(options, count, log);
  const protocol::TetraGrid grid(options.level);
  const std::size_t tiles = protocol::TileTree(grid).tilesAtDepth(protocol::planningTileDepth(options.level)).size();

  std::vector<Case> cases{{"raw", std::nullopt, false, false, false}, {"raw_xv", std::nullopt, false, false, false}};
  for (const int b : options.bits) cases.push_back({"quantised", b, true, true, true});
  cases.push_back({"quantised", kDeltaOffBits, false, true, true});
  cases.push_back({"quantised", kDeltaOffBits, true, false, true});
  cases.push_back({"quantised", kDeltaOffBits, true, true, false});

  std::vector<Result> results;
  for (const Case& c : cases) {
    const auto start = Clock::now();
    const Result r = run(c, frames, options);
    results.push_back(r);
    out << nlohmann::json{{"bench", "network"},
                          {"case", "bandwidth"},
                          {"level", options.level},
                          {"nodes", grid.distinctNodeCount()},
                          {"tiles", tiles},
                          {"hz", options.hz},
                          {"seconds", seconds},
                          {"frames", count},
                          {"encoding", c.encoding},
                          {"bits", bitsJson(c.bits)},
                          {"delta", c.delta},
                          {"compress", c.compress},
                          {"merge", c.merge},
                          {"mbps", r.mbps},
                          {"data_mbps", r.dataMbps},
                          {"ack_mbps", r.ackMbps},
                          {"framing_mbps", r.framingMbps},
                          {"counts", kCounts},
                          {"max_error", r.maxError},
                          {"datagrams_per_frame", r.datagramsPerFrame},
                          {"bytes_per_frame", r.bytesPerFrame},
                          {"key_frames", r.keyFrames},
                          {"deltas", r.deltas},
                          {"raws", r.raws},
                          {"coarse", r.coarse},
                          {"sent", r.sent},
                          {"applied", r.applied},
                          {"lost", r.lost},
                          {"meets_target", r.meetsTarget()}}
                .dump()
        << std::endl;
    log << "bench network: " << c.encoding << (c.bits ? " " + std::to_string(*c.bits) + " bits" : std::string())
        << (c.bits ? std::string(c.delta ? ", delta" : ", no delta") + (c.compress ? ", zstd" : ", no zstd") +
                         (c.merge ? ", coarse tiles" : ", plan tiles only")
                   : std::string())
        << ": " << r.mbps << " Mbit/s, max error " << r.maxError << (r.lost ? ", LOST " + std::to_string(r.lost) : std::string())
        << " (" << std::chrono::duration<double>(Clock::now() - start).count() << " s)\n";
  }

  std::optional<Result> best, bestWithinError;
  double rawMbps = 0, rawXvMbps = 0;
  for (const Result& r : results) {
    if (r.c.encoding == "raw") rawMbps = r.mbps;
    if (r.c.encoding == "raw_xv") rawXvMbps = r.mbps;
    if (r.meetsTarget() && (!best || r.mbps < best->mbps)) best = r;
    if (r.lost == 0 && r.maxError <= kNetworkTargetMaxError && (!bestWithinError || r.mbps < bestWithinError->mbps)) {
      bestWithinError = r;
    }
  }
  // Per tile and frame: a quantised datagram carrying no values at all, and its ack entry; for
  // the plan's tiles, and for the coarsest tiles replication may send.
  const double floorBytes = kFramingBytes + double(protocol::kTileBodyPrefixBytes + protocol::kQuantisedPrefixBytes) +
                            double(protocol::kAckEntryBytes);
  const protocol::TileTree tree(grid);
  const int planDepth = protocol::planningTileDepth(options.level);
  const std::size_t coarsest = tree.tilesAtDepth(net::mergeDepthOf(tree, planDepth)).size();
  const double planTileFloorMbps = floorBytes * double(tiles) * options.hz * 8 / 1e6;
  const double floorMbps = floorBytes * double(coarsest) * options.hz * 8 / 1e6;
  out << nlohmann::json{{"bench", "network"},
                        {"case", "bandwidth_target"},
                        {"level", options.level},
                        {"nodes", grid.distinctNodeCount()},
                        {"hz", options.hz},
                        {"mbps_target", kNetworkTargetMbps},
                        {"max_error_target", kNetworkTargetMaxError},
                        {"met", best.has_value()},
                        {"best", summary(best)},
                        {"best_within_error", summary(bestWithinError)},
                        {"raw_mbps", rawMbps},
                        {"raw_xv_mbps", rawXvMbps},
                        {"floor_mbps", floorMbps},
                        {"coarsest_tiles", coarsest},
                        {"plan_tile_floor_mbps", planTileFloorMbps},
                        {"paper_uncompressed_mbps", kPaperUncompressedMbps},
                        {"paper_nodes", kPaperNodes}}
              .dump()
      << std::endl;
  log << "bench network: target (<= " << kNetworkTargetMbps << " Mbit/s, max error <= " << kNetworkTargetMaxError << ") "
      << (best ? "met" : "not met") << "; framing floor " << floorMbps << " Mbit/s\n";
  runNetworkSessionBench(options, out, log);
  return 0;
}

}  // namespace membrane::bench
