// peer/net/tile_exchange.hpp: tile states between two exchanges over real UDP on 127.0.0.1.
// Raw is bit-exact; quantised replication stays within quantum/2 of the sender's values at
// every step, with deltas against acknowledged states only, so loss never corrupts a replica;
// strangers, other keys and replays are dropped and counted, and the replica is untouched.
#include "membrane/net/tile_exchange.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <optional>
#include <thread>
#include <vector>

namespace membrane::net {
namespace {

using protocol::PeerId;

constexpr int kLevel = 5;

protocol::SessionKey key(char fill) {
  return *protocol::SessionKey::fromHex(std::string(64, fill));
}

ExchangeSettings settings(PeerId self, protocol::TileEncoding encoding = protocol::TileEncoding::Quantised) {
  ExchangeSettings s;
  s.session = 0x0123456789abcdefULL;
  s.self = self;
  s.encoding = encoding;
  s.bits = 12;
  s.scale = 2 * std::sqrt(3.0);
  return s;
}

// A smooth field that moves with time, like a surface being poked.
std::vector<double> field(std::size_t n, double t, double phase) {
  std::vector<double> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = 0.05 * std::sin(1e-3 * double(i) * (1 + phase) + 7 * t);
  return out;
}

struct Pair {
  protocol::TetraGrid grid{kLevel};
  protocol::TileTree tree{grid};
  int depth = protocol::planningTileDepth(kLevel);
  UdpSocket socketA{"127.0.0.1:0"}, socketB{"127.0.0.1:0"};
  std::unique_ptr<FaultInjector> faults;
  std::unique_ptr<TileExchange> a, b;
  explicit Pair(protocol::TileEncoding encoding, std::optional<FaultConfig> fault = std::nullopt, bool merge = true) {
    if (fault) faults = std::make_unique<FaultInjector>(socketA, *fault);
    ExchangeSettings sa = settings(1, encoding), sb = settings(2, encoding);
    sa.merge = sb.merge = merge;
    a = std::make_unique<TileExchange>(socketA, tree, depth, key('a'), sa, faults.get());
    b = std::make_unique<TileExchange>(socketB, tree, depth, key('a'), sb);
    a->setPeers({{2, socketB.localEndpoint()}});
    b->setPeers({{1, socketA.localEndpoint()}});
  }
  std::size_t n() const { return grid.distinctNodeCount(); }
  // Receives on both sides until `until` holds or a second passes.
  template <class Done>
  void settle(std::vector<double>& x, std::vector<double>& v, Done until,
              std::chrono::milliseconds patience = std::chrono::milliseconds(1000)) {
    std::vector<double> none;
    const auto deadline = std::chrono::steady_clock::now() + patience;
    while (!until() && std::chrono::steady_clock::now() < deadline) {
      socketB.wait(std::chrono::milliseconds(2));
      b->receive(x, v);
      a->receive(none, none);  // acks
    }
  }
};

TEST(TileExchange, RawStatesArriveBitForBit) {
  Pair p(protocol::TileEncoding::Raw);
  const auto tiles = p.tree.tilesAtDepth(p.depth);
  std::vector<double> x = field(p.n(), 0.3, 0), v = field(p.n(), 0.7, 1);
  x[5] = -0.0;
  x[6] = 4.9e-324;  // a denormal
  p.a->send(tiles, x, v, 7, 0.125, TileExchange::Mode::Replicate);
  std::vector<double> rx(p.n(), 99.0), rv(p.n(), 99.0);
  p.settle(rx, rv, [&] { return p.b->counters().tilesApplied == 2 * tiles.size(); });
  ASSERT_EQ(p.b->counters().tilesApplied, 2 * tiles.size());
  for (std::size_t i = 0; i < p.n(); ++i) {
    ASSERT_EQ(std::memcmp(&rx[i], &x[i], sizeof(double)), 0) << i;
    ASSERT_EQ(std::memcmp(&rv[i], &v[i], sizeof(double)), 0) << i;
  }
  const auto latest = p.b->latest(tiles[3], protocol::Field::v);
  ASSERT_TRUE(latest);
  EXPECT_EQ(latest->sender, 1u);
  EXPECT_EQ(latest->step, 7u);
  EXPECT_EQ(latest->time, 0.125);
  EXPECT_EQ(p.a->counters().raws, 2 * tiles.size());
  EXPECT_EQ(p.b->counters().droppedTotal(), 0u);
}

// A step sent twice, as a quantised replica and as an exact (Reliable, raw) state: a lockstep
// peer replicates and sends ghosts at the same step. The exact values are the state whichever
// came first, and latest() says so; a quantised copy never replaces them.
TEST(TileExchange, AnExactStateOfAStepReplacesItsQuantisedCopyNeverTheReverse) {
  Pair p(protocol::TileEncoding::Quantised);
  const auto tiles = p.tree.tilesAtDepth(p.depth);
  std::vector<double> rx(p.n(), 0.0), none;
  const auto all = [&](std::uint64_t step, bool exact) {
    return [&, step, exact] {
      for (const auto& tile : tiles) {
        const auto held = p.b->latest(tile, protocol::Field::x);
        if (!held || held->step != step || held->exact != exact) return false;
      }
      return true;
    };
  };
  const auto bitForBit = [&](const std::vector<double>& x) {
    for (std::size_t i = 0; i < p.n(); ++i)
      if (std::memcmp(&rx[i], &x[i], sizeof(double)) != 0) return false;
    return true;
  };
  // Quantised first, then exact.
  const std::vector<double> x7 = field(p.n(), 0.2, 0);
  p.a->send(tiles, x7, none, 7, 0.2, TileExchange::Mode::Replicate);
  p.settle(rx, none, all(7, false));
  ASSERT_TRUE(all(7, false)());
  EXPECT_FALSE(bitForBit(x7)) << "a quantised replica is not bit for bit (else this test proves nothing)";
  p.a->send(tiles, x7, none, 7, 0.2, TileExchange::Mode::Reliable);
  p.settle(rx, none, all(7, true));
  ASSERT_TRUE(all(7, true)()) << "the exact state of step 7 was taken for stale";
  EXPECT_TRUE(bitForBit(x7));
  // Exact first, then quantised: the exact values stay.
  const std::vector<double> x8 = field(p.n(), 0.25, 0);
  p.a->send(tiles, x8, none, 8, 0.25, TileExchange::Mode::Reliable);
  p.settle(rx, none, all(8, true));
  ASSERT_TRUE(bitForBit(x8));
  const auto applied = p.b->counters().tilesApplied;
  p.a->send(tiles, x8, none, 8, 0.25, TileExchange::Mode::Replicate);
  p.settle(rx, none, [&] { return false; }, std::chrono::milliseconds(100));
  EXPECT_TRUE(all(8, true)());
  EXPECT_TRUE(bitForBit(x8));
  EXPECT_EQ(p.b->counters().tilesApplied, applied);
  // And replication goes on from there: a later quantised state lands within half a quantum.
  const std::vector<double> x9 = field(p.n(), 0.3, 0);
  p.a->send(tiles, x9, none, 9, 0.3, TileExchange::Mode::Replicate);
  p.settle(rx, none, all(9, false));
  ASSERT_TRUE(all(9, false)());
  for (std::size_t i = 0; i < p.n(); ++i) ASSERT_LE(std::abs(rx[i] - x9[i]), 0.5 * p.a->quantum() * (1 + 1e-9)) << i;
}

// Replication of a moving field over `steps` sends; returns the largest error seen after each
// settled step, in quanta.
double replicate(Pair& p, int steps, int lossySteps = 0) {
  const auto tiles = p.tree.tilesAtDepth(p.depth);
  std::vector<double> rx(p.n(), 0.0), none;
  double worst = 0;
  for (int step = 1; step <= steps; ++step) {
    if (p.faults) p.faults->setEnabled(step <= lossySteps);
    const std::vector<double> x = field(p.n(), step / 30.0, 0);
    p.a->send(tiles, x, none, std::uint64_t(step), step / 30.0, TileExchange::Mode::Replicate);
    const auto applied = p.b->counters().tilesApplied;
    p.settle(
        rx, none,
        [&] {
          for (const auto& tile : tiles) {
            const auto held = p.b->latest(tile, protocol::Field::x);
            if (!held || held->step != std::uint64_t(step)) return false;
          }
          return true;
        },
        std::chrono::milliseconds(step <= lossySteps ? 30 : 1000));
    (void)applied;
    if (step <= lossySteps) continue;  // some tiles are lost: the replica lags, not corrupt
    for (std::size_t i = 0; i < p.n(); ++i) worst = std::max(worst, std::abs(rx[i] - x[i]) / p.a->quantum());
  }
  return worst;
}

TEST(TileExchange, QuantisedReplicasStayWithinHalfAQuantumAndUseDeltas) {
  Pair p(protocol::TileEncoding::Quantised);
  const double worst = replicate(p, 12);
  EXPECT_LE(worst, 0.5 + 1e-9);
  EXPECT_GT(p.a->counters().deltas, p.a->counters().keyFrames) << "acks should turn key frames into deltas";
  EXPECT_GT(p.b->counters().acksSent, 0u);
  EXPECT_EQ(p.b->counters().missingBase, 0u);
  EXPECT_EQ(p.b->counters().droppedTotal(), 0u);
}

// Level 5: 32 plan tiles of 64 to 81 nodes, and the two roots (1,089 nodes each) are the
// coarsest tiles. A whole surface from one sender goes as 2 coarse datagrams a step, not 32.
TEST(TileExchange, AWholeSurfaceTravelsInCoarseTilesAndCostsLess) {
  Pair coarse(protocol::TileEncoding::Quantised), plain(protocol::TileEncoding::Quantised, std::nullopt, false);
  ASSERT_EQ(coarse.a->mergeDepth(), 0);
  ASSERT_EQ(plain.a->mergeDepth(), 0);  // the same tree: merging is what differs
  const double worst = replicate(coarse, 12), plainWorst = replicate(plain, 12);
  EXPECT_LE(worst, 0.5 + 1e-9);
  EXPECT_LE(plainWorst, 0.5 + 1e-9);
  const ExchangeCounters& c = coarse.a->counters();
  EXPECT_EQ(c.tilesSent, 12u * 32u);
  EXPECT_EQ(c.coarse, 12u * 2u);
  EXPECT_EQ(c.keyFrames + c.deltas, 12u * 2u);
  EXPECT_GT(c.deltas, c.keyFrames) << "coarse tiles are acknowledged and become delta bases";
  EXPECT_EQ(coarse.b->counters().tilesApplied, 12u * 32u);
  EXPECT_EQ(coarse.b->counters().missingBase, 0u);
  EXPECT_EQ(plain.a->counters().coarse, 0u);
  EXPECT_EQ(plain.a->counters().keyFrames + plain.a->counters().deltas, 12u * 32u);
  EXPECT_LT(c.bytesSent + coarse.b->counters().bytesSent, plain.a->counters().bytesSent + plain.b->counters().bytesSent);
  // What a takeover reads: the rate of change of a plan tile that came inside a coarse one.
  const auto tiles = coarse.tree.tilesAtDepth(coarse.depth);
  const auto rate = coarse.b->rateOfChange(tiles[5], protocol::Field::x);
  ASSERT_TRUE(rate);
  const auto& nodes = coarse.b->nodesOf(tiles[5]);
  const std::vector<double> x11 = field(coarse.n(), 11 / 30.0, 0), x12 = field(coarse.n(), 12 / 30.0, 0);
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    EXPECT_NEAR((*rate)[i], (x12[nodes[i]] - x11[nodes[i]]) * 30.0, coarse.a->quantum() * 30.0 + 1e-12) << i;
  }
}

// Only what is sent travels, coarse where a whole subtree is sent and plan tiles elsewhere; the
// sent set may change from step to step (bases are kept per tile, coarse or not) and the
// replica stays within half a quantum of every tile that was sent.
TEST(TileExchange, PartsOfCoarseTilesAndChangingSetsStayExact) {
  Pair p(protocol::TileEncoding::Quantised);
  const auto all = p.tree.tilesAtDepth(p.depth);
  const auto root0 = p.tree.descendants({0, 0, 0, 0}, p.depth), root1 = p.tree.descendants({1, 0, 0, 0}, p.depth);
  // Root 1 whole; of root 0, the first depth-1 quarter whole and two tiles of the second.
  std::vector<protocol::TileId> some(root1.begin(), root1.end());
  some.insert(some.end(), root0.begin(), root0.begin() + 6);
  std::vector<double> rx(p.n(), 0.0), none;
  for (int step = 1; step <= 9; ++step) {
    const std::vector<protocol::TileId>& sent = step % 3 == 2 ? some : all;
    const std::vector<double> x = field(p.n(), step / 30.0, 0);
    const auto before = p.a->counters();
    p.a->send(sent, x, none, std::uint64_t(step), step / 30.0, TileExchange::Mode::Replicate);
    const auto& after = p.a->counters();
    if (sent.size() == some.size()) {
      EXPECT_EQ(after.coarse - before.coarse, 2u) << "root 1 and the whole quarter of root 0";
      EXPECT_EQ(after.keyFrames + after.deltas - before.keyFrames - before.deltas, 4u) << "and 2 plan tiles alone";
    }
    p.settle(rx, none, [&] {
      for (const auto& tile : sent) {
        const auto held = p.b->latest(tile, protocol::Field::x);
        if (!held || held->step != std::uint64_t(step)) return false;
      }
      return true;
    });
    for (const auto& tile : sent) {
      for (const auto node : p.b->nodesOf(tile)) ASSERT_LE(std::abs(rx[node] - x[node]), p.a->quantum() / 2 + 1e-15) << step;
    }
    if (sent.size() == some.size()) {
      for (auto it = root0.begin() + 6; it != root0.end(); ++it) EXPECT_EQ(p.b->latest(*it, protocol::Field::x)->step, std::uint64_t(step - 1));
    }
  }
  EXPECT_EQ(p.b->counters().missingBase, 0u);
  EXPECT_EQ(p.b->counters().droppedTotal(), 0u);
  EXPECT_GT(p.a->counters().deltas, p.a->counters().keyFrames);
}

// The receiver's filter sees plan tiles, whatever carried them: a coarse datagram's tiles it
// skips are not written, and the coarse tile is still acknowledged (the next is a delta).
TEST(TileExchange, TheFilterJudgesEachPlanTileOfACoarseOne) {
  Pair p(protocol::TileEncoding::Quantised);
  const auto all = p.tree.tilesAtDepth(p.depth);
  std::vector<double> rx(p.n(), 0.0), none;
  const auto skipRoot0 = [](const TileArrival& state, protocol::Encoding) {
    return state.tile.root == 0 ? TileExchange::Verdict::Skip : TileExchange::Verdict::Apply;
  };
  for (int step = 1; step <= 3; ++step) {
    const std::vector<double> x = field(p.n(), step / 30.0, 0);
    p.a->send(all, x, none, std::uint64_t(step), step / 30.0, TileExchange::Mode::Replicate);
    const auto arrived = [&] {
      for (const auto& tile : all) {
        const auto held = p.b->latest(tile, protocol::Field::x);
        if (tile.root == 1 && (!held || held->step != std::uint64_t(step))) return false;
      }
      return p.b->counters().datagramsReceived >= std::uint64_t(2 * step) && p.a->counters().acksReceived == p.b->counters().acksSent;
    };
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    while (!arrived() && std::chrono::steady_clock::now() < deadline) {
      p.socketB.wait(std::chrono::milliseconds(2));
      p.b->receive(rx, none, skipRoot0);
      p.a->receive(none, none);
    }
    for (const auto& tile : all) {
      const bool skipped = tile.root == 0;
      EXPECT_EQ(p.b->latest(tile, protocol::Field::x).has_value(), !skipped);
      for (const auto node : p.b->nodesOf(tile)) {
        if (skipped) ASSERT_EQ(rx[node], 0.0);
        else ASSERT_LE(std::abs(rx[node] - x[node]), p.a->quantum() / 2 + 1e-15);
      }
    }
  }
  EXPECT_EQ(p.b->counters().tilesApplied, 3u * 16u);
  EXPECT_EQ(p.a->counters().deltas, 4u) << "both roots as deltas after the first step";
}

// A coarse tile that fits no datagram (noise of 41-bit integers: 6 bytes a value, zstd cannot
// help) goes as its children, down to the plan's tiles, and nothing of the failed attempts
// reaches the wire or the counters.
TEST(TileExchange, ACoarseTileThatDoesNotFitGoesAsItsChildren) {
  Pair p(protocol::TileEncoding::Quantised);
  ExchangeSettings wide = settings(1);
  wide.bits = 32;
  wide.scale = 1e-3;  // quantum 2.3e-13: |q_i| up to 2^41
  UdpSocket socket("127.0.0.1:0");
  TileExchange sender(socket, p.tree, p.depth, key('a'), wide);
  sender.setPeers({{2, p.socketB.localEndpoint()}});
  p.b->setPeers({{1, socket.localEndpoint()}});
  const auto all = p.tree.tilesAtDepth(p.depth);
  std::vector<double> x(p.n()), rx(p.n(), 0.0), none;
  std::uint64_t state = 12345;
  for (double& value : x) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    value = double(state >> 11) * 0x1.0p-53 - 0.5;
  }
  sender.send(all, x, none, 1, 0.0, TileExchange::Mode::Replicate);
  EXPECT_EQ(sender.counters().coarse, 0u);
  EXPECT_EQ(sender.counters().datagramsSent, all.size());
  EXPECT_EQ(sender.counters().keyFrames, all.size());
  EXPECT_EQ(sender.counters().encodeFailures, 0u);
  p.settle(rx, none, [&] { return p.b->counters().tilesApplied == all.size(); });
  ASSERT_EQ(p.b->counters().tilesApplied, all.size());
  EXPECT_EQ(p.b->counters().replays, 0u) << "a failed attempt must not spend counters out of order";
  for (std::size_t i = 0; i < p.n(); ++i) ASSERT_LE(std::abs(rx[i] - x[i]), sender.quantum() / 2 * (1 + 1e-9)) << i;
}

// A coarse tile must be quantised and carry exactly the nodes under it.
TEST(TileExchange, MalformedCoarseTilesAreDropped) {
  Pair p(protocol::TileEncoding::Quantised);
  UdpSocket socket("127.0.0.1:0");
  p.b->setPeers({{1, socket.localEndpoint()}});
  const protocol::TileId root{0, 0, 0, 0};
  std::vector<double> rx(p.n(), 0.0), none;
  std::uint64_t counter = 0;
  const auto sendPayload = [&](protocol::TilePayload payload) {
    protocol::Packet packet;
    packet.header.session = settings(1).session;
    packet.header.sender = 1;
    packet.header.counter = ++counter;
    packet.header.step = counter;
    packet.body = std::move(payload);
    const auto datagram = protocol::encodePacket(key('a'), packet);
    ASSERT_TRUE(datagram);
    socket.sendTo(p.socketB.localEndpoint(), *datagram);
  };
  // One value short of the root's nodes; a raw coarse tile (of any count).
  const std::size_t nodes = p.tree.ownedNodeCount(root);
  sendPayload(*protocol::quantise(root, protocol::Field::x, std::vector<double>(nodes - 1, 0.1), {12, 1.0, std::nullopt}));
  sendPayload(protocol::TilePayload{root, protocol::Field::x, protocol::Encoding::raw, std::vector<double>(100, 0.1), {}, {}});
  p.settle(rx, none, [&] { return p.b->counters().datagramsReceived >= 2; });
  EXPECT_EQ(p.b->counters().dropped[std::size_t(protocol::DropReason::countOutOfRange)], 2u);
  EXPECT_EQ(p.b->counters().tilesApplied, 0u);
  EXPECT_TRUE(std::all_of(rx.begin(), rx.end(), [](double value) { return value == 0; }));
  // The control: the right count is taken, every tile under it written.
  sendPayload(*protocol::quantise(root, protocol::Field::x, std::vector<double>(nodes, 0.1), {12, 1.0, std::nullopt}));
  p.settle(rx, none, [&] { return p.b->counters().tilesApplied >= 16; });
  EXPECT_EQ(p.b->counters().tilesApplied, 16u);
}

TEST(TileExchange, LossNeverCorruptsAReplicaAndRecoveryIsImmediate) {
  FaultConfig lossy;
  lossy.loss = 0.2;
  lossy.seed = 11;
  Pair p(protocol::TileEncoding::Quantised, lossy);
  const double worst = replicate(p, 16, 8);
  EXPECT_LE(worst, 0.5 + 1e-9) << "after the loss stops, every tile is within half a quantum at once";
  EXPECT_GT(p.faults->counters().dropped, 0u);
  EXPECT_EQ(p.b->counters().droppedTotal(), 0u);
}

// A Reliable state whose first copy was lost is taken when its retransmission comes, however
// many datagrams its sender sent meanwhile: each retransmission is sealed under a new counter,
// so the receiver's replay window never refuses it as too old (the same bytes again were
// refused, and acknowledged unread: a lockstep peer then waited for that ghost forever).
TEST(TileExchange, ARetransmissionAfterTheReplayWindowIsStillTaken) {
  FaultConfig lose;
  lose.loss = 1.0;
  Pair p(protocol::TileEncoding::Raw, lose);
  const auto tiles = p.tree.tilesAtDepth(p.depth);
  const std::vector<double> x = field(p.n(), 0.1, 0), v = field(p.n(), 0.2, 1);
  p.faults->setEnabled(true);
  p.a->send(std::span(tiles).first(1), x, v, 5, 0.05, TileExchange::Mode::Reliable);
  p.faults->setEnabled(false);
  ASSERT_EQ(p.a->unacknowledged(), 2u);  // the tile's x and v, both lost

  std::vector<double> rx(p.n(), 0.0), rv(p.n(), 0.0);
  const std::vector<protocol::TileId> others(tiles.begin() + 1, tiles.end());
  std::uint64_t sent = 0;
  for (std::uint64_t step = 6; sent <= protocol::ReplayWindow::kReplayWindow; ++step) {
    p.a->send(others, x, {}, step, 0.01 * double(step), TileExchange::Mode::Replicate);
    sent += others.size();
    p.settle(rx, rv, [&] { return p.b->counters().tilesApplied >= sent; });
  }
  ASSERT_EQ(p.b->counters().tilesApplied, sent);

  EXPECT_EQ(p.a->retransmit(std::chrono::milliseconds(0)), 2u);
  p.settle(rx, rv, [&] { return p.a->unacknowledged() == 0; });
  EXPECT_EQ(p.a->unacknowledged(), 0u);
  for (const protocol::Field field : {protocol::Field::x, protocol::Field::v}) {
    const auto held = p.b->latest(tiles[0], field);
    ASSERT_TRUE(held);
    EXPECT_EQ(held->step, 5u);
  }
  for (const auto node : p.tree.ownedNodes(tiles[0])) {
    EXPECT_EQ(rx[node], x[node]);
    EXPECT_EQ(rv[node], v[node]);
  }
  EXPECT_EQ(p.b->counters().replays, 0u);
}

TEST(TileExchange, StrangersOtherKeysAndReplaysAreDroppedAndCounted) {
  Pair p(protocol::TileEncoding::Raw);
  const auto tiles = p.tree.tilesAtDepth(p.depth);
  std::vector<double> x = field(p.n(), 0.1, 0), none;
  std::vector<double> rx(p.n(), 0.0);

  // Another key: unauthenticated.
  UdpSocket socketC("127.0.0.1:0");
  TileExchange forger(socketC, p.tree, p.depth, key('b'), settings(1, protocol::TileEncoding::Raw));
  forger.setPeers({{2, p.socketB.localEndpoint()}});
  forger.send({tiles.data(), 1}, x, none, 1, 0, TileExchange::Mode::Raw);
  // The right key, a peer B does not list: a stranger.
  TileExchange stranger(socketC, p.tree, p.depth, key('a'), settings(3, protocol::TileEncoding::Raw));
  stranger.setPeers({{2, p.socketB.localEndpoint()}});
  stranger.send({tiles.data(), 1}, x, none, 1, 0, TileExchange::Mode::Raw);
  p.settle(rx, none, [&] { return p.b->counters().datagramsReceived >= 2; });
  EXPECT_EQ(p.b->counters().dropped[std::size_t(protocol::DropReason::unauthenticated)], 1u);
  EXPECT_EQ(p.b->counters().strangers, 1u);
  EXPECT_EQ(p.b->counters().tilesApplied, 0u);
  EXPECT_TRUE(std::all_of(rx.begin(), rx.end(), [](double value) { return value == 0; }));

  // A replay: the same datagram twice, captured on its way out.
  std::vector<std::vector<std::byte>> captured;
  FaultInjector recorder([&](const UdpEndpoint& to, std::span<const std::byte> bytes) {
    captured.emplace_back(bytes.begin(), bytes.end());
    p.socketA.sendTo(to, bytes);
  });
  TileExchange recorded(p.socketA, p.tree, p.depth, key('a'), settings(1, protocol::TileEncoding::Raw), &recorder);
  recorded.setPeers({{2, p.socketB.localEndpoint()}});
  recorded.send({tiles.data(), 1}, x, none, 1, 0, TileExchange::Mode::Raw);
  ASSERT_EQ(captured.size(), 1u);
  p.socketA.sendTo(p.socketB.localEndpoint(), captured[0]);
  p.settle(rx, none, [&] { return p.b->counters().replays >= 1; });
  EXPECT_EQ(p.b->counters().tilesApplied, 1u);
  EXPECT_EQ(p.b->counters().replays, 1u);

  // Garbage of every small length: dropped, never thrown.
  for (std::size_t length = 0; length < 64; ++length) {
    const std::vector<std::byte> junk(length, std::byte{0x5a});
    p.socketA.sendTo(p.socketB.localEndpoint(), junk);
  }
  p.settle(rx, none, [&] { return p.b->counters().datagramsReceived >= 2 + 2 + 64; });
  EXPECT_GE(p.b->counters().droppedTotal(), 64u);
  EXPECT_EQ(p.b->counters().tilesApplied, 1u);
}

// One address floods past the receiver's datagrams-per-second: what is over the limit is dropped
// before it is decoded and counted, and a genuine peer on another address gets its tiles through.
TEST(TileExchange, AFloodFromOneAddressIsDroppedUndecodedAndThePeerGetsThrough) {
  protocol::TetraGrid grid{kLevel};
  protocol::TileTree tree{grid};
  const int depth = protocol::planningTileDepth(kLevel);
  UdpSocket socketA{"127.0.0.1:0"}, socketB{"127.0.0.1:0"}, flooder{"127.0.0.1:0"};
  ExchangeSettings sb = settings(2, protocol::TileEncoding::Raw);
  sb.maxDatagramsPerSecond = 50;
  TileExchange a(socketA, tree, depth, key('a'), settings(1, protocol::TileEncoding::Raw));
  TileExchange b(socketB, tree, depth, key('a'), sb);
  a.setPeers({{2, socketB.localEndpoint()}});
  b.setPeers({{1, socketA.localEndpoint()}});
  const std::vector<std::byte> junk(300, std::byte{0x5a});
  for (int i = 0; i < 200; ++i) flooder.sendTo(socketB.localEndpoint(), junk);
  const auto tiles = tree.tilesAtDepth(depth);
  std::vector<double> x = field(grid.distinctNodeCount(), 0.1, 0), none, rx(grid.distinctNodeCount(), 0.0);
  a.send({tiles.data(), 1}, x, none, 1, 0, TileExchange::Mode::Raw);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (b.counters().datagramsReceived < 201 && std::chrono::steady_clock::now() < deadline) {
    socketB.wait(std::chrono::milliseconds(2));
    b.receive(rx, none);
  }
  ASSERT_EQ(b.counters().datagramsReceived, 201u);
  // The flood's first second (50) was decoded and refused; the rest never were. Its last
  // datagrams may have come a few ms after its first: a token or two more.
  EXPECT_GE(b.counters().rateLimited, 140u);
  EXPECT_LE(b.counters().rateLimited, 150u);
  EXPECT_EQ(b.counters().droppedTotal() + b.counters().rateLimited, 200u);
  EXPECT_EQ(b.counters().tilesApplied, 1u);
}

}  // namespace
}  // namespace membrane::net
