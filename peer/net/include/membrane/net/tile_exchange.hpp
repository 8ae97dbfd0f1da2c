#pragma once
// The tile exchange between peers (DESIGN.md, "Tiles, partitions, packets"): one tile's x or v
// per datagram (protocol/packet.hpp), sent to every other peer of the session, received into
// this peer's replica of the whole surface.
//
// - Replication: the scene's encoding. Quantised values are deltas against the last state the
//   receiver acknowledged, when the sender still holds that state, else a key frame (no base);
//   the sender keeps the receiver's reconstruction, never its own exact values, as the base, so
//   errors never accumulate: every value a receiver holds is within quantum/2 of what was sent.
// - Coarse tiles (settings.merge): where a quantised send covers every plan tile under a coarser
//   tile (down to mergeDepth(): at most kMaxMergedValues nodes), that one tile travels in one
//   datagram if it fits, else its four children are tried, down to the plan's tiles. Each
//   datagram costs 84 bytes of framing and zstd codes a thousand values far better than sixty,
//   so at level 6 this sends a fully owned surface in about 8 datagrams instead of 128. A coarse
//   tile has delta bases and acks of its own; the receiver writes each plan tile under it as the
//   filter allows, as if that tile had come alone (TileArrival names plan tiles only).
// - Lockstep ghosts and hand-offs are raw float64: exact.
// - Acknowledgements: after each receive, one ack datagram per sender naming the newest step of
//   each tile and field that arrived. A Reliable datagram not acknowledged in time is sealed
//   again under a new counter and sent again (the same bytes would meet the receiver's replay
//   window); a replay is never acknowledged.
// - Everything from the socket is hostile: each sender address may have so many datagrams a
//   second (rate_limit.hpp), decodePacket authenticates it with the session key,
//   a ReplayWindow per sender refuses repeats, strangers (senders not in the peer list) and
//   stale states (older than what is held) are dropped; every drop is counted by reason and
//   nothing throws out of receive().
//
// Knows tiles and values, nothing of physics: peer/session hands it spans of x and v.

#include <array>
#include <cstdint>
#include <chrono>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <span>
#include <tuple>
#include <vector>

#include "membrane/net/fault_injector.hpp"
#include "membrane/net/rate_limit.hpp"
#include "membrane/net/udp_socket.hpp"
#include "membrane/protocol/packet.hpp"
#include "membrane/protocol/scene.hpp"
#include "membrane/protocol/tiles.hpp"

namespace membrane::net {

struct ExchangeSettings {
  std::uint64_t session = 0;           // the coordinator's session id (protocol::sessionIdFromHex)
  protocol::PeerId self = 0;
  protocol::TileEncoding encoding = protocol::TileEncoding::Quantised;  // replication's
  int bits = 16;
  bool delta = true;
  bool compress = true;
  double scale = 1;                    // the quantisation's scale: the surface's bounding diagonal (m)
  bool merge = true;                   // quantised replication sends coarse tiles where it can (above)
  /// Datagrams a second one sender address may have taken, before decoding (rate_limit.hpp);
  /// beyond, dropped and counted (ExchangeCounters::rateLimited). 0: no limit.
  double maxDatagramsPerSecond = kDefaultDatagramsPerSecond;
};

/// The most values a coarse tile may hold: at more, a body of 1,144 bytes would need under 6 bits
/// a value, which the deltas of a moving surface seldom take (they take 3 to 6 after zstd).
inline constexpr std::size_t kMaxMergedValues = 1536;

/// The shallowest depth whose tiles hold at most kMaxMergedValues nodes, down to tileDepth: the
/// coarsest tiles replication sends.
int mergeDepthOf(const protocol::TileTree& tree, int tileDepth);

struct ExchangeCounters {
  std::uint64_t datagramsSent = 0, bytesSent = 0;          // as handed to the socket (or the fault injector)
  std::uint64_t datagramsReceived = 0, bytesReceived = 0;  // everything the socket delivered
  std::uint64_t tilesApplied = 0;                          // tile states written into the replica
  std::uint64_t keyFrames = 0, deltas = 0, raws = 0;       // datagrams of tile states sent, by kind
  std::uint64_t tilesSent = 0;                             // plan tiles' states sent (a coarse tile counts those under it)
  std::uint64_t coarse = 0;                                // datagrams that carried a coarse tile
  std::uint64_t acksSent = 0, acksReceived = 0;
  std::uint64_t retransmissions = 0;                       // Reliable datagrams sent again
  std::uint64_t handoffsSent = 0, handoffsReceived = 0;    // hand-off datagrams (one a field)
  std::uint64_t proposalsSent = 0, proposalsReceived = 0;  // lockstep proposals of plans and pokes (first sends, and arrivals)
  std::uint64_t deferred = 0;                              // states a filter held back, not taken (sent again later)
  std::uint64_t heldAside = 0;                             // exact states a filter deferred, kept here until it took them
  double largestSentError = 0;                             // largest |what a receiver reconstructs - the value| sent (m)
  std::uint64_t encodeFailures = 0;                        // a state that fit no datagram (not sent)
  std::uint64_t rateLimited = 0;                           // over the sender's datagrams per second, dropped undecoded
  std::uint64_t strangers = 0;                             // authenticated, from a peer not in the list
  std::uint64_t replays = 0;                               // a counter seen before or too old
  std::uint64_t stale = 0;                                 // a tile state not newer than the one held
  std::uint64_t missingBase = 0;                           // a delta against a state no longer held
  std::array<std::uint64_t, 32> dropped{};                 // decodePacket's refusals, by DropReason
  std::uint64_t droppedTotal() const;
};

/// A tile state that arrived and was written into the replica.
struct TileArrival {
  protocol::PeerId sender = 0;
  protocol::TileId tile;
  protocol::Field field = protocol::Field::x;
  std::uint64_t step = 0;
  double time = 0;
  std::optional<std::uint64_t> handoff;  // a hand-off's plan version (its exact state for the new owner)
  // Raw: the sender's values to the bit (a lockstep ghost, a hand-off), not a quantised replica.
  // Of one step, an exact state takes the place of a quantised one, never the other way.
  bool exact = false;
};

class TileExchange {
 public:
  /// tree and tileDepth: the plan's tiles (the grid at the physics level). faults, when given,
  /// carries every outgoing datagram (tests, the bench); it must outlive the exchange.
  /// key: the session key from the join, which authenticates every datagram both ways.
  TileExchange(UdpSocket& socket, const protocol::TileTree& tree, int tileDepth, const protocol::SessionKey& key,
               ExchangeSettings settings, FaultInjector* faults = nullptr);

  /// The other peers of the session and where they listen; those gone are forgotten.
  void setPeers(const std::map<protocol::PeerId, UdpEndpoint>& peers);
  const std::map<protocol::PeerId, UdpEndpoint>& peers() const { return peers_; }

  enum class Mode {
    Replicate,  // the scene's encoding, fire and forget: the next state replaces a lost one
    Raw,        // exact float64, fire and forget
    Reliable,   // exact float64, kept and sent again by retransmit() until acknowledged (lockstep ghosts)
  };
  /// Sends each tile's x, and v when non-empty (two datagrams a tile), taken from the whole
  /// surface's arrays (size: the grid's distinct nodes) at step and time, to every peer or to
  /// `to` only. IMPORTANT: a (receiver, tile, field, step) names one content: send a tile to a
  /// receiver in one mode only at a given step, or the receiver's delta bases become ambiguous.
  void send(std::span<const protocol::TileId> tiles, std::span<const double> x, std::span<const double> v, std::uint64_t step,
            double time, Mode mode, std::optional<protocol::PeerId> to = std::nullopt);

  /// Hands tiles to their new owner `to` under plan `planVersion`: each tile's exact x and v
  /// (raw, two hand-off datagrams a tile) at step and time, kept and sent again by retransmit()
  /// until acknowledged.
  void sendHandoff(std::span<const protocol::TileId> tiles, std::span<const double> x, std::span<const double> v,
                   std::uint64_t step, double time, std::uint64_t planVersion, protocol::PeerId to);

  /// Lockstep agreement: proposes to `to` the step at which a plan or a poke takes effect (the
  /// header carries this peer's step and time now), kept and sent again by retransmit() until
  /// acknowledged.
  void sendProposal(const protocol::ProposalPayload& proposal, std::uint64_t step, double time, protocol::PeerId to);
  /// The step each peer proposed for a plan (id: its version) or a poke (id: pokeId), as
  /// received (its first proposal; the newest kMaxProposals subjects are kept).
  std::map<protocol::PeerId, std::uint64_t> proposals(protocol::ProposalSubject subject, std::uint64_t id) const;
  /// The pokes first heard of in proposals since the last call.
  std::vector<protocol::Poke> takeProposedPokes();
  /// The pokes in force other peers told of since the last call: (pokeId of the poke as first
  /// heard of, the poke as its sender applies it).
  std::vector<std::pair<std::uint64_t, protocol::Poke>> takePokesInForce();
  /// Proposals (of any subject) sent to `to` and not yet acknowledged.
  std::size_t unacknowledgedProposals(protocol::PeerId to) const;
  static constexpr std::size_t kMaxProposals = 256;

  /// What receive() does with an authenticated tile state (lockstep: a ghost tile's state of a
  /// later step must wait until this peer has used the current one).
  enum class Verdict {
    Apply,  // write it into the replica and acknowledge it
    Defer,  // not yet: an exact (raw) state waits aside, acknowledged, and is offered to the
            // filter again at each receive(); a quantised one is not taken, and its sender
            // sends it again
    Skip,   // acknowledge it, write nothing (a state this peer no longer needs)
    Ignore, // neither write nor acknowledge it, and do not take it again (a replicated state
            // of a tile this peer takes only exactly: its ack must not stand for the exact one)
  };
  using Filter = std::function<Verdict(const TileArrival& state, protocol::Encoding encoding)>;

  /// Drains the socket (and releases the fault injector's due datagrams first), writes every
  /// tile state newer than the one held into x or v (as `filter` allows; default: all),
  /// acknowledges what arrived, and returns what was written.
  std::vector<TileArrival> receive(std::span<double> x, std::span<double> v, const Filter& filter = {});

  /// Sends again every Reliable datagram not acknowledged within `after`; returns how many.
  std::size_t retransmit(std::chrono::steady_clock::duration after);
  /// Reliable datagrams sent and not yet acknowledged.
  std::size_t unacknowledged() const;

  /// The newest step held for a tile's field and who sent it; nullopt before any arrived.
  std::optional<TileArrival> latest(const protocol::TileId& tile, protocol::Field field) const;
  /// How fast a tile's field was changing: the difference of its two newest states from the
  /// same sender over their time apart (per second, in the order of nodesOf(tile)). What a peer
  /// that takes over a tile from its replica has of v, which replication does not carry.
  /// nullopt with fewer than two such states held.
  std::optional<std::vector<double>> rateOfChange(const protocol::TileId& tile, protocol::Field field) const;
  /// The last hand-off applied for a tile's field; nullopt before any.
  std::optional<TileArrival> latestHandoff(const protocol::TileId& tile, protocol::Field field) const;

  /// The nodes a tile of the plan's depth owns, in the order its datagrams carry them.
  /// out_of_range for a tile of another depth.
  const std::vector<protocol::DistinctId>& nodesOf(const protocol::TileId& tile) const { return owned_.at(tile.code()); }
  /// The shallowest depth a coarse tile may have (the plan's depth when nothing is coarser).
  int mergeDepth() const { return mergeDepth_; }

  const ExchangeCounters& counters() const { return counters_; }
  /// The largest quantum replication uses (0 for raw): every replicated value is within half of it.
  double quantum() const;

 private:
  struct Sent {  // what one receiver holds of one tile's field, as reconstructed, by step
    std::deque<std::pair<std::uint64_t, std::vector<double>>> history;
    std::optional<std::uint64_t> acked;
  };
  struct Held {  // what this peer holds of one tile's field (plan tile or coarse tile)
    TileArrival arrival;  // the newest state applied (a coarse tile: the newest that arrived)
    std::deque<std::pair<std::uint64_t, std::vector<double>>> history;  // reconstructions of this tile's own datagrams: delta bases
    // Plan tiles: the newest state applied (whichever datagram carried it) and the one before,
    // from the same sender (rateOfChange); `before` is the latter's step and time.
    std::vector<double> last, previous;
    std::optional<std::pair<std::uint64_t, double>> before;
  };
  struct Coarse {  // a tile coarser than the plan's: the plan tiles under it and their nodes
    std::vector<protocol::TileId> parts;          // TileTree::descendants order
    std::vector<protocol::DistinctId> nodes;      // each part's owned nodes, in turn
    std::vector<std::size_t> offsets;             // part i's values: nodes[offsets[i] .. offsets[i+1])
  };
  static std::uint64_t key(const protocol::TileId& tile, protocol::Field field) { return std::uint64_t(tile.code()) * 2 + std::uint64_t(field); }

  void transmit(const UdpEndpoint& to, const std::vector<std::byte>& datagram);
  protocol::PacketHeader header(std::uint64_t step, double time);
  // Sends one tile's field; false when nothing was sent. A coarse tile is sent only quantised
  // and only if it fits, and a failure leaves no trace (the caller tries its children).
  bool sendField(protocol::PeerId to, const protocol::TileId& tile, protocol::Field field, std::span<const double> values,
                 std::uint64_t step, double time, Mode mode);
  // Replication of the wanted plan tiles under `tile` (mergeDepth_ .. plan depth): the coarsest
  // complete tiles that fit. `under` counts the wanted plan tiles under each tile (a wanted plan
  // tile: 1; absent: none wanted).
  void sendCoarsest(protocol::PeerId to, const protocol::TileId& tile, protocol::Field field, std::span<const double> all,
                    std::uint64_t step, double time, const std::map<std::uint32_t, std::size_t>& under);
  // A state's values against the delta base it names (held's history); false, counted, when the
  // base is gone or the payload does not reconstruct.
  bool reconstruct(const Held& held, const protocol::PacketHeader& h, const protocol::TilePayload& payload,
                   std::vector<double>& values);
  // Writes a plan tile's state (from its own datagram or a coarse one) and what is kept of it.
  void apply(const TileArrival& arrival, std::span<const double> values, std::span<double> x, std::span<double> v,
             std::vector<TileArrival>& arrivals);
  void handle(const UdpEndpoint& from, std::span<const std::byte> bytes, std::span<double> x, std::span<double> v,
              const Filter& filter, std::vector<TileArrival>& arrivals,
              std::map<protocol::PeerId, std::vector<protocol::AckEntry>>& acks);
  enum class Taken { no, yes, aside };
  // One authenticated state (fresh from the socket, or waiting aside): written, skipped, or set
  // aside as the filter says.
  Taken consider(const protocol::PacketHeader& h, protocol::TilePayload& payload, std::optional<std::uint64_t> handoffPlan,
                 std::span<double> x, std::span<double> v, const Filter& filter, std::vector<TileArrival>& arrivals,
                 std::map<protocol::PeerId, std::vector<protocol::AckEntry>>& acks, bool aside);
  // A coarse tile's state: kept as its delta base, acknowledged, and each plan tile under it
  // written as the filter allows (only Apply writes; its ack names the coarse tile alone).
  Taken considerCoarse(const protocol::PacketHeader& h, const protocol::TilePayload& payload, std::span<double> x,
                       std::span<double> v, const Filter& filter, std::vector<TileArrival>& arrivals,
                       std::map<protocol::PeerId, std::vector<protocol::AckEntry>>& acks);
  struct Aside {  // an exact state the filter deferred
    protocol::PacketHeader header;
    protocol::TilePayload payload;
    std::optional<std::uint64_t> handoffPlan;
  };
  // Bounded: at a full list a deferred state is not taken, and its sender sends it again. A
  // lockstep peer one step ahead sends a step's ghost tiles early, a few hundred at level 8.
  static constexpr std::size_t kMaxAside = 8192;
  std::deque<Aside> aside_;
  struct Pending {  // a Reliable datagram waiting for its acknowledgement, sealed anew for each send
    protocol::Packet packet;
    protocol::EncodeOptions options;
    std::chrono::steady_clock::time_point sentAt;
  };
  // (receiver, tile-and-field key, step, kind) -> the datagram
  std::map<std::tuple<protocol::PeerId, std::uint64_t, std::uint64_t, protocol::AckKind>, Pending> pending_;
  std::map<std::uint64_t, TileArrival> handoffs_;  // the last hand-off received per tile and field
  using ProposalKey = std::pair<protocol::ProposalSubject, std::uint64_t>;  // subject, id
  std::map<ProposalKey, std::map<protocol::PeerId, std::uint64_t>> proposals_;  // -> sender -> step
  std::deque<ProposalKey> proposalOrder_;                                     // first heard first: evicted first
  std::vector<protocol::Poke> proposedPokes_;                                 // not yet taken
  std::vector<std::pair<std::uint64_t, protocol::Poke>> pokesInForce_;         // not yet taken

  UdpSocket& socket_;
  protocol::TileTree tree_;
  int tileDepth_;
  protocol::SessionKey key_;
  ExchangeSettings settings_;
  FaultInjector* faults_;
  std::map<protocol::PeerId, UdpEndpoint> peers_;
  protocol::ReplayWindows replay_;
  SenderRateLimit rate_;
  std::uint64_t counter_ = 0;
  std::uint16_t sequence_ = 0;
  std::map<std::uint32_t, std::vector<protocol::DistinctId>> owned_;  // tile code -> owned nodes, cached
  int mergeDepth_ = 0;
  std::map<std::uint32_t, Coarse> coarse_;  // tile code -> its plan tiles, for depths mergeDepth_ .. plan depth - 1
  std::map<protocol::PeerId, std::map<std::uint64_t, Sent>> sent_;
  std::map<std::uint64_t, Held> held_;
  ExchangeCounters counters_;
  std::vector<double> scratch_;
};

}  // namespace membrane::net
