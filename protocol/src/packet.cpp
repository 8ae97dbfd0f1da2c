#include "membrane/protocol/packet.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>

#include <sodium.h>
#include <zstd.h>

namespace membrane::protocol {
// Named, not anonymous: protocol is a unity build and these names must not meet other files'.
namespace packet_codec {

constexpr std::size_t kNonceBytes = crypto_aead_chacha20poly1305_IETF_NPUBBYTES;
static_assert(kNonceBytes == 12);
static_assert(crypto_aead_chacha20poly1305_IETF_ABYTES == kPacketTagBytes);
static_assert(crypto_aead_chacha20poly1305_IETF_KEYBYTES == SessionKey::kBytes);
static_assert(maxRawValues(PacketType::tile) == 142 && maxRawValues(PacketType::handoff) == 141);
static_assert(kMaxAckEntries == 81 && kMaxPlainStreamBytes == 1118);

constexpr std::uint8_t kFlagDelta = 1;
constexpr std::uint8_t kFlagZstd = 2;
constexpr std::size_t kMaxVarintBytes = 8;  // zig-zag of |q| <= 2^52 is < 2^54: 8 groups of 7 bits

/// sodium_init once for the process; function-local statics are initialised thread-safely.
bool sodiumReady() noexcept {
  static const bool ready = sodium_init() >= 0;
  return ready;
}

int hexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Little-endian writer into a fixed buffer; the caller sized it.
struct Writer {
  std::byte* at;
  void u8(std::uint8_t v) { *at++ = std::byte{v}; }
  void u16(std::uint16_t v) { for (int i = 0; i < 2; ++i) u8(std::uint8_t(v >> (8 * i))); }
  void u32(std::uint32_t v) { for (int i = 0; i < 4; ++i) u8(std::uint8_t(v >> (8 * i))); }
  void u64(std::uint64_t v) { for (int i = 0; i < 8; ++i) u8(std::uint8_t(v >> (8 * i))); }
  void f64(double v) { u64(std::bit_cast<std::uint64_t>(v)); }
};

// Little-endian reader; every read is preceded by a `has` check of its caller.
struct Reader {
  const std::byte* at;
  const std::byte* end;
  std::size_t left() const { return std::size_t(end - at); }
  bool has(std::size_t n) const { return left() >= n; }
  std::uint8_t u8() { return std::uint8_t(*at++); }
  std::uint16_t u16() { std::uint16_t v = 0; for (int i = 0; i < 2; ++i) v = std::uint16_t(v | std::uint16_t(u8()) << (8 * i)); return v; }
  std::uint32_t u32() { std::uint32_t v = 0; for (int i = 0; i < 4; ++i) v |= std::uint32_t(u8()) << (8 * i); return v; }
  std::uint64_t u64() { std::uint64_t v = 0; for (int i = 0; i < 8; ++i) v |= std::uint64_t(u8()) << (8 * i); return v; }
  double f64() { return std::bit_cast<double>(u64()); }
};

std::uint64_t zigzag(std::int64_t q) { return (std::uint64_t(q) << 1) ^ std::uint64_t(q >> 63); }
std::int64_t unzigzag(std::uint64_t u) { return std::int64_t(u >> 1) ^ -std::int64_t(u & 1); }

void putVarint(std::vector<std::byte>& out, std::uint64_t u) {
  while (u >= 0x80) {
    out.push_back(std::byte(std::uint8_t(u) | 0x80));
    u >>= 7;
  }
  out.push_back(std::byte(std::uint8_t(u)));
}

/// The canonical varint at r, at most kMaxVarintBytes long; badVarint otherwise.
DropReason getVarint(Reader& r, std::uint64_t& u) {
  u = 0;
  for (std::size_t i = 0; i < kMaxVarintBytes; ++i) {
    if (!r.has(1)) return DropReason::badVarint;
    const std::uint8_t b = r.u8();
    u |= std::uint64_t(b & 0x7F) << (7 * i);
    if ((b & 0x80) == 0) return (b == 0 && i > 0) ? DropReason::badVarint : DropReason::none;  // overlong
  }
  return DropReason::badVarint;
}

bool validQuantisation(int bits, double scale) {
  if (bits < kMinQuantisationBits || bits > kMaxQuantisationBits) return false;
  return std::isfinite(scale) && scale > 0 && std::ldexp(scale, -bits) > 0;
}

/// The one formula both ends use, so that they hold the same bits.
double reconstructOne(bool delta, double base, std::int64_t q, double quantum) {
  const double step = double(q) * quantum;
  return delta ? base + step : step;
}

std::array<unsigned char, kNonceBytes> nonce(PeerId sender, std::uint64_t counter) {
  std::array<unsigned char, kNonceBytes> n{};
  for (int i = 0; i < 4; ++i) n[std::size_t(i)] = static_cast<unsigned char>(sender >> (8 * i));
  for (int i = 0; i < 8; ++i) n[std::size_t(4 + i)] = static_cast<unsigned char>(counter >> (8 * i));
  return n;
}

void writeHeader(std::byte* at, const PacketHeader& h, std::uint8_t type) {
  Writer w{at};
  w.u8(kPacketVersion);
  w.u8(type);
  w.u16(h.sequence);
  w.u32(h.sender);
  w.u64(h.session);
  w.u64(h.counter);
  w.u64(h.step);
  w.f64(h.time);
}

PacketHeader readHeader(const std::byte* at) {
  Reader r{at, at + kPacketHeaderBytes};
  r.u8();
  r.u8();
  PacketHeader h;
  h.sequence = r.u16();
  h.sender = r.u32();
  h.session = r.u64();
  h.counter = r.u64();
  h.step = r.u64();
  h.time = r.f64();
  return h;
}

/// header || encrypted body || tag. IMPORTANT: the caller checked body.size() <= kMaxBodyBytes
/// and that libsodium is ready.
std::vector<std::byte> seal(const SessionKey& key, const PacketHeader& h, std::uint8_t type,
                            std::span<const std::byte> body) {
  std::vector<std::byte> out(kPacketHeaderBytes + body.size() + kPacketTagBytes);
  writeHeader(out.data(), h, type);
  const auto n = nonce(h.sender, h.counter);
  unsigned long long sealed = 0;
  crypto_aead_chacha20poly1305_ietf_encrypt(
      reinterpret_cast<unsigned char*>(out.data() + kPacketHeaderBytes), &sealed,
      reinterpret_cast<const unsigned char*>(body.data()), body.size(),
      reinterpret_cast<const unsigned char*>(out.data()), kPacketHeaderBytes, nullptr, n.data(), key.bytes().data());
  return out;
}

/// Verifies and decrypts the body into plain (kMaxBodyBytes); its length into size.
bool unseal(const SessionKey& key, std::span<const std::byte> datagram, std::byte* plain, std::size_t& size) noexcept {
  const PacketHeader h = readHeader(datagram.data());
  const auto n = nonce(h.sender, h.counter);
  unsigned long long opened = 0;
  const auto* sealed = reinterpret_cast<const unsigned char*>(datagram.data() + kPacketHeaderBytes);
  if (crypto_aead_chacha20poly1305_ietf_decrypt(reinterpret_cast<unsigned char*>(plain), &opened, nullptr, sealed,
                                                datagram.size() - kPacketHeaderBytes,
                                                reinterpret_cast<const unsigned char*>(datagram.data()),
                                                kPacketHeaderBytes, n.data(), key.bytes().data()) != 0)
    return false;
  size = std::size_t(opened);
  return true;
}

struct DCtxFree {
  void operator()(ZSTD_DCtx* c) const { ZSTD_freeDCtx(c); }
};
struct CCtxFree {
  void operator()(ZSTD_CCtx* c) const { ZSTD_freeCCtx(c); }
};

/// One frame, its content size declared and within the bound, decompressed into out.
DropReason unzstd(std::span<const std::byte> frame, std::byte* out, std::size_t& size) noexcept {
  thread_local std::unique_ptr<ZSTD_DCtx, DCtxFree> dctx;
  if (!dctx) dctx.reset(ZSTD_createDCtx());
  if (!dctx) return DropReason::outOfMemory;
  const unsigned char magic[4] = {0x28, 0xB5, 0x2F, 0xFD};  // ZSTD_MAGICNUMBER, little-endian; no skippable frames
  if (frame.size() < 4 || std::memcmp(frame.data(), magic, 4) != 0) return DropReason::badZstdFrame;
  if (ZSTD_findFrameCompressedSize(frame.data(), frame.size()) != frame.size()) return DropReason::badZstdFrame;
  const unsigned long long content = ZSTD_getFrameContentSize(frame.data(), frame.size());
  if (content == ZSTD_CONTENTSIZE_UNKNOWN || content == ZSTD_CONTENTSIZE_ERROR) return DropReason::badZstdFrame;
  if (content > kMaxQuantisedStreamBytes) return DropReason::zstdTooLarge;
  // A flat destination of the bound: the frame's window cannot make zstd allocate beyond it.
  const std::size_t got = ZSTD_decompressDCtx(dctx.get(), out, kMaxQuantisedStreamBytes, frame.data(), frame.size());
  if (ZSTD_isError(got) || got != content) return DropReason::badZstdFrame;
  size = got;
  return DropReason::none;
}

std::vector<std::byte> zstd(std::span<const std::byte> bytes) {
  thread_local std::unique_ptr<ZSTD_CCtx, CCtxFree> cctx;
  if (!cctx) cctx.reset(ZSTD_createCCtx());
  if (!cctx) throw std::bad_alloc();
  std::vector<std::byte> out(ZSTD_compressBound(bytes.size()));
  const std::size_t got = ZSTD_compressCCtx(cctx.get(), out.data(), out.size(), bytes.data(), bytes.size(), ZSTD_CLEVEL_DEFAULT);
  if (ZSTD_isError(got)) return {};
  out.resize(got);
  return out;
}

// ---- bodies ------------------------------------------------------------------------------

/// The tile or hand-off body, or nullopt when decodePacket would refuse it.
std::optional<std::vector<std::byte>> tileBody(const TilePayload& p, const std::uint64_t* planVersion,
                                               const EncodeOptions& options) {
  const PacketType type = planVersion ? PacketType::handoff : PacketType::tile;
  const std::size_t count = p.count();
  if (!TileId::fromCode(p.tile.code()) || !(*TileId::fromCode(p.tile.code()) == p.tile)) return std::nullopt;
  if (p.field != Field::x && p.field != Field::v) return std::nullopt;
  if (count == 0) return std::nullopt;
  std::vector<std::byte> body;
  const auto prefix = [&] {
    body.resize(kTileBodyPrefixBytes + (planVersion ? kHandoffPlanBytes : 0));
    Writer w{body.data()};
    w.u32(p.tile.code());
    w.u8(std::uint8_t(p.field));
    w.u8(std::uint8_t(p.encoding));
    w.u16(std::uint16_t(count));
    if (planVersion) w.u64(*planVersion);
  };
  if (p.encoding == Encoding::raw) {
    if (count > maxRawValues(type) || !p.quanta.empty()) return std::nullopt;
    if (!std::all_of(p.values.begin(), p.values.end(), [](double v) { return std::isfinite(v); })) return std::nullopt;
    prefix();
    body.resize(body.size() + 8 * count);
    Writer w{body.data() + body.size() - 8 * count};
    for (double v : p.values) w.f64(v);
    return body;
  }
  if (p.encoding != Encoding::quantised || planVersion || !p.values.empty()) return std::nullopt;
  const Quantisation& q = p.quantisation;
  if (!validQuantisation(q.bits, q.scale) || count > kMaxQuantisedStreamBytes) return std::nullopt;
  std::vector<std::byte> stream;
  stream.reserve(count * 3);
  for (std::int64_t v : p.quanta) {
    if (v > kMaxQuantisedInteger || v < -kMaxQuantisedInteger) return std::nullopt;
    putVarint(stream, zigzag(v));
  }
  if (stream.size() > kMaxQuantisedStreamBytes) return std::nullopt;
  std::uint8_t flags = q.baseStep ? kFlagDelta : 0;
  if (options.compress) {
    std::vector<std::byte> packed = zstd(stream);
    if (!packed.empty() && packed.size() < stream.size()) {
      stream = std::move(packed);
      flags |= kFlagZstd;
    }
  }
  if (!(flags & kFlagZstd) && (stream.size() > kMaxPlainStreamBytes || count > kMaxPlainStreamBytes)) return std::nullopt;
  prefix();
  const std::size_t at = body.size();
  body.resize(at + kQuantisedPrefixBytes);
  Writer w{body.data() + at};
  w.u8(std::uint8_t(q.bits));
  w.u8(flags);
  w.f64(q.scale);
  w.u64(q.baseStep.value_or(0));
  body.insert(body.end(), stream.begin(), stream.end());
  if (body.size() > kMaxBodyBytes) return std::nullopt;
  return body;
}

std::optional<std::vector<std::byte>> ackBody(const AckPayload& a) {
  if (a.entries.size() > kMaxAckEntries) return std::nullopt;
  std::vector<std::byte> body(2 + kAckEntryBytes * a.entries.size());
  Writer w{body.data()};
  w.u16(std::uint16_t(a.entries.size()));
  for (const AckEntry& e : a.entries) {
    const auto back = TileId::fromCode(e.tile.code());
    if (!back || !(*back == e.tile)) return std::nullopt;
    if (e.field != Field::x && e.field != Field::v) return std::nullopt;
    if (std::uint8_t(e.kind) > std::uint8_t(AckKind::proposal)) return std::nullopt;
    w.u32(e.tile.code());
    w.u64(e.step);
    w.u8(std::uint8_t(e.field));
    w.u8(std::uint8_t(e.kind));
  }
  return body;
}

DropReason parseTile(Reader r, PacketType type, TilePayload& p, std::uint64_t* planVersion) {
  if (!r.has(kTileBodyPrefixBytes + (planVersion ? kHandoffPlanBytes : 0))) return DropReason::truncatedBody;
  const auto tile = TileId::fromCode(r.u32());
  if (!tile) return DropReason::badTileCode;
  p.tile = *tile;
  const std::uint8_t field = r.u8();
  if (field > std::uint8_t(Field::v)) return DropReason::badField;
  p.field = Field(field);
  const std::uint8_t encoding = r.u8();
  if (encoding > std::uint8_t(Encoding::quantised) || (planVersion && encoding != std::uint8_t(Encoding::raw)))
    return DropReason::badEncoding;
  p.encoding = Encoding(encoding);
  const std::size_t count = r.u16();
  if (planVersion) *planVersion = r.u64();
  if (count == 0) return DropReason::countOutOfRange;

  if (p.encoding == Encoding::raw) {
    if (count > maxRawValues(type) || !r.has(8 * count)) return DropReason::countOutOfRange;
    if (r.left() != 8 * count) return DropReason::trailingBytes;
    p.values.resize(count);
    for (double& v : p.values) {
      v = r.f64();
      if (!std::isfinite(v)) return DropReason::nonFiniteValue;
    }
    return DropReason::none;
  }

  if (!r.has(kQuantisedPrefixBytes)) return DropReason::truncatedBody;
  Quantisation& q = p.quantisation;
  q.bits = r.u8();
  const std::uint8_t flags = r.u8();
  q.scale = r.f64();
  const std::uint64_t baseStep = r.u64();
  if (q.bits < kMinQuantisationBits || q.bits > kMaxQuantisationBits) return DropReason::bitsOutOfRange;
  if ((flags & ~(kFlagDelta | kFlagZstd)) != 0) return DropReason::badFlags;
  if (!validQuantisation(q.bits, q.scale)) return DropReason::badScale;
  if (flags & kFlagDelta)
    q.baseStep = baseStep;
  else if (baseStep != 0)
    return DropReason::badBaseStep;
  if (count > ((flags & kFlagZstd) ? kMaxQuantisedStreamBytes : kMaxPlainStreamBytes)) return DropReason::countOutOfRange;

  std::array<std::byte, kMaxQuantisedStreamBytes> unpacked;
  Reader s = r;
  if (flags & kFlagZstd) {
    std::size_t size = 0;
    const DropReason z = unzstd({r.at, r.left()}, unpacked.data(), size);
    if (z != DropReason::none) return z;
    s = Reader{unpacked.data(), unpacked.data() + size};
  }
  p.quanta.resize(count);
  for (std::int64_t& v : p.quanta) {
    std::uint64_t u = 0;
    if (const DropReason e = getVarint(s, u); e != DropReason::none) return e;
    if (u > std::uint64_t(2) * std::uint64_t(kMaxQuantisedInteger)) return DropReason::valueOutOfRange;
    v = unzigzag(u);
  }
  return s.left() == 0 ? DropReason::none : DropReason::trailingBytes;
}

DropReason parseAck(Reader r, AckPayload& a) {
  if (!r.has(2)) return DropReason::truncatedBody;
  const std::size_t count = r.u16();
  if (count > kMaxAckEntries || !r.has(kAckEntryBytes * count)) return DropReason::countOutOfRange;
  if (r.left() != kAckEntryBytes * count) return DropReason::trailingBytes;
  a.entries.resize(count);
  for (AckEntry& e : a.entries) {
    const auto tile = TileId::fromCode(r.u32());
    if (!tile) return DropReason::badTileCode;
    e.tile = *tile;
    e.step = r.u64();
    const std::uint8_t field = r.u8();
    if (field > std::uint8_t(Field::v)) return DropReason::badField;
    e.field = Field(field);
    const std::uint8_t kind = r.u8();
    if (kind > std::uint8_t(AckKind::proposal)) return DropReason::badAckKind;
    e.kind = AckKind(kind);
  }
  return DropReason::none;
}

void pokeBytes(const Poke& p, std::byte* out) {
  Writer w{out};
  w.u8(std::uint8_t(p.level));
  w.u32(std::uint32_t(p.face));
  for (const double b : p.barycentric) w.f64(b);
  w.f64(p.forceNewtons);
  w.f64(p.radius);
  w.f64(p.onsetSeconds);
  w.f64(p.durationSeconds);
}

std::optional<std::vector<std::byte>> proposalBody(const ProposalPayload& p) {
  const bool poke = p.subject == ProposalSubject::poke || p.subject == ProposalSubject::pokeInForce;
  if ((p.subject != ProposalSubject::plan && !poke) || poke != p.poke.has_value()) return std::nullopt;
  if (poke && (validate(*p.poke) || p.poke->level < 0 || p.poke->level > 255)) return std::nullopt;
  if (p.subject == ProposalSubject::poke && p.id != pokeId(*p.poke)) return std::nullopt;
  std::vector<std::byte> body(kProposalBodyBytes + (poke ? kPokeBytes : 0));
  Writer w{body.data()};
  w.u8(std::uint8_t(p.subject));
  w.u64(p.id);
  w.u64(p.step);
  if (poke) pokeBytes(*p.poke, w.at);
  return body;
}

DropReason parseProposal(Reader r, ProposalPayload& p) {
  if (!r.has(kProposalBodyBytes)) return DropReason::truncatedBody;
  const std::uint8_t subject = r.u8();
  if (subject > std::uint8_t(ProposalSubject::pokeInForce)) return DropReason::badProposal;
  p.subject = ProposalSubject(subject);
  p.id = r.u64();
  p.step = r.u64();
  if (p.subject == ProposalSubject::plan) return r.left() == 0 ? DropReason::none : DropReason::trailingBytes;
  if (!r.has(kPokeBytes)) return DropReason::truncatedBody;
  if (r.left() != kPokeBytes) return DropReason::trailingBytes;
  Poke poke;
  poke.level = r.u8();
  poke.face = FaceId(r.u32());
  for (double& b : poke.barycentric) b = r.f64();
  poke.forceNewtons = r.f64();
  poke.radius = r.f64();
  poke.onsetSeconds = r.f64();
  poke.durationSeconds = r.f64();
  if (validate(poke) || (p.subject == ProposalSubject::poke && p.id != pokeId(poke))) return DropReason::badProposal;
  p.poke = poke;
  return DropReason::none;
}

}  // namespace packet_codec

std::pair<TileId, Field> proposalAckTile(ProposalSubject subject) {
  switch (subject) {
    case ProposalSubject::plan: return {TileId{0, 0, 0, 0}, Field::x};
    case ProposalSubject::poke: return {TileId{0, 0, 0, 0}, Field::v};
    default: return {TileId{1, 0, 0, 0}, Field::x};
  }
}

std::uint64_t pokeId(const Poke& poke) {
  std::array<std::byte, kPokeBytes> bytes{};
  packet_codec::pokeBytes(poke, bytes.data());
  std::uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a, 64 bits
  for (const std::byte b : bytes) h = (h ^ std::uint64_t(b)) * 0x100000001b3ULL;
  return h;
}

// ---- public --------------------------------------------------------------------------------

std::optional<std::uint64_t> sessionIdFromHex(std::string_view hex) {
  if (hex.size() != 16) return std::nullopt;
  std::uint64_t id = 0;
  for (char c : hex) {
    const int d = packet_codec::hexDigit(c);
    if (d < 0) return std::nullopt;
    id = (id << 4) | std::uint64_t(d);
  }
  return id;
}

std::optional<SessionKey> SessionKey::fromHex(std::string_view hex) {
  if (hex.size() != 2 * kBytes) return std::nullopt;
  std::array<std::uint8_t, kBytes> bytes{};
  for (std::size_t i = 0; i < kBytes; ++i) {
    const int hi = packet_codec::hexDigit(hex[2 * i]);
    const int lo = packet_codec::hexDigit(hex[2 * i + 1]);
    if (hi < 0 || lo < 0) return std::nullopt;
    bytes[i] = std::uint8_t(hi * 16 + lo);
  }
  return SessionKey(bytes);
}

std::string_view toString(DropReason reason) noexcept {
  switch (reason) {
    case DropReason::none: return "none";
    case DropReason::truncated: return "truncated";
    case DropReason::oversized: return "oversized";
    case DropReason::badVersion: return "bad version";
    case DropReason::badType: return "bad type";
    case DropReason::wrongSession: return "wrong session";
    case DropReason::unauthenticated: return "unauthenticated";
    case DropReason::cryptoUnavailable: return "crypto unavailable";
    case DropReason::nonFiniteTime: return "non-finite time";
    case DropReason::truncatedBody: return "truncated body";
    case DropReason::badTileCode: return "bad tile code";
    case DropReason::badField: return "bad field";
    case DropReason::badEncoding: return "bad encoding";
    case DropReason::countOutOfRange: return "count out of range";
    case DropReason::bitsOutOfRange: return "bits out of range";
    case DropReason::badScale: return "bad scale";
    case DropReason::badFlags: return "bad flags";
    case DropReason::badBaseStep: return "bad base step";
    case DropReason::badVarint: return "bad varint";
    case DropReason::valueOutOfRange: return "value out of range";
    case DropReason::nonFiniteValue: return "non-finite value";
    case DropReason::badZstdFrame: return "bad zstd frame";
    case DropReason::zstdTooLarge: return "zstd frame too large";
    case DropReason::badAckKind: return "bad ack kind";
    case DropReason::badProposal: return "bad proposal";
    case DropReason::trailingBytes: return "trailing bytes";
    case DropReason::baseLengthMismatch: return "base length mismatch";
    case DropReason::outputLengthMismatch: return "output length mismatch";
    case DropReason::replayed: return "replayed";
    case DropReason::outOfMemory: return "out of memory";
  }
  return "unknown drop reason";
}

double Quantisation::quantum() const { return std::ldexp(scale, -bits); }

std::optional<TilePayload> quantise(const TileId& tile, Field field, std::span<const double> values,
                                    const Quantisation& q, std::span<const double> base) {
  using namespace packet_codec;
  if (!validQuantisation(q.bits, q.scale)) return std::nullopt;
  const bool delta = q.baseStep.has_value();
  if (delta ? base.size() != values.size() : !base.empty()) return std::nullopt;
  const double quantum = q.quantum();
  TilePayload p{tile, field, Encoding::quantised, {}, q, {}};
  p.quanta.resize(values.size());
  for (std::size_t i = 0; i < values.size(); ++i) {
    const double v = values[i];
    const double b = delta ? base[i] : 0.0;
    if (!std::isfinite(v) || !std::isfinite(b)) return std::nullopt;
    const double t = std::round((v - b) / quantum);
    if (!(std::fabs(t) <= double(kMaxQuantisedInteger))) return std::nullopt;  // also catches NaN and inf
    // Rounding of v - b and of the division may put the nearest reconstruction one step away.
    const auto q0 = std::int64_t(t);
    bool found = false;
    for (std::int64_t c : {q0, q0 - 1, q0 + 1}) {
      if (c > kMaxQuantisedInteger || c < -kMaxQuantisedInteger) continue;
      const double r = reconstructOne(delta, b, c, quantum);
      if (std::isfinite(r) && std::fabs(r - v) <= quantum / 2) {
        p.quanta[i] = c;
        found = true;
        break;
      }
    }
    if (!found) return std::nullopt;
  }
  return p;
}

DropReason reconstruct(const TilePayload& p, std::span<const double> base, std::span<double> out) noexcept {
  const std::size_t count = p.count();
  if (out.size() != count) return DropReason::outputLengthMismatch;
  if (p.encoding == Encoding::raw) {
    if (!base.empty()) return DropReason::baseLengthMismatch;
    std::copy(p.values.begin(), p.values.end(), out.begin());
    return DropReason::none;
  }
  const bool delta = p.quantisation.baseStep.has_value();
  if (delta ? base.size() != count : !base.empty()) return DropReason::baseLengthMismatch;
  const double quantum = p.quantisation.quantum();
  for (std::size_t i = 0; i < count; ++i)
    if (!std::isfinite(packet_codec::reconstructOne(delta, delta ? base[i] : 0.0, p.quanta[i], quantum)))
      return DropReason::nonFiniteValue;
  for (std::size_t i = 0; i < count; ++i)
    out[i] = packet_codec::reconstructOne(delta, delta ? base[i] : 0.0, p.quanta[i], quantum);
  return DropReason::none;
}

PacketType Packet::type() const {
  switch (body.index()) {
    case 0: return PacketType::tile;
    case 1: return PacketType::ack;
    case 2: return PacketType::handoff;
    default: return PacketType::proposal;
  }
}

std::optional<std::vector<std::byte>> encodePacket(const SessionKey& key, const Packet& packet,
                                                   const EncodeOptions& options) {
  using namespace packet_codec;
  if (!sodiumReady() || !std::isfinite(packet.header.time)) return std::nullopt;
  std::optional<std::vector<std::byte>> body;
  if (const auto* t = std::get_if<TilePayload>(&packet.body)) {
    body = tileBody(*t, nullptr, options);
  } else if (const auto* a = std::get_if<AckPayload>(&packet.body)) {
    body = ackBody(*a);
  } else if (const auto* h = std::get_if<HandoffPayload>(&packet.body)) {
    body = tileBody(h->state, &h->planVersion, options);
  } else {
    body = proposalBody(std::get<ProposalPayload>(packet.body));
  }
  if (!body || body->size() > kMaxBodyBytes) return std::nullopt;
  return seal(key, packet.header, std::uint8_t(packet.type()), *body);
}

DecodeResult decodePacket(const SessionKey& key, std::uint64_t session, std::span<const std::byte> datagram) noexcept {
  using namespace packet_codec;
  DecodeResult result;
  const auto fail = [&result](DropReason why) {
    result.reason = why;
    return std::move(result);
  };
  if (datagram.size() < kPacketHeaderBytes + kPacketTagBytes) return fail(DropReason::truncated);
  if (datagram.size() > kMaxDatagram) return fail(DropReason::oversized);
  if (std::uint8_t(datagram[0]) != kPacketVersion) return fail(DropReason::badVersion);
  const std::uint8_t type = std::uint8_t(datagram[1]);
  if (type < std::uint8_t(PacketType::tile) || type > std::uint8_t(PacketType::proposal)) return fail(DropReason::badType);
  const PacketHeader header = readHeader(datagram.data());
  if (header.session != session) return fail(DropReason::wrongSession);
  if (!sodiumReady()) return fail(DropReason::cryptoUnavailable);
  std::array<std::byte, kMaxBodyBytes> plain;
  std::size_t size = 0;
  if (!unseal(key, datagram, plain.data(), size)) return fail(DropReason::unauthenticated);
  if (!std::isfinite(header.time)) return fail(DropReason::nonFiniteTime);
  result.packet.header = header;
  const Reader r{plain.data(), plain.data() + size};
  try {
    DropReason why = DropReason::none;
    switch (PacketType(type)) {
      case PacketType::tile:
        why = parseTile(r, PacketType::tile, result.packet.body.emplace<TilePayload>(), nullptr);
        break;
      case PacketType::ack:
        why = parseAck(r, result.packet.body.emplace<AckPayload>());
        break;
      case PacketType::handoff: {
        auto& h = result.packet.body.emplace<HandoffPayload>();
        why = parseTile(r, PacketType::handoff, h.state, &h.planVersion);
        break;
      }
      case PacketType::proposal:
        why = parseProposal(r, result.packet.body.emplace<ProposalPayload>());
        break;
    }
    if (why != DropReason::none) return fail(why);
  } catch (const std::bad_alloc&) {
    return fail(DropReason::outOfMemory);
  }
  return result;
}

bool ReplayWindow::seen(std::uint64_t c) const noexcept {
  const std::uint64_t slot = c % kReplayWindow;
  return (bits_[slot / 64] >> (slot % 64)) & 1;
}

bool ReplayWindow::wouldAccept(std::uint64_t c) const noexcept {
  if (!any_ || c > highest_) return true;
  if (highest_ - c >= kReplayWindow) return false;
  return !seen(c);
}

bool ReplayWindow::accept(std::uint64_t c) noexcept {
  if (!wouldAccept(c)) return false;
  if (!any_ || c > highest_) {
    // Slide: the slots of the counters passed over now stand for new counters, unseen.
    if (!any_ || c - highest_ >= kReplayWindow) {
      bits_.fill(0);
    } else {
      for (std::uint64_t k = 1; k <= c - highest_; ++k) {  // counts, so that c = 2^64 - 1 ends
        const std::uint64_t slot = (highest_ + k) % kReplayWindow;
        bits_[slot / 64] &= ~(std::uint64_t(1) << (slot % 64));
      }
    }
    any_ = true;
    highest_ = c;
  }
  const std::uint64_t slot = c % kReplayWindow;
  bits_[slot / 64] |= std::uint64_t(1) << (slot % 64);
  return true;
}

namespace detail {

std::vector<std::byte> sealBody(const SessionKey& key, const PacketHeader& header, std::uint8_t type,
                                std::span<const std::byte> body) {
  if (!packet_codec::sodiumReady()) throw std::runtime_error("libsodium could not be initialised (sodium_init failed)");
  if (body.size() > kMaxBodyBytes) throw std::invalid_argument("a body of " + std::to_string(body.size()) + " bytes exceeds kMaxBodyBytes");
  return packet_codec::seal(key, header, type, body);
}

std::optional<std::vector<std::byte>> openBody(const SessionKey& key, std::span<const std::byte> datagram) {
  if (!packet_codec::sodiumReady()) return std::nullopt;
  if (datagram.size() < kPacketHeaderBytes + kPacketTagBytes || datagram.size() > kMaxDatagram) return std::nullopt;
  std::array<std::byte, kMaxBodyBytes> plain;
  std::size_t size = 0;
  if (!packet_codec::unseal(key, datagram, plain.data(), size)) return std::nullopt;
  return std::vector<std::byte>(plain.begin(), plain.begin() + std::ptrdiff_t(size));
}

std::vector<std::byte> zstdFrame(std::span<const std::byte> bytes) { return packet_codec::zstd(bytes); }

}  // namespace detail

}  // namespace membrane::protocol
