#pragma once
// The UDP datagram between peers (DESIGN.md, "Tiles, partitions, packets"): one tile's state, a
// hand-off of a tile's exact state, an acknowledgement, or a lockstep actor's proposal of the
// step at which a new partition plan or a poke takes effect in the session. Pure codec, no sockets: the network
// layer owns the sockets, the counters, the replay windows and the stored reconstructions.
//
// Layout, version 3. Every integer is unsigned little-endian, every value an IEEE-754 binary64
// little-endian; bytes are written one by one, never as a struct dump.
//
//   offset  size  field
//        0     1  version   = 3 (2: quantised tiles may be coarser than the plan's, below; 3: proposals)
//        1     1  type      1 tile, 2 ack, 3 hand-off, 4 proposal
//        2     2  sequence  16-bit, wrap-aware (sequenceNewer), per sender
//        4     4  sender    the sender's peer id
//        8     8  session   the coordinator's session id (sessionIdFromHex)
//       16     8  counter   64-bit per-sender message counter, strictly increasing: the nonce
//       24     8  step      the sender's step the state belongs to
//       32     8  time      simulated time at that step (finite)
//       40     B  body      encrypted, B <= kMaxBodyBytes = 1144 (below)
//     40+B    16  tag       Poly1305 tag over the header (as additional data) and the body
//   The whole datagram is 56 .. kMaxDatagram = 1200 bytes (a payload no IPv6 path fragments).
//
// Tile body (type 1) and hand-off body (type 3), plaintext:
//        0     4  tile code   TileId::code(); TileId::fromCode must accept it
//        4     1  field       0 x (displacement), 1 v (velocity): ONE field a datagram
//        5     1  encoding    0 raw, 1 quantised (a hand-off is always raw)
//        6     2  count       node values that follow, 1..; TileTree::ownedNodes order
//        8     8  plan        hand-off only: the version of the partition plan it serves
//   raw:       count * 8 bytes, the values (finite; -0 and subnormals kept bit for bit)
//   quantised: 1 bits (1..32), 1 flags (bit 0 delta, bit 1 zstd, others 0), 8 scale (f64,
//              finite, > 0), 8 base step (the step the delta refers to; 0 without delta), then
//              the rest of the body: count zig-zag LEB128 varints q_i (canonical, at most 8
//              bytes, |q_i| <= 2^52), or with the zstd flag exactly one zstd frame (content size
//              declared, at most kMaxQuantisedStreamBytes = 4096) that decompresses to them:
//              count is at most 1118 without zstd (the body) and 4096 with it.
//              value_i = base_i + q_i * quantum, quantum = scale * 2^-bits, base_i = 0 without
//              delta, else the receiver's reconstruction of this (sender, tile, field) at the
//              base step, which the receiver acknowledged having.
// Ack body (type 2): 2 entry count (0..kMaxAckEntries), then 14 bytes an entry: 4 tile code,
//   8 step, 1 field, 1 kind (0 tile state, 1 hand-off, 2 proposal). An ack goes to the peer whose
//   datagrams it acknowledges. It names the field too, because delta bases are kept per field.
//   A proposal's ack names the proposal's id as its step, and its subject by tile and field
//   (proposalAckTile): tile code 0 field 0 a plan, code 0 field 1 a poke, code 1 field 0 a poke
//   in force.
// Proposal body (type 4): 1 subject (0 plan, 1 poke, 2 poke in force), 8 id (a plan's version;
//   a poke's pokeId), 8 step: the sender proposes that the subject take effect at that step
//   (lockstep: the session takes the largest proposal, session/network_session.hpp). A poke's
//   proposal carries the poke (61 bytes: 1 level, 4 face, 3 f64 barycentric, f64 force_n, f64
//   radius_m, f64 onset_s, f64 duration_s; valid as protocol::validate says, and id == pokeId of
//   it), so an actor that did not hear of the poke elsewhere learns of it here. A poke in force
//   tells a joining peer of a poke already acting, as the sender applies it (its onset may
//   differ from the poke first heard of, whose pokeId is the id). 17 or 78 bytes exactly.
// Nothing may follow the last value or entry.
//
// Which tiles: a hand-off or a raw tile is a tile of the partition plan's depth, its values in
// TileTree::ownedNodes order. A quantised tile may also be an ancestor of such tiles (replication
// sends the coarsest one it can fit, net/tile_exchange.hpp): its values are those of the plan's
// tiles under it, each in ownedNodes order, the tiles in the order of TileTree::descendants.
// The codec knows no plan: the caller checks the depth and the count.
//
// Why x and v travel apart: a planning tile owns up to 72 nodes, and x and v together as
// float64 (1152 bytes) would not fit the 1144-byte body; a sender that needs both sends two.
//
// Authentication: AEAD ChaCha20-Poly1305-IETF (libsodium) under the 32-byte session key, nonce
// = sender (4 bytes LE) || counter (8 bytes LE), additional data = the 40 header bytes. AEAD
// rather than a bare MAC: it costs the same pass over the bytes and keeps the scene's state
// private to the session's peers on a shared network. IMPORTANT: every peer of a session holds
// the same key, so (sender, counter) must never repeat under it: peer ids are unique in a
// session and a sender's counter only grows (a peer that restarts needs a new peer id or its
// old counter). The receiver checks the counter with a ReplayWindow after decodePacket says
// the datagram is authentic, never before (forged datagrams must not move the window).
//
// Decoding treats every byte as hostile: decodePacket checks every length and range before it
// reads, never throws, and names the first fault it finds (DropReason) so that the network
// layer can count drops by reason. It does not know the grid level: the caller checks that the
// tile exists at its level (TileTree::isValid) and that count == TileTree::ownedNodeCount.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <variant>
#include <vector>

#include "membrane/protocol/partition.hpp"
#include "membrane/protocol/poke.hpp"
#include "membrane/protocol/tiles.hpp"

namespace membrane::protocol {

inline constexpr std::size_t kMaxDatagram = 1200;
inline constexpr std::uint8_t kPacketVersion = 3;
inline constexpr std::size_t kPacketHeaderBytes = 40;
inline constexpr std::size_t kPacketTagBytes = 16;
inline constexpr std::size_t kMaxBodyBytes = kMaxDatagram - kPacketHeaderBytes - kPacketTagBytes;  // 1144
inline constexpr std::size_t kTileBodyPrefixBytes = 8;   // code, field, encoding, count
inline constexpr std::size_t kHandoffPlanBytes = 8;      // plan version, hand-offs only
inline constexpr std::size_t kQuantisedPrefixBytes = 18; // bits, flags, scale, base step
inline constexpr std::size_t kAckEntryBytes = 14;
inline constexpr std::size_t kProposalBodyBytes = 17;   // subject, id, step
inline constexpr std::size_t kPokeBytes = 61;           // a poke in a proposal
/// The longest varint stream a quantised body carries as it is (no zstd): what the body holds.
inline constexpr std::size_t kMaxPlainStreamBytes = kMaxBodyBytes - kTileBodyPrefixBytes - kQuantisedPrefixBytes;  // 1118
/// The longest varint stream a zstd frame may decompress to: the decompression bound (no frame
/// makes the decoder allocate more). Deltas of a moving surface take 3 to 6 bits a value after
/// zstd, so a coarse tile of ~1,000 values, a stream of 1 to 3 KiB, fits a body.
inline constexpr std::size_t kMaxQuantisedStreamBytes = 4096;
inline constexpr std::size_t kMaxAckEntries = (kMaxBodyBytes - 2) / kAckEntryBytes;  // 81
inline constexpr int kMinQuantisationBits = 1;
inline constexpr int kMaxQuantisationBits = 32;
/// |q_i| beyond this is refused: q_i * quantum stays exact in a double's 53-bit significand.
inline constexpr std::int64_t kMaxQuantisedInteger = std::int64_t(1) << 52;

enum class PacketType : std::uint8_t { tile = 1, ack = 2, handoff = 3, proposal = 4 };
enum class Field : std::uint8_t { x = 0, v = 1 };
enum class Encoding : std::uint8_t { raw = 0, quantised = 1 };
enum class AckKind : std::uint8_t { tileState = 0, handoff = 1, proposal = 2 };
enum class ProposalSubject : std::uint8_t { plan = 0, poke = 1, pokeInForce = 2 };

/// Raw values that fit one datagram: 142 for a tile, 141 for a hand-off (its plan version).
constexpr std::size_t maxRawValues(PacketType type) {
  const std::size_t prefix = kTileBodyPrefixBytes + (type == PacketType::handoff ? kHandoffPlanBytes : 0);
  return (kMaxBodyBytes - prefix) / 8;
}
/// Quantised values that always fit one tile datagram without zstd, provided every
/// |value_i - base_i| <= scale (then |q_i| <= 2^bits, a varint of ceil((bits + 2) / 7) bytes):
/// 1118 at 5 bits, 372 at 16, 223 at 32. 0 for bits outside 1..32. More may fit (smaller
/// differences, zstd); encodePacket says when they do not.
constexpr std::size_t maxQuantisedValues(int bits) {
  if (bits < kMinQuantisationBits || bits > kMaxQuantisationBits) return 0;
  return kMaxPlainStreamBytes / std::size_t((bits + 2 + 6) / 7);
}

/// The 16-digit hex session id (as the coordinator writes it, either case) as the number that
/// spelling names in big-endian order; std::nullopt for anything but 16 hex digits.
std::optional<std::uint64_t> sessionIdFromHex(std::string_view hex);

/// The session's 32-byte key.
class SessionKey {
 public:
  static constexpr std::size_t kBytes = 32;
  explicit SessionKey(const std::array<std::uint8_t, kBytes>& bytes) : bytes_(bytes) {}
  /// The join response's 64 hex digits (either case), byte i from digits 2i, 2i+1; std::nullopt
  /// for anything else.
  static std::optional<SessionKey> fromHex(std::string_view hex);
  const std::array<std::uint8_t, kBytes>& bytes() const { return bytes_; }

 private:
  std::array<std::uint8_t, kBytes> bytes_;
};

/// Why a datagram (or a reconstruction) was refused. `none` is success.
enum class DropReason : std::uint8_t {
  none,
  truncated,             // shorter than header + tag
  oversized,             // longer than kMaxDatagram
  badVersion,
  badType,
  wrongSession,
  unauthenticated,       // the tag does not verify: corrupted, forged, or another key
  cryptoUnavailable,     // sodium_init failed
  nonFiniteTime,
  truncatedBody,         // the body ends inside its fixed prefix
  badTileCode,
  badField,
  badEncoding,           // unknown, or not raw in a hand-off
  countOutOfRange,       // 0 values, more than fit, or more than the body holds
  bitsOutOfRange,        // not 1..32
  badScale,              // not finite and positive, or a quantum of 0
  badFlags,              // unknown flag bits
  badBaseStep,           // a base step without the delta flag
  badVarint,             // runs past the end, longer than 8 bytes, or not canonical
  valueOutOfRange,       // |q_i| > 2^52
  nonFiniteValue,        // a raw value, or a reconstruction, is not finite
  badZstdFrame,          // not exactly one well-formed zstd frame with its content size
  zstdTooLarge,          // the frame would decompress beyond kMaxQuantisedStreamBytes
  badAckKind,
  badProposal,           // an unknown subject, or a poke that is not valid or not the id's
  trailingBytes,         // bytes after the last value or entry, or a stream longer than count
  baseLengthMismatch,    // reconstruct: a delta's base has not count values, or a base without delta
  outputLengthMismatch,  // reconstruct: out has not count values
  replayed,              // for the caller: ReplayWindow refused the counter
  outOfMemory,
};
std::string_view toString(DropReason reason) noexcept;

/// How a quantised tile is coded. quantum = scale * 2^-bits.
struct Quantisation {
  int bits = 16;                          // 1..32, from the scene
  double scale = 1;                       // finite, > 0, e.g. the surface's bounding diagonal
  std::optional<std::uint64_t> baseStep;  // set: a delta from the receiver's state at this step
  double quantum() const;
  friend bool operator==(const Quantisation&, const Quantisation&) = default;
};

/// A tile's or hand-off's state for one field, as it travels: raw values, or the integers q_i
/// (reconstruct turns them into values once the receiver has found the delta's base).
struct TilePayload {
  TileId tile;
  Field field = Field::x;
  Encoding encoding = Encoding::raw;
  std::vector<double> values;         // raw: the values, TileTree::ownedNodes order
  Quantisation quantisation;          // quantised only
  std::vector<std::int64_t> quanta;   // quantised only: q_i
  std::size_t count() const { return encoding == Encoding::raw ? values.size() : quanta.size(); }
  friend bool operator==(const TilePayload&, const TilePayload&) = default;
};

/// A quantised payload: q_i = round((values_i - base_i) / quantum), base empty without delta
/// (q.baseStep unset) and values.size() long with one. Every reconstruction is within quantum/2
/// of its value. std::nullopt when bits or scale are out of range, the base does not match
/// q.baseStep or the values' length, a value or base is not finite, some |q_i| > 2^52, or a
/// value is so much larger than the quantum that no q_i reconstructs it within quantum/2: the
/// caller then sends raw.
std::optional<TilePayload> quantise(const TileId& tile, Field field, std::span<const double> values,
                                    const Quantisation& q, std::span<const double> base = {});

/// The values a payload stands for into out: the raw values, or base_i + q_i * quantum
/// (q_i * quantum without delta). Sender and receiver get the same bits from it. base must be
/// count() long for a delta and empty otherwise. On error out is left untouched.
DropReason reconstruct(const TilePayload& payload, std::span<const double> base, std::span<double> out) noexcept;

struct HandoffPayload {
  std::uint64_t planVersion = 0;
  TilePayload state;  // raw: the exact state at the header's step
  friend bool operator==(const HandoffPayload&, const HandoffPayload&) = default;
};

/// A lockstep actor's proposal of the step at which a plan (id: its version) or a poke (id:
/// pokeId(poke), carried whole) takes effect (the header's step and time are the sender's own
/// when it proposed).
struct ProposalPayload {
  ProposalSubject subject = ProposalSubject::plan;
  std::uint64_t id = 0;
  std::uint64_t step = 0;
  std::optional<Poke> poke;  // subjects poke and pokeInForce only
  friend bool operator==(const ProposalPayload&, const ProposalPayload&) = default;
};

/// The tile and field a proposal's ack names for its subject (packet layout above).
std::pair<TileId, Field> proposalAckTile(ProposalSubject subject);

/// A poke's identity among a session's peers: a 64-bit FNV-1a hash of its 61 wire bytes (the
/// same poke, bit for bit, from the coordinator or from a proposal, has the same id).
std::uint64_t pokeId(const Poke& poke);

struct AckEntry {
  TileId tile;
  Field field = Field::x;
  std::uint64_t step = 0;
  AckKind kind = AckKind::tileState;
  friend bool operator==(const AckEntry&, const AckEntry&) = default;
};
struct AckPayload {
  std::vector<AckEntry> entries;  // at most kMaxAckEntries: send the newest that fit
  friend bool operator==(const AckPayload&, const AckPayload&) = default;
};

struct PacketHeader {
  std::uint64_t session = 0;
  PeerId sender = 0;
  std::uint64_t counter = 0;
  std::uint16_t sequence = 0;
  std::uint64_t step = 0;
  double time = 0;
  friend bool operator==(const PacketHeader&, const PacketHeader&) = default;
};

using PacketBody = std::variant<TilePayload, AckPayload, HandoffPayload, ProposalPayload>;

struct Packet {
  PacketHeader header;
  PacketBody body;
  PacketType type() const;  // from the body's alternative
  friend bool operator==(const Packet&, const Packet&) = default;
};

struct EncodeOptions {
  bool compress = true;  // quantised bodies: zstd, kept only where it makes the body smaller
};

/// The datagram, at most kMaxDatagram bytes. std::nullopt when the packet does not fit or is
/// not one decodePacket would accept (an invalid tile, 0 or too many values, a non-finite raw
/// value or time, a hand-off not raw, a quantisation out of range, more than kMaxAckEntries
/// entries), or when libsodium cannot be initialised: a caller falls back to raw, to fewer ack
/// entries, or drops the packet.
std::optional<std::vector<std::byte>> encodePacket(const SessionKey& key, const Packet& packet,
                                                   const EncodeOptions& options = {});

/// Either the packet or why it was dropped.
struct DecodeResult {
  DropReason reason = DropReason::none;
  Packet packet;  // meaningful only when reason == none
  explicit operator bool() const { return reason == DropReason::none; }
};

/// Authenticates and decodes a datagram of `session` under `key`. Never throws; a failed
/// allocation comes back as outOfMemory. Checks in order: size, version, type, session, tag,
/// then the body; the counter is left to a ReplayWindow.
DecodeResult decodePacket(const SessionKey& key, std::uint64_t session, std::span<const std::byte> datagram) noexcept;

/// Whether sequence a comes after b, modulo 2^16: 0 < a - b < 32768.
constexpr bool sequenceNewer(std::uint16_t a, std::uint16_t b) {
  const std::uint16_t d = std::uint16_t(a - b);
  return d != 0 && d < 32768;
}
/// a - b modulo 2^16 as the nearest signed distance, -32768 .. 32767 (positive: a is newer).
constexpr int sequenceDistance(std::uint16_t a, std::uint16_t b) {
  const int d = int(std::uint16_t(a - b));
  return d >= 32768 ? d - 65536 : d;
}

/// One sender's counters: each is accepted once, from the highest seen back over a window of
/// kReplayWindow counters (the highest included); older ones and repeats are refused.
class ReplayWindow {
 public:
  static constexpr std::uint64_t kReplayWindow = 2048;
  /// Whether accept would take the counter; changes nothing.
  bool wouldAccept(std::uint64_t counter) const noexcept;
  /// Takes the counter if it is new; IMPORTANT: call only for authenticated datagrams.
  bool accept(std::uint64_t counter) noexcept;
  std::optional<std::uint64_t> highest() const noexcept {
    return any_ ? std::optional<std::uint64_t>(highest_) : std::nullopt;
  }

 private:
  bool seen(std::uint64_t counter) const noexcept;
  bool any_ = false;
  std::uint64_t highest_ = 0;
  std::array<std::uint64_t, kReplayWindow / 64> bits_{};  // bit (c mod window): c was seen
};

/// A ReplayWindow per sender.
class ReplayWindows {
 public:
  bool accept(PeerId sender, std::uint64_t counter) { return windows_[sender].accept(counter); }
  bool wouldAccept(PeerId sender, std::uint64_t counter) const {
    const auto window = windows_.find(sender);
    return window == windows_.end() || window->second.wouldAccept(counter);
  }
  void forget(PeerId sender) { windows_.erase(sender); }

 private:
  std::unordered_map<PeerId, ReplayWindow> windows_;
};

namespace detail {
/// Tests only: seals arbitrary body bytes (at most kMaxBodyBytes) under a header with any type
/// byte, to build datagrams that authenticate but are malformed.
std::vector<std::byte> sealBody(const SessionKey& key, const PacketHeader& header, std::uint8_t type,
                                std::span<const std::byte> body);
/// Tests only: the plaintext body of an authentic datagram of any session, without parsing it.
std::optional<std::vector<std::byte>> openBody(const SessionKey& key, std::span<const std::byte> datagram);
/// Tests only: a zstd frame of the bytes (content size declared).
std::vector<std::byte> zstdFrame(std::span<const std::byte> bytes);
}  // namespace detail

}  // namespace membrane::protocol
