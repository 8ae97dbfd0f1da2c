#pragma once
// The control WebSocket of one peer (server/api/openapi.yaml, /sessions/{id}/peers/{peer}/control):
// the coordinator sends `hello` (the peer's id and the partition) on every connection,
// `partition` on every re-plan, `poke` for each poke routed to this peer, and every event of the
// session; the peer sends heartbeats. The socket lives on a thread of its own with its own
// io_context; the simulation loop polls what arrived without blocking.
//
// IMPORTANT: the coordinator drops a peer that stays silent longer than the session's
// heartbeat_timeout_s, and drops it at once when this socket closes (destroying the channel is
// leaving). Call sendHeartbeat() well within the timeout.
//
// When the connection fails or closes (the coordinator stopped or restarted), the channel
// reconnects by itself with a bounded backoff (initialBackoff doubling up to maxBackoff) for as
// long as it lives; after a reconnection the coordinator sends `hello` again with the current
// partition. Heartbeats queued while disconnected are dropped, never sent late.

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "membrane/control/coordinator_client.hpp"
#include "membrane/protocol/partition.hpp"
#include "membrane/protocol/poke.hpp"

namespace membrane::control {

struct ControlEvent {
  enum class Kind {
    Hello,         // connected (again): peerId and partition
    Partition,     // a re-plan: partition
    Poke,          // a poke routed to this peer, to apply: poke
    SessionEvent,  // any event of the session's log or stream (peer_joined, partition_changed,
                   // a logged poke, stats, ...), as JSON: json (its "type" says which)
    Dropped,       // the coordinator's queue for this socket overflowed: count messages lost
    Error,         // a message that could not be parsed, the coordinator's `error` reply to one
                   // of ours, or a refused connection (HTTP status in status): message
    Disconnected,  // the connection closed or failed; the channel retries: message says why
  };
  Kind kind = Kind::Error;
  PeerId peerId = 0;                                 // Hello
  std::optional<protocol::PartitionPlan> partition;  // Hello, Partition
  std::optional<protocol::Poke> poke;                // Poke
  std::uint64_t count = 0;                           // Dropped
  unsigned status = 0;                               // Error for a refused upgrade
  std::string message;                               // Error, Disconnected
  nlohmann::json json;                               // the message as received (null if not JSON)
};

struct ControlChannelOptions {
  std::chrono::milliseconds timeout{5000};         // connect, handshake, each write, the closing handshake
  std::chrono::milliseconds initialBackoff{100};   // the first wait before reconnecting
  std::chrono::milliseconds maxBackoff{2000};      // the wait doubles up to this
  std::size_t queueLimit = 4096;                   // events kept for poll(); the oldest go beyond
  std::size_t sendLimit = 64;                      // heartbeats waiting to be written; the oldest go beyond
};

class ControlChannel {
 public:
  /// Starts connecting at once (from its own thread); std::invalid_argument for a bad URL.
  ControlChannel(std::string_view coordinatorUrl, std::string sessionId, PeerId peer, std::string peerToken,
                 ControlChannelOptions options = {});
  /// Closes the socket (the coordinator drops the peer) and joins the thread, within about
  /// options.timeout at worst.
  ~ControlChannel();
  ControlChannel(const ControlChannel&) = delete;
  ControlChannel& operator=(const ControlChannel&) = delete;

  /// Everything that arrived since the last call, oldest first; never blocks. Thread-safe.
  std::vector<ControlEvent> poll();
  /// Queues {"type":"heartbeat","stats":stats} (stats null or an object of at most 32 numbers:
  /// the coordinator checks it). False when not connected: the heartbeat is dropped.
  /// Thread-safe.
  bool sendHeartbeat(const nlohmann::json& stats = nullptr);

  /// Whether the WebSocket is open (the handshake done, not yet closed). Thread-safe.
  bool connected() const;
  /// Successful connections after the first. Thread-safe.
  std::uint64_t reconnects() const;
  /// Why the last connection or attempt ended; empty when none did. Thread-safe.
  std::string lastError() const;

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

}  // namespace membrane::control
