#pragma once
// peer/net: how many datagrams each sender address may have taken per second, checked before a
// datagram is decoded or authenticated (each costs ChaCha20-Poly1305 and, for tiles, zstd): a
// flood from one address, with or without the session key, costs the peer little and the
// peers' own traffic nothing. A token bucket per address, holding a second of the rate.
//
// Bounded memory: at most kMaxTrackedSenders buckets. A full table first forgets the buckets
// that have been idle for a second or more (they are full again: forgetting loses nothing);
// if it is still full, every sender beyond shares one bucket of its own, so a flood from many
// spoofed addresses throttles itself, not the peers already known.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <map>

#include "membrane/net/udp_socket.hpp"

namespace membrane::net {

inline constexpr std::size_t kMaxTrackedSenders = 4096;
/// The per-sender limit peers run with (membrane-peer --max-packet-rate): well above what one
/// peer sends another (README, "Sharing a surface", has the figures), and a second of it at most
/// 60 MB of datagrams.
inline constexpr double kDefaultDatagramsPerSecond = 50000;

class SenderRateLimit {
 public:
  using Clock = std::chrono::steady_clock;

  /// perSecond: datagrams a second, each sender; 0 turns the limit off. invalid_argument when
  /// negative or not finite.
  explicit SenderRateLimit(double perSecond, std::size_t maxSenders = kMaxTrackedSenders);

  /// Whether a datagram from `from` arriving at `now` is taken (it uses up a token) or dropped.
  bool admit(const UdpEndpoint& from, Clock::time_point now);

  double perSecond() const { return perSecond_; }
  std::size_t tracked() const { return buckets_.size(); }

 private:
  struct Bucket {
    double tokens = 0;
    Clock::time_point last;
  };
  bool take(Bucket& bucket, Clock::time_point now) const;
  void forgetIdle(Clock::time_point now);

  double perSecond_;
  std::size_t maxSenders_;
  std::map<UdpEndpoint, Bucket> buckets_;
  Bucket overflow_;  // shared by senders beyond a full table
  bool overflowStarted_ = false;
};

}  // namespace membrane::net
