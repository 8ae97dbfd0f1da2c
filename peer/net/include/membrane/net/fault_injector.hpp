#pragma once
// A fault injector between a sender and its UdpSocket, for tests and the bench (issue 11,
// section 6): it loses, duplicates, reorders and delays outgoing datagrams, reproducibly from a
// seed, on a clock the caller passes in (so tests step time exactly and never sleep).
//
// Conventions, as netem's where it has one:
// - loss, dup and reorder are probabilities per datagram, each from 0 to 1. Issue 11 asks for
//   loss from 0 to 30%; more is accepted (a test may want a dead link) but is no longer a
//   network anyone tunes for.
// - Each datagram is lost (with probability loss) or not; one that survives is sent twice with
//   probability dup; the original (never the copy) is held back with probability reorder.
// - Each copy waits delay + J, J drawn afresh per copy: uniform on [-jitter, +jitter] or normal
//   with standard deviation jitter (`dist`); a negative total is sent at once, never earlier
//   than its send. Jitter alone may reorder datagrams; that is not counted as reordering.
// - A held-back datagram leaves right after the k-th datagram sent after it (k uniform from 1
//   to 3), or `hold` after its own due time when fewer than k come (so the last datagram of a
//   burst is not kept forever).
// - Datagrams due at the same instant leave in the order they were sent.
//
// Disabled, or with every fault at zero, send() hands each datagram straight to the sink: no
// copy, no queue, one branch. With faults on, send() queues and then sends whatever is due, so
// a zero-delay datagram still leaves within the call; the loop calls pump(now) when nextDue()
// says and may sleep until then (UdpSocket::wait). Datagrams already queued when faults are
// switched off or reconfigured keep their times: nothing queued is lost by reconfiguring.
//
// The text form, for --faults and the bench: comma-separated key=value, any subset, in any
// order, each key once: loss=0.1,dup=0.01,reorder=0.05,delay=50ms,jitter=20ms,dist=normal,
// hold=20ms,seed=7. Durations take a unit (us, ms, s), at most 10 s, kept to the microsecond.
// The empty text is no fault at all.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <queue>
#include <random>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "membrane/net/udp_socket.hpp"

namespace membrane::net {

enum class JitterDistribution { uniform, normal };

struct FaultConfig {
  double loss = 0;         // probability a datagram is dropped
  double duplication = 0;  // probability a surviving datagram is sent twice
  double reordering = 0;   // probability a datagram is held back behind the next 1 to 3
  std::chrono::microseconds delay{0};
  std::chrono::microseconds jitter{0};
  JitterDistribution distribution = JitterDistribution::uniform;
  std::chrono::microseconds hold{std::chrono::milliseconds(20)};  // longest a held-back datagram waits
  std::uint64_t seed = 1;

  /// Whether any fault is on (hold, seed and the distribution alone change nothing).
  bool faulty() const noexcept;
  bool operator==(const FaultConfig&) const = default;
};

/// The longest delay, jitter or hold accepted.
inline constexpr std::chrono::microseconds kMaxFaultDelay = std::chrono::seconds(10);

/// Throws std::invalid_argument naming the first value out of range, as the parser words it:
/// "--faults: loss: must be from 0 to 1, got 1.5".
void validateFaultConfig(const FaultConfig& config, std::string_view label = "--faults");

/// Parses the text form above. Throws std::invalid_argument naming the bad key or value:
/// "--faults: loss: must be from 0 to 1, got 1.5", "--faults: colour: unknown key (...)".
FaultConfig parseFaultConfig(std::string_view text, std::string_view label = "--faults");

/// The text form of `config`, every key written: parseFaultConfig(formatFaultConfig(c)) == c.
std::string formatFaultConfig(const FaultConfig& config);

struct FaultCounters {
  std::uint64_t dropped = 0;     // lost on purpose
  std::uint64_t duplicated = 0;  // extra copies made
  std::uint64_t reordered = 0;   // held back and then overtaken by a later datagram
  std::uint64_t delayed = 0;     // copies queued to leave later than their send() call
  std::uint64_t forwarded = 0;   // copies handed to the sink, pass-through included
};

class FaultInjector {
 public:
  using Clock = std::chrono::steady_clock;
  using TimePoint = Clock::time_point;
  /// Where datagrams go; errors are the sink's to count (UdpSocket does). IMPORTANT: a sink
  /// must not call back into its injector (pump holds a reference into the queue meanwhile).
  using Sink = std::function<void(const UdpEndpoint& to, std::span<const std::byte> bytes)>;

  /// Sends through `socket`, which must outlive the injector. Throws std::invalid_argument for
  /// a config out of range.
  explicit FaultInjector(UdpSocket& socket, FaultConfig config = {});
  explicit FaultInjector(Sink sink, FaultConfig config = {});

  /// Replaces the faults and reseeds from config.seed (the same config from the same state
  /// draws the same faults). Throws std::invalid_argument, leaving the old config, when out of range.
  void configure(const FaultConfig& config);
  const FaultConfig& config() const noexcept { return config_; }
  /// Off: every later datagram passes straight through; queued ones still leave on time.
  void setEnabled(bool enabled) noexcept { enabled_ = enabled; }
  bool enabled() const noexcept { return enabled_; }

  /// One outgoing datagram at time `now`; the bytes are copied when they must wait.
  void send(const UdpEndpoint& to, std::span<const std::byte> bytes, TimePoint now);
  /// Sends every datagram due by `now`, earliest first; returns how many.
  std::size_t pump(TimePoint now);
  /// When the earliest queued or held datagram is due; std::nullopt when none waits.
  std::optional<TimePoint> nextDue() const noexcept;
  /// Datagrams queued or held, not yet sent.
  std::size_t pending() const noexcept { return queue_.size() + held_.size(); }

  const FaultCounters& counters() const noexcept { return counters_; }

 private:
  struct Waiting {
    TimePoint due;
    std::uint64_t order;  // send order: breaks ties in `due`
    UdpEndpoint to;
    std::vector<std::byte> bytes;
  };
  struct Later {
    bool operator()(const Waiting& a, const Waiting& b) const noexcept {
      return a.due != b.due ? a.due > b.due : a.order > b.order;
    }
  };
  struct Held {
    Waiting datagram;
    int overtakesLeft;  // later datagrams still to be queued ahead of it
    TimePoint deadline;
  };

  double uniform01() noexcept;
  double standardNormal() noexcept;
  bool chance(double probability) noexcept;
  TimePoint dueTime(TimePoint now) noexcept;
  void enqueue(Waiting datagram);

  Sink sink_;
  FaultConfig config_;
  bool enabled_ = true;
  bool faulty_ = false;
  std::mt19937_64 random_;  // the standard fixes its output bit for bit: runs reproduce anywhere
  std::optional<double> spareNormal_;
  std::priority_queue<Waiting, std::vector<Waiting>, Later> queue_;
  std::vector<Held> held_;
  std::uint64_t nextOrder_ = 0;
  FaultCounters counters_;
};

}  // namespace membrane::net
