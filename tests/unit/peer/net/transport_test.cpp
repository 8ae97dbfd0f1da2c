// peer/net: UdpSocket over real sockets on loopback, FaultInjector on an injected clock (its
// statistics checked against binomial 5-sigma bounds with fixed seeds), and the --faults parser.

#include <gtest/gtest.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/udp.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <map>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "membrane/net/fault_injector.hpp"
#include "membrane/net/udp_socket.hpp"

namespace {

namespace net = membrane::net;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using Bytes = std::vector<std::byte>;

Bytes pattern(std::size_t size, unsigned salt) {
  Bytes bytes(size);
  for (std::size_t i = 0; i < size; ++i) bytes[i] = std::byte((i * 31 + salt * 7 + (i >> 8)) & 0xFF);
  return bytes;
}

struct Received {
  net::UdpEndpoint from;
  Bytes bytes;
};

/// Waits (up to `patience` in all) until `count` datagrams have been read from `socket`.
std::vector<Received> receiveCount(net::UdpSocket& socket, std::size_t count, Clock::duration patience = 2s) {
  std::vector<Received> got;
  const auto deadline = Clock::now() + patience;
  while (got.size() < count && Clock::now() < deadline) {
    socket.wait(deadline - Clock::now());
    socket.receive([&](const net::UdpEndpoint& from, std::span<const std::byte> bytes) {
      got.push_back({from, Bytes(bytes.begin(), bytes.end())});
    });
  }
  return got;
}

std::string bindError(const std::string& hostPort) {
  try {
    net::UdpSocket socket(hostPort);
  } catch (const std::exception& error) {
    return error.what();
  }
  return "(no error)";
}

// ---------------------------------------------------------------------------------------------
// UdpSocket

TEST(UdpSocket, PortZeroBindsAFreePort) {
  net::UdpSocket a("127.0.0.1:0");
  net::UdpSocket b("127.0.0.1:0");
  EXPECT_NE(a.localEndpoint().port(), 0);
  EXPECT_NE(a.localEndpoint().port(), b.localEndpoint().port());
  EXPECT_EQ(a.localEndpoint().address().to_string(), "127.0.0.1");
}

TEST(UdpSocket, ExchangesDatagramsOf1And600And1200BytesByteExactly) {
  net::UdpSocket a("127.0.0.1:0");
  net::UdpSocket b("127.0.0.1:0");
  const std::vector<std::size_t> sizes = {1, 600, 1200};
  std::size_t total = 0;
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    const Bytes there = pattern(sizes[i], unsigned(i));
    ASSERT_FALSE(a.sendTo(b.localEndpoint(), there));
    const auto got = receiveCount(b, 1);
    ASSERT_EQ(got.size(), 1u) << sizes[i] << " bytes";
    EXPECT_EQ(got[0].bytes, there);
    EXPECT_EQ(got[0].from, a.localEndpoint());

    const Bytes back = pattern(sizes[i], unsigned(i + 100));  // and the other way
    ASSERT_FALSE(b.sendTo(got[0].from, back));
    const auto reply = receiveCount(a, 1);
    ASSERT_EQ(reply.size(), 1u);
    EXPECT_EQ(reply[0].bytes, back);
    total += sizes[i];
  }
  EXPECT_EQ(a.counters().datagramsSent, 3u);
  EXPECT_EQ(a.counters().bytesSent, total);
  EXPECT_EQ(b.counters().datagramsReceived, 3u);
  EXPECT_EQ(b.counters().bytesReceived, total);
  EXPECT_EQ(a.counters().sendErrors + a.counters().oversizeRefused + b.counters().oversizeDropped, 0u);
  EXPECT_FALSE(a.lastFault());
}

TEST(UdpSocket, ExchangesOverIpv6Loopback) {
  std::optional<net::UdpSocket> a, b;
  try {
    a.emplace("[::1]:0");
    b.emplace("[::1]:0");
  } catch (const std::runtime_error& error) {
    GTEST_SKIP() << "no IPv6 loopback here: " << error.what();
  }
  EXPECT_TRUE(a->localEndpoint().address().is_v6());
  const Bytes bytes = pattern(1200, 3);
  ASSERT_FALSE(a->sendTo(b->localEndpoint(), bytes));
  const auto got = receiveCount(*b, 1);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].bytes, bytes);
  EXPECT_EQ(got[0].from, a->localEndpoint());
}

TEST(UdpSocket, Refuses1201BytesAtSend) {
  net::UdpSocket a("127.0.0.1:0");
  net::UdpSocket b("127.0.0.1:0");
  const auto ec = a.sendTo(b.localEndpoint(), pattern(net::kMaxDatagram + 1, 1));
  EXPECT_EQ(ec, std::make_error_code(std::errc::message_size));
  EXPECT_EQ(a.counters().oversizeRefused, 1u);
  EXPECT_EQ(a.counters().datagramsSent, 0u);
  EXPECT_EQ(a.counters().sendErrors, 0u);
  ASSERT_TRUE(a.lastFault());
  EXPECT_STREQ(a.lastFault()->what, "send");
  EXPECT_FALSE(b.wait(100ms)) << "nothing may have been sent";
}

TEST(UdpSocket, DropsAndCountsAnOversizeDatagramReceived) {
  net::UdpSocket b("127.0.0.1:0");
  boost::asio::io_context io;
  boost::asio::ip::udp::socket raw(io, boost::asio::ip::udp::endpoint(boost::asio::ip::make_address("127.0.0.1"), 0));
  const Bytes over = pattern(net::kMaxDatagram + 1, 1), far = pattern(4000, 2), fine = pattern(10, 3);
  raw.send_to(boost::asio::buffer(over), b.localEndpoint());
  raw.send_to(boost::asio::buffer(far), b.localEndpoint());
  raw.send_to(boost::asio::buffer(fine), b.localEndpoint());
  const auto got = receiveCount(b, 1);  // loopback keeps order: both oversize ones come first
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].bytes, fine);
  EXPECT_EQ(b.counters().oversizeDropped, 2u);
  EXPECT_EQ(b.counters().datagramsReceived, 1u);
  EXPECT_EQ(b.counters().bytesReceived, 10u);
}

TEST(UdpSocket, BindingAPortInUseThrowsNamingIt) {
  net::UdpSocket a("127.0.0.1:0");
  const std::string taken = "127.0.0.1:" + std::to_string(a.localEndpoint().port());
  EXPECT_EQ(bindError(taken), "--udp " + taken + ": address already in use");
  try {
    net::UdpSocket again(taken, "peer 2 --udp");
    ADD_FAILURE() << "bound a port in use";
  } catch (const std::runtime_error& error) {
    EXPECT_EQ(std::string(error.what()), "peer 2 --udp " + taken + ": address already in use");
  }
}

TEST(UdpSocket, BadAddressesThrowNamingThem) {
  for (const std::string text : {"localhost:9000", "127.0.0.1", "127.0.0.1:65536", "::1:9000", "[127.0.0.1]:9"}) {
    try {
      net::UdpSocket socket(text);
      ADD_FAILURE() << text << " was accepted";
    } catch (const std::invalid_argument& error) {
      EXPECT_EQ(std::string(error.what()).rfind("--udp " + text + ": not HOST:PORT", 0), 0u) << error.what();
    }
  }
  // A well-formed address this machine does not have (TEST-NET-1, RFC 5737): refused by bind.
  EXPECT_EQ(bindError("192.0.2.1:0"), "--udp 192.0.2.1:0: cannot assign requested address");
}

TEST(UdpSocket, WaitTimesOutAndReturnsOnArrival) {
  net::UdpSocket a("127.0.0.1:0");
  net::UdpSocket b("127.0.0.1:0");
  auto start = Clock::now();
  EXPECT_FALSE(b.wait(60ms));
  EXPECT_GE(Clock::now() - start, 60ms);
  EXPECT_FALSE(b.wait(0ms));
  EXPECT_FALSE(b.wait(-5ms));

  // A datagram that arrives while wait sleeps wakes it long before its timeout.
  const Bytes bytes = pattern(64, 9);
  start = Clock::now();
  std::thread sender([&] {
    std::this_thread::sleep_for(50ms);
    a.sendTo(b.localEndpoint(), bytes);
  });
  const bool woke = b.wait(10s);
  const auto waited = Clock::now() - start;
  sender.join();
  EXPECT_TRUE(woke);
  EXPECT_LT(waited, 5s);
  EXPECT_TRUE(b.wait(0ms)) << "still pending until received";
  EXPECT_TRUE(b.wait(Clock::duration::max())) << "the longest timeout overflows nothing";
  EXPECT_EQ(receiveCount(b, 1).size(), 1u);
  EXPECT_FALSE(b.wait(0ms));
}

TEST(UdpSocket, SendingToAClosedPortIsCountedNeverThrown) {
  net::UdpSocket a("127.0.0.1:0");
  net::UdpEndpoint closed;
  {
    net::UdpSocket gone("127.0.0.1:0");
    closed = gone.localEndpoint();
  }
  const Bytes bytes = pattern(100, 4);
  for (int i = 0; i < 5; ++i) {
    a.sendTo(closed, bytes);  // Linux reports ICMP "port unreachable" to unconnected sockets only with IP_RECVERR
    a.receive([](const net::UdpEndpoint&, std::span<const std::byte>) {});
  }
  EXPECT_EQ(a.counters().datagramsSent + a.counters().sendErrors, 5u);
  // The socket still works.
  net::UdpSocket b("127.0.0.1:0");
  ASSERT_FALSE(a.sendTo(b.localEndpoint(), bytes));
  EXPECT_EQ(receiveCount(b, 1).size(), 1u);
}

TEST(UdpSocket, EndpointsFromText) {
  const auto v4 = net::parseUdpEndpoint("127.0.0.1:9000");
  ASSERT_TRUE(v4);
  EXPECT_EQ(v4->address().to_string(), "127.0.0.1");
  EXPECT_EQ(v4->port(), 9000);
  const auto v6 = net::parseUdpEndpoint("[::1]:9001");
  ASSERT_TRUE(v6);
  EXPECT_TRUE(v6->address().is_v6());
  EXPECT_EQ(v6->port(), 9001);
  EXPECT_FALSE(net::parseUdpEndpoint("example.org:9000"));
  EXPECT_FALSE(net::parseUdpEndpoint("[fe80::1%no-such-interface-here]:9000"));
  const auto zoned = net::parseUdpEndpoint("[fe80::1%lo]:9000");
  ASSERT_TRUE(zoned);
  EXPECT_NE(zoned->address().to_v6().scope_id(), 0u);
  EXPECT_EQ(net::parseUdpEndpoint("[fe80::1%7]:9000")->address().to_v6().scope_id(), 7u);
}

// ---------------------------------------------------------------------------------------------
// FaultInjector on an injected clock. Each datagram carries its index in 8 bytes.

Bytes numbered(std::uint64_t index) {
  Bytes bytes(8);
  std::memcpy(bytes.data(), &index, 8);
  return bytes;
}

std::uint64_t numberOf(std::span<const std::byte> bytes) {
  std::uint64_t index = 0;
  std::memcpy(&index, bytes.data(), 8);
  return index;
}

/// A sink that records what arrives and when (the test's clock, `now`).
struct Recorder {
  Clock::time_point now{};
  std::vector<std::uint64_t> indices;
  std::vector<Clock::duration> times;  // since `start`
  Clock::time_point start{};
  net::FaultInjector::Sink sink() {
    return [this](const net::UdpEndpoint&, std::span<const std::byte> bytes) {
      indices.push_back(numberOf(bytes));
      times.push_back(now - start);
    };
  }
};

const net::UdpEndpoint kTo(boost::asio::ip::make_address("127.0.0.1"), 9);

/// |observed - n p| within five binomial standard deviations.
void expectBinomial(std::uint64_t observed, std::uint64_t n, double p, const char* what) {
  const double mean = double(n) * p, sigma = std::sqrt(double(n) * p * (1 - p));
  EXPECT_LE(std::abs(double(observed) - mean), 5 * sigma)
      << what << ": " << observed << " of " << n << ", expected " << mean << " +- " << 5 * sigma;
}

/// Sends indices 0..n-1 at `start` + i * `spacing`, then pumps at each due time until empty.
void drive(net::FaultInjector& injector, Recorder& recorder, std::uint64_t n, Clock::duration spacing) {
  for (std::uint64_t i = 0; i < n; ++i) {
    const auto at = recorder.start + i * spacing;
    while (injector.nextDue() && *injector.nextDue() <= at) {  // deliver what falls due before it
      recorder.now = *injector.nextDue();
      injector.pump(recorder.now);
    }
    recorder.now = at;
    injector.send(kTo, numbered(i), at);
  }
  while (const auto due = injector.nextDue()) {
    recorder.now = std::max(recorder.now, *due);
    injector.pump(recorder.now);
  }
}

TEST(FaultInjector, PassThroughHandsTheCallersBytesStraightToTheSink) {
  const Bytes bytes = numbered(42);
  const std::byte* seen = nullptr;
  net::FaultInjector injector([&](const net::UdpEndpoint&, std::span<const std::byte> got) { seen = got.data(); });
  EXPECT_FALSE(injector.config().faulty());
  injector.send(kTo, bytes, Clock::time_point{});
  EXPECT_EQ(seen, bytes.data()) << "delivered within send, not copied";
  EXPECT_EQ(injector.pending(), 0u);
  EXPECT_FALSE(injector.nextDue());
  EXPECT_EQ(injector.counters().forwarded, 1u);
}

TEST(FaultInjector, LossRateWithinFiveSigmaOver20000Datagrams) {
  constexpr std::uint64_t n = 20000;
  for (const double loss : {0.01, 0.1, 0.3}) {
    Recorder recorder;
    net::FaultInjector injector(recorder.sink(), net::FaultConfig{.loss = loss, .seed = 7});
    drive(injector, recorder, n, 1ms);
    const auto& c = injector.counters();
    expectBinomial(c.dropped, n, loss, "dropped");
    EXPECT_EQ(recorder.indices.size() + c.dropped, n);
    EXPECT_TRUE(std::is_sorted(recorder.indices.begin(), recorder.indices.end())) << "loss alone keeps order";
    EXPECT_EQ(std::adjacent_find(recorder.indices.begin(), recorder.indices.end()), recorder.indices.end());
    EXPECT_EQ(c.duplicated + c.reordered + c.delayed, 0u);
  }
}

TEST(FaultInjector, DuplicationRateWithinFiveSigmaOver20000Datagrams) {
  constexpr std::uint64_t n = 20000;
  Recorder recorder;
  net::FaultInjector injector(recorder.sink(), net::FaultConfig{.duplication = 0.05, .seed = 7});
  drive(injector, recorder, n, 1ms);
  const auto& c = injector.counters();
  expectBinomial(c.duplicated, n, 0.05, "duplicated");
  EXPECT_EQ(recorder.indices.size(), n + c.duplicated);
  std::map<std::uint64_t, int> copies;
  for (const auto index : recorder.indices) ++copies[index];
  EXPECT_EQ(copies.size(), n) << "nothing lost";
  std::uint64_t doubled = 0;
  for (const auto& [index, count] : copies) {
    EXPECT_LE(count, 2) << index;
    doubled += count == 2;
  }
  EXPECT_EQ(doubled, c.duplicated);
}

TEST(FaultInjector, TheSameSeedDrawsTheSameFaults) {
  const net::FaultConfig config{.loss = 0.1, .duplication = 0.05, .reordering = 0.05, .delay = 5ms, .jitter = 3ms};
  auto run = [&](std::uint64_t seed) {
    Recorder recorder;
    auto seeded = config;
    seeded.seed = seed;
    net::FaultInjector injector(recorder.sink(), seeded);
    drive(injector, recorder, 2000, 1ms);
    return std::make_pair(recorder.indices, recorder.times);
  };
  EXPECT_EQ(run(7), run(7));
  EXPECT_NE(run(7), run(8));
}

TEST(FaultInjector, DelayIsNeverShorterThanConfiguredAndKeepsOrder) {
  Recorder recorder;
  net::FaultInjector injector(recorder.sink(), net::FaultConfig{.delay = 50ms});
  recorder.start = Clock::time_point{} + 1h;
  injector.send(kTo, numbered(0), recorder.start);
  EXPECT_EQ(injector.nextDue(), recorder.start + 50ms) << "the loop learns when to wake";
  EXPECT_EQ(injector.pump(recorder.start + 49ms), 0u);
  EXPECT_EQ(injector.pump(recorder.start + 50ms), 1u);

  recorder = Recorder{};
  net::FaultInjector spaced(recorder.sink(), net::FaultConfig{.delay = 50ms});
  drive(spaced, recorder, 1000, 1ms);
  ASSERT_EQ(recorder.indices.size(), 1000u);
  for (std::size_t i = 0; i < 1000; ++i) {
    EXPECT_EQ(recorder.indices[i], i);
    EXPECT_EQ(recorder.times[i] - std::chrono::milliseconds(i), 50ms) << i;
  }
  EXPECT_EQ(spaced.counters().delayed, 1000u);
}

/// Latencies of n datagrams all sent at one instant.
std::vector<double> latenciesMs(const net::FaultConfig& config, std::uint64_t n) {
  Recorder recorder;
  net::FaultInjector injector(recorder.sink(), config);
  drive(injector, recorder, n, 0ms);
  EXPECT_EQ(recorder.indices.size(), n);
  std::vector<double> ms;
  for (const auto t : recorder.times) ms.push_back(std::chrono::duration<double, std::milli>(t).count());
  return ms;
}

TEST(FaultInjector, UniformJitterSpreadsOverDelayPlusOrMinusJitter) {
  constexpr std::uint64_t n = 20000;
  const auto ms = latenciesMs(net::FaultConfig{.delay = 50ms, .jitter = 20ms, .seed = 7}, n);
  const auto [lo, hi] = std::minmax_element(ms.begin(), ms.end());
  EXPECT_GE(*lo, 30.0);
  EXPECT_LE(*hi, 70.0);
  EXPECT_LT(*lo, 30.1);  // the whole range is reached
  EXPECT_GT(*hi, 69.9);
  double mean = 0;
  for (const double x : ms) mean += x / double(n);
  EXPECT_NEAR(mean, 50.0, 5 * 20.0 / std::sqrt(3.0 * double(n)));
}

TEST(FaultInjector, NormalJitterHasItsDeviationAndNeverANegativeDelay) {
  constexpr std::uint64_t n = 20000;
  const auto wide =
      latenciesMs(net::FaultConfig{.delay = 100ms, .jitter = 10ms, .distribution = net::JitterDistribution::normal}, n);
  double mean = 0, square = 0;
  for (const double x : wide) mean += x / double(n);
  for (const double x : wide) square += (x - mean) * (x - mean) / double(n - 1);
  EXPECT_NEAR(mean, 100.0, 5 * 10.0 / std::sqrt(double(n)));
  EXPECT_NEAR(std::sqrt(square), 10.0, 5 * 10.0 / std::sqrt(2.0 * double(n)));

  // delay 10 ms, jitter 20 ms: P(10 + 20 Z < 0) = P(Z < -0.5) = 0.3085 are sent at once, none earlier.
  const auto clipped =
      latenciesMs(net::FaultConfig{.delay = 10ms, .jitter = 20ms, .distribution = net::JitterDistribution::normal}, n);
  EXPECT_GE(*std::min_element(clipped.begin(), clipped.end()), 0.0);
  const auto atOnce = std::uint64_t(std::count(clipped.begin(), clipped.end(), 0.0));
  expectBinomial(atOnce, n, 0.3085375387, "sent at once");
}

TEST(FaultInjector, ReorderingIsObservedAndNothingIsLost) {
  constexpr std::uint64_t n = 20000;
  Recorder recorder;
  net::FaultInjector injector(recorder.sink(), net::FaultConfig{.reordering = 0.05, .seed = 7});
  drive(injector, recorder, n, 1ms);
  ASSERT_EQ(recorder.indices.size(), n);
  auto sorted = recorder.indices;
  std::sort(sorted.begin(), sorted.end());
  for (std::uint64_t i = 0; i < n; ++i) ASSERT_EQ(sorted[i], i) << "each datagram exactly once";
  std::uint64_t inversions = 0;
  for (std::size_t i = 1; i < n; ++i) inversions += recorder.indices[i] < recorder.indices[i - 1];
  EXPECT_GT(inversions, 0u);
  expectBinomial(injector.counters().reordered, n, 0.05, "reordered");
  // A held datagram comes after at most 3 later ones (a few more where holds overlap).
  for (std::size_t position = 0; position < n; ++position) {
    EXPECT_LE(double(position) - double(recorder.indices[position]), 3.0 * 3) << position;
  }
  EXPECT_EQ(injector.counters().dropped, 0u);
}

TEST(FaultInjector, AHeldDatagramNobodyOvertakesLeavesAfterTheHold) {
  Recorder recorder;
  net::FaultInjector injector(recorder.sink(), net::FaultConfig{.reordering = 1, .hold = 20ms});
  injector.send(kTo, numbered(0), recorder.start);
  EXPECT_TRUE(recorder.indices.empty());
  EXPECT_EQ(injector.nextDue(), recorder.start + 20ms);
  EXPECT_EQ(injector.pump(recorder.start + 19ms), 0u);
  EXPECT_EQ(injector.pump(recorder.start + 20ms), 1u);
  EXPECT_EQ(injector.counters().reordered, 0u) << "held, but nothing overtook it";
  EXPECT_EQ(injector.pending(), 0u);
}

TEST(FaultInjector, TurningFaultsOffAtRunTimeLetsEverythingThrough) {
  Recorder recorder;
  net::FaultInjector injector(recorder.sink(), net::FaultConfig{.loss = 0.3, .delay = 10ms, .seed = 7});
  auto sendBatch = [&](std::uint64_t first, std::uint64_t count) {
    for (std::uint64_t i = first; i < first + count; ++i) {
      recorder.now += 1ms;
      injector.send(kTo, numbered(i), recorder.now);
      injector.pump(recorder.now);
    }
  };
  sendBatch(0, 1000);
  const auto dropped = injector.counters().dropped;
  EXPECT_GT(dropped, 200u);
  EXPECT_GT(injector.pending(), 0u) << "the last 10 ms are still queued";

  injector.setEnabled(false);
  sendBatch(1000, 1000);
  EXPECT_EQ(injector.counters().dropped, dropped);
  recorder.now += 1s;
  injector.pump(recorder.now);  // the ones queued before stay on schedule: nothing is lost
  EXPECT_EQ(injector.pending(), 0u);
  EXPECT_EQ(recorder.indices.size(), 2000 - dropped);

  injector.setEnabled(true);
  injector.configure(net::FaultConfig{});  // reconfigured to no faults: pass-through again
  const auto count = recorder.indices.size();
  sendBatch(2000, 500);
  EXPECT_EQ(recorder.indices.size(), count + 500);
  injector.configure(net::FaultConfig{.loss = 0.3, .seed = 7});  // and back on
  sendBatch(2500, 1000);
  EXPECT_GT(injector.counters().dropped, dropped + 200);
}

TEST(FaultInjector, ConfigureRejectsOutOfRangeAndKeepsTheOldConfig) {
  net::FaultInjector injector([](const net::UdpEndpoint&, std::span<const std::byte>) {},
                              net::FaultConfig{.loss = 0.1});
  try {
    injector.configure(net::FaultConfig{.loss = 1.5});
    ADD_FAILURE() << "accepted loss 1.5";
  } catch (const std::invalid_argument& error) {
    EXPECT_STREQ(error.what(), "--faults: loss: must be from 0 to 1, got 1.5");
  }
  EXPECT_EQ(injector.config().loss, 0.1);
  EXPECT_THROW(net::FaultInjector(net::FaultInjector::Sink{}), std::invalid_argument);
}

TEST(FaultInjector, OverRealSocketsEveryForwardedDatagramArrivesIntact) {
  net::UdpSocket a("127.0.0.1:0");
  net::UdpSocket b("127.0.0.1:0");
  net::FaultInjector injector(a, net::FaultConfig{.loss = 0.1, .duplication = 0.05, .reordering = 0.1,
                                                  .delay = 2ms, .jitter = 1ms, .seed = 7});
  std::vector<std::uint64_t> got;
  auto drain = [&] {
    b.receive([&](const net::UdpEndpoint& from, std::span<const std::byte> bytes) {
      EXPECT_EQ(from, a.localEndpoint());
      ASSERT_EQ(bytes.size(), 600u);
      const auto index = numberOf(bytes);
      Bytes expected = pattern(600, unsigned(index));
      std::memcpy(expected.data(), &index, 8);
      EXPECT_TRUE(std::equal(bytes.begin(), bytes.end(), expected.begin())) << index;
      got.push_back(index);
    });
  };
  for (std::uint64_t i = 0; i < 500; ++i) {
    Bytes bytes = pattern(600, unsigned(i));
    std::memcpy(bytes.data(), &i, 8);
    injector.send(b.localEndpoint(), bytes, Clock::now());
    injector.pump(Clock::now());
    drain();
    // Paced like a simulation loop: a burst of hundreds would overflow the receiver's socket
    // buffer (about 90 datagrams of 600 bytes at Linux's default), a loss no counter here sees.
    std::this_thread::sleep_for(200us);
  }
  const auto deadline = Clock::now() + 2s;
  while ((injector.pending() > 0 || got.size() < injector.counters().forwarded) && Clock::now() < deadline) {
    const auto due = injector.nextDue();
    b.wait(due ? std::min<Clock::duration>(*due - Clock::now(), 10ms) : 10ms);
    injector.pump(Clock::now());
    drain();
  }
  EXPECT_EQ(a.counters().datagramsSent, injector.counters().forwarded);
  EXPECT_EQ(got.size(), injector.counters().forwarded);
  EXPECT_EQ(got.size() + injector.counters().dropped, 500 + injector.counters().duplicated);
  EXPECT_GT(injector.counters().dropped, 0u);
}

// ---------------------------------------------------------------------------------------------
// The --faults text form

std::string parseError(const std::string& text, const std::string& label = "--faults") {
  try {
    net::parseFaultConfig(text, label);
  } catch (const std::invalid_argument& error) {
    return error.what();
  }
  return "(accepted)";
}

TEST(FaultConfigText, ParsesTheIssuesExample) {
  const auto config = net::parseFaultConfig("loss=0.1,dup=0.01,reorder=0.05,delay=50ms,jitter=20ms,seed=7");
  EXPECT_EQ(config.loss, 0.1);
  EXPECT_EQ(config.duplication, 0.01);
  EXPECT_EQ(config.reordering, 0.05);
  EXPECT_EQ(config.delay, 50ms);
  EXPECT_EQ(config.jitter, 20ms);
  EXPECT_EQ(config.distribution, net::JitterDistribution::uniform);
  EXPECT_EQ(config.hold, 20ms);
  EXPECT_EQ(config.seed, 7u);
  EXPECT_TRUE(config.faulty());
}

TEST(FaultConfigText, ParsesUnitsSpacesAndTheEmptyText) {
  EXPECT_EQ(net::parseFaultConfig(""), net::FaultConfig{});
  EXPECT_FALSE(net::parseFaultConfig("  ").faulty());
  EXPECT_FALSE(net::parseFaultConfig("seed=3,dist=normal,hold=5ms").faulty());
  EXPECT_EQ(net::parseFaultConfig("delay=1.5s").delay, 1500ms);
  EXPECT_EQ(net::parseFaultConfig("delay=250us").delay, 250us);
  EXPECT_EQ(net::parseFaultConfig("delay=10s").delay, 10s);
  EXPECT_EQ(net::parseFaultConfig("jitter=0.5ms").jitter, 500us);
  EXPECT_EQ(net::parseFaultConfig(" loss = 0.2 , dist = normal ").loss, 0.2);
  EXPECT_EQ(net::parseFaultConfig("dist=normal").distribution, net::JitterDistribution::normal);
  EXPECT_EQ(net::parseFaultConfig("loss=1").loss, 1.0);
  EXPECT_EQ(net::parseFaultConfig("seed=18446744073709551615").seed, 18446744073709551615u);
}

TEST(FaultConfigText, FormatRoundTrips) {
  const std::vector<net::FaultConfig> configs = {
      {},
      {.loss = 0.1, .duplication = 0.01, .reordering = 0.05, .delay = 50ms, .jitter = 20ms, .seed = 7},
      {.loss = 0.3, .delay = 1500us, .jitter = 2s, .distribution = net::JitterDistribution::normal,
       .hold = 7us, .seed = 123456789012345ull},
  };
  for (const auto& config : configs) {
    const std::string text = net::formatFaultConfig(config);
    EXPECT_EQ(net::parseFaultConfig(text), config) << text;
  }
  EXPECT_EQ(net::formatFaultConfig(configs[1]),
            "loss=0.1,dup=0.01,reorder=0.05,delay=50ms,jitter=20ms,dist=uniform,hold=20ms,seed=7");
}

TEST(FaultConfigText, ErrorsNameTheKeyAndTheValue) {
  EXPECT_EQ(parseError("loss=1.5"), "--faults: loss: must be from 0 to 1, got 1.5");
  EXPECT_EQ(parseError("dup=-0.1"), "--faults: dup: must be from 0 to 1, got -0.1");
  EXPECT_EQ(parseError("reorder=lots"), "--faults: reorder: not a number: lots");
  EXPECT_EQ(parseError("loss=nan"), "--faults: loss: not a number: nan");
  EXPECT_EQ(parseError("loss=0.1x"), "--faults: loss: not a number: 0.1x");
  EXPECT_EQ(parseError("dup="), "--faults: dup: not a number: ");
  EXPECT_EQ(parseError("colour=3"),
            "--faults: colour: unknown key (loss, dup, reorder, delay, jitter, dist, hold, seed)");
  EXPECT_EQ(parseError("loss"), "--faults: loss: expected key=value");
  EXPECT_EQ(parseError("loss=0.1,loss=0.2"), "--faults: loss: given twice");
  EXPECT_EQ(parseError("loss=0.1,"), "--faults: an empty item (a stray comma?)");
  EXPECT_EQ(parseError("delay=50"), "--faults: delay: needs a unit, us, ms or s: 50");
  EXPECT_EQ(parseError("delay=50MS"), "--faults: delay: needs a unit, us, ms or s: 50MS");
  EXPECT_EQ(parseError("delay=ms"), "--faults: delay: not a duration: ms");
  EXPECT_EQ(parseError("delay=-5ms"), "--faults: delay: must be from 0 to 10s, got -5ms");
  EXPECT_EQ(parseError("jitter=11s"), "--faults: jitter: must be from 0 to 10s, got 11s");
  EXPECT_EQ(parseError("hold=1e300s"), "--faults: hold: must be from 0 to 10s, got 1e300s");
  EXPECT_EQ(parseError("dist=cauchy"), "--faults: dist: must be uniform or normal, got cauchy");
  EXPECT_EQ(parseError("seed=-1"), "--faults: seed: not an unsigned 64-bit integer: -1");
  EXPECT_EQ(parseError("seed=18446744073709551616"),
            "--faults: seed: not an unsigned 64-bit integer: 18446744073709551616");
  EXPECT_EQ(parseError("loss=2", "bench --faults"), "bench --faults: loss: must be from 0 to 1, got 2");
}

}  // namespace
