// The UDP packet codec: round trips of every type and encoding at the largest sizes that fit,
// the quantisation error bound, rejection of every corruption, truncation and garbage, one test
// per malformed-but-authentic body the decoder names, the replay window against a reference
// model, the 16-bit sequence wrap, and the planning tiles' fit in one datagram.
#include "membrane/protocol/packet.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "membrane/protocol/partition.hpp"
#include "membrane/protocol/tetra_grid.hpp"
#include "membrane/protocol/tiles.hpp"

namespace membrane::protocol {
namespace {

using Bytes = std::vector<std::byte>;

constexpr std::uint64_t kSession = 0x0123456789abcdefULL;
const TileId kTile{1, 5, 3, 31};

SessionKey testKey(std::uint8_t salt = 0) {
  std::array<std::uint8_t, SessionKey::kBytes> bytes{};
  for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = std::uint8_t(i * 7 + 3 + salt);
  return SessionKey(bytes);
}

PacketHeader testHeader() {
  PacketHeader h;
  h.session = kSession;
  h.sender = 7;
  h.counter = 42;
  h.sequence = 65535;
  h.step = 1000;
  h.time = 1.25;
  return h;
}

// An independent little-endian writer and zig-zag varint encoder to build bodies by hand.
struct Body {
  Bytes bytes;
  Body& u8(std::uint8_t v) { bytes.push_back(std::byte{v}); return *this; }
  Body& u16(std::uint16_t v) { return u8(std::uint8_t(v)).u8(std::uint8_t(v >> 8)); }
  Body& u32(std::uint32_t v) { for (int i = 0; i < 4; ++i) u8(std::uint8_t(v >> (8 * i))); return *this; }
  Body& u64(std::uint64_t v) { for (int i = 0; i < 8; ++i) u8(std::uint8_t(v >> (8 * i))); return *this; }
  Body& f64(double v) { return u64(std::bit_cast<std::uint64_t>(v)); }
  Body& varint(std::uint64_t u) {
    do {
      const std::uint8_t low = std::uint8_t(u % 128);
      u /= 128;
      u8(u != 0 ? std::uint8_t(low | 0x80) : low);
    } while (u != 0);
    return *this;
  }
  Body& q(std::int64_t v) { return varint(v < 0 ? 2 * std::uint64_t(-(v + 1)) + 1 : 2 * std::uint64_t(v)); }
  Body& raw(const Bytes& b) { bytes.insert(bytes.end(), b.begin(), b.end()); return *this; }
  // Tile prefix: code, field, encoding, count.
  Body& tile(std::uint32_t code, std::uint8_t field, std::uint8_t encoding, std::uint16_t count) {
    return u32(code).u8(field).u8(encoding).u16(count);
  }
  Body& quantised(std::uint8_t bits, std::uint8_t flags, double scale, std::uint64_t baseStep) {
    return u8(bits).u8(flags).f64(scale).u64(baseStep);
  }
};

DropReason decodeSealed(std::uint8_t type, const Bytes& body, PacketHeader h = testHeader()) {
  const Bytes d = detail::sealBody(testKey(), h, type, body);
  return decodePacket(testKey(), kSession, d).reason;
}

std::vector<double> randomValues(std::size_t n, double scale, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-scale, scale);
  std::vector<double> v(n);
  for (double& x : v) x = u(rng);
  return v;
}

bool sameBits(std::span<const double> a, std::span<const double> b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

Packet tilePacket(TilePayload p) { return Packet{testHeader(), PacketBody{std::move(p)}}; }

Poke testPoke() { return Poke{5, 300, {0.25, 0.25, 0.5}, -1.5, 0.1, 0.02, 0.05}; }

// A few valid datagrams of every type and encoding, for the corruption tests.
std::vector<Bytes> validDatagrams() {
  std::vector<Bytes> out;
  const auto values = randomValues(72, 2.0, 1);
  out.push_back(*encodePacket(testKey(), tilePacket({kTile, Field::x, Encoding::raw, values, {}, {}})));
  const auto base = randomValues(72, 2.0, 2);
  std::vector<double> near(values.size());
  for (std::size_t i = 0; i < near.size(); ++i) near[i] = base[i] + 1e-3 * values[i];
  Quantisation q{12, 4.0, 999};
  out.push_back(*encodePacket(testKey(), tilePacket(*quantise(kTile, Field::v, near, q, base))));
  Quantisation abs{16, 4.0, std::nullopt};
  out.push_back(*encodePacket(testKey(), tilePacket(*quantise(kTile, Field::x, values, abs)), {false}));
  AckPayload ack;
  for (int i = 0; i < 5; ++i) ack.entries.push_back({TileId{0, 3, i, 1}, Field(i % 2), 900 + std::uint64_t(i), AckKind(i % 3)});
  out.push_back(*encodePacket(testKey(), Packet{testHeader(), ack}));
  out.push_back(*encodePacket(testKey(), Packet{testHeader(), HandoffPayload{17, {kTile, Field::v, Encoding::raw, values, {}, {}}}}));
  out.push_back(*encodePacket(testKey(), Packet{testHeader(), ProposalPayload{ProposalSubject::plan, 3, 1234, std::nullopt}}));
  out.push_back(*encodePacket(testKey(), Packet{testHeader(), ProposalPayload{ProposalSubject::poke, pokeId(testPoke()), 88, testPoke()}}));
  return out;
}

// ---- identifiers and keys -------------------------------------------------------------------

TEST(PacketIds, SessionIdFromHex) {
  EXPECT_EQ(sessionIdFromHex("0123456789abcdef"), 0x0123456789abcdefULL);
  EXPECT_EQ(sessionIdFromHex("0123456789ABCDEF"), 0x0123456789abcdefULL);
  EXPECT_EQ(sessionIdFromHex("ffffffffffffffff"), ~std::uint64_t(0));
  EXPECT_FALSE(sessionIdFromHex("0123456789abcde"));
  EXPECT_FALSE(sessionIdFromHex("0123456789abcdef0"));
  EXPECT_FALSE(sessionIdFromHex("0123456789abcdeg"));
  EXPECT_FALSE(sessionIdFromHex(""));
  EXPECT_FALSE(sessionIdFromHex("0x23456789abcdef"));
}

TEST(PacketIds, SessionKeyFromHex) {
  std::string hex;
  for (int i = 0; i < 32; ++i) hex += "0123456789abcdef"[(i * 7 + 3) / 16 % 16], hex += "0123456789abcdef"[(i * 7 + 3) % 16];
  const auto key = SessionKey::fromHex(hex);
  ASSERT_TRUE(key);
  EXPECT_EQ(key->bytes(), testKey().bytes());
  std::string upper = hex;
  for (char& c : upper) c = char(std::toupper(static_cast<unsigned char>(c)));
  EXPECT_EQ(SessionKey::fromHex(upper)->bytes(), testKey().bytes());
  EXPECT_FALSE(SessionKey::fromHex(hex.substr(1)));
  EXPECT_FALSE(SessionKey::fromHex(hex + "0"));
  std::string bad = hex;
  bad[10] = 'z';
  EXPECT_FALSE(SessionKey::fromHex(bad));
}

TEST(PacketIds, EveryDropReasonHasItsOwnName) {
  std::set<std::string_view> names;
  for (int r = 0; r <= int(DropReason::outOfMemory); ++r) {
    const std::string_view name = toString(DropReason(r));
    EXPECT_FALSE(name.empty());
    EXPECT_NE(name, "unknown drop reason");
    names.insert(name);
  }
  EXPECT_EQ(names.size(), std::size_t(DropReason::outOfMemory) + 1);
}

// ---- round trips ------------------------------------------------------------------------------

TEST(PacketRoundTrip, RawTileIsBitExactAtTheLargestCount) {
  for (Field field : {Field::x, Field::v}) {
    auto values = randomValues(maxRawValues(PacketType::tile), 1e3, 3);
    values[0] = -0.0;
    values[1] = std::numeric_limits<double>::denorm_min();
    values[2] = -1e-310;
    values[3] = std::numeric_limits<double>::max();
    values[4] = std::numeric_limits<double>::lowest();
    values[5] = 0.0;
    const Packet sent = tilePacket({kTile, field, Encoding::raw, values, {}, {}});
    const auto d = encodePacket(testKey(), sent);
    ASSERT_TRUE(d);
    EXPECT_EQ(d->size(), kMaxDatagram);
    EXPECT_EQ(std::size_t((*d)[0]), kPacketVersion);
    const DecodeResult got = decodePacket(testKey(), kSession, *d);
    ASSERT_TRUE(got) << toString(got.reason);
    EXPECT_EQ(got.packet, sent);
    EXPECT_EQ(got.packet.type(), PacketType::tile);
    const auto& p = std::get<TilePayload>(got.packet.body);
    EXPECT_TRUE(sameBits(p.values, values));
    std::vector<double> out(values.size());
    EXPECT_EQ(reconstruct(p, {}, out), DropReason::none);
    EXPECT_TRUE(sameBits(out, values));
  }
  // One more does not fit.
  const auto values = randomValues(maxRawValues(PacketType::tile) + 1, 1, 3);
  EXPECT_FALSE(encodePacket(testKey(), tilePacket({kTile, Field::x, Encoding::raw, values, {}, {}})));
}

TEST(PacketRoundTrip, HandoffIsBitExactAtTheLargestCount) {
  for (Field field : {Field::x, Field::v}) {
    auto values = randomValues(maxRawValues(PacketType::handoff), 1e-3, 4);
    values[7] = -0.0;
    values[8] = 4e-320;
    const Packet sent{testHeader(), HandoffPayload{0xfedcba9876543210ULL, {kTile, field, Encoding::raw, values, {}, {}}}};
    const auto d = encodePacket(testKey(), sent);
    ASSERT_TRUE(d);
    EXPECT_LE(d->size(), kMaxDatagram);
    const DecodeResult got = decodePacket(testKey(), kSession, *d);
    ASSERT_TRUE(got) << toString(got.reason);
    EXPECT_EQ(got.packet, sent);
    EXPECT_EQ(got.packet.type(), PacketType::handoff);
    EXPECT_TRUE(sameBits(std::get<HandoffPayload>(got.packet.body).state.values, values));
  }
  const auto values = randomValues(maxRawValues(PacketType::handoff) + 1, 1, 4);
  EXPECT_FALSE(encodePacket(testKey(), Packet{testHeader(), HandoffPayload{1, {kTile, Field::x, Encoding::raw, values, {}, {}}}}));
  // A hand-off is exact: never quantised.
  const auto q = quantise(kTile, Field::x, randomValues(10, 1, 4), {16, 1, std::nullopt});
  ASSERT_TRUE(q);
  EXPECT_FALSE(encodePacket(testKey(), Packet{testHeader(), HandoffPayload{1, *q}}));
}

TEST(PacketRoundTrip, ProposalsOfPlansAndPokesAreExact) {
  for (const auto& [version, step] : {std::pair<std::uint64_t, std::uint64_t>{0, 0}, {1, 2}, {0xfedcba9876543210ULL, ~std::uint64_t(0)}}) {
    const Packet sent{testHeader(), ProposalPayload{ProposalSubject::plan, version, step, std::nullopt}};
    const auto d = encodePacket(testKey(), sent);
    ASSERT_TRUE(d);
    EXPECT_EQ(d->size(), kPacketHeaderBytes + kProposalBodyBytes + kPacketTagBytes);
    const DecodeResult got = decodePacket(testKey(), kSession, *d);
    ASSERT_TRUE(got) << toString(got.reason);
    EXPECT_EQ(got.packet, sent);
    EXPECT_EQ(got.packet.type(), PacketType::proposal);
  }
  Poke poke = testPoke();
  poke.onsetSeconds = 0.1 + 0.2;  // bit for bit, not to a printed precision
  const Packet sent{testHeader(), ProposalPayload{ProposalSubject::poke, pokeId(poke), 40, poke}};
  const auto d = encodePacket(testKey(), sent);
  ASSERT_TRUE(d);
  EXPECT_EQ(d->size(), kPacketHeaderBytes + kProposalBodyBytes + kPokeBytes + kPacketTagBytes);
  const DecodeResult got = decodePacket(testKey(), kSession, *d);
  ASSERT_TRUE(got) << toString(got.reason);
  EXPECT_EQ(got.packet, sent);
  // The encoder refuses what the decoder would drop: a wrong id, an invalid poke, a plan with a poke.
  EXPECT_FALSE(encodePacket(testKey(), Packet{testHeader(), ProposalPayload{ProposalSubject::poke, pokeId(poke) + 1, 40, poke}}));
  Poke bad = poke;
  bad.durationSeconds = -1;
  EXPECT_FALSE(encodePacket(testKey(), Packet{testHeader(), ProposalPayload{ProposalSubject::poke, pokeId(bad), 40, bad}}));
  EXPECT_FALSE(encodePacket(testKey(), Packet{testHeader(), ProposalPayload{ProposalSubject::plan, 2, 40, poke}}));
  EXPECT_FALSE(encodePacket(testKey(), Packet{testHeader(), ProposalPayload{ProposalSubject::poke, 2, 40, std::nullopt}}));
  // A poke in force: its id names the poke first heard of, not the one carried (its onset moved).
  const Packet inForce{testHeader(), ProposalPayload{ProposalSubject::pokeInForce, pokeId(testPoke()), 40, poke}};
  const auto f = encodePacket(testKey(), inForce);
  ASSERT_TRUE(f);
  const DecodeResult back = decodePacket(testKey(), kSession, *f);
  ASSERT_TRUE(back) << toString(back.reason);
  EXPECT_EQ(back.packet, inForce);
  EXPECT_FALSE(encodePacket(testKey(), Packet{testHeader(), ProposalPayload{ProposalSubject::pokeInForce, 2, 40, bad}}));
  // Each subject's ack names its own tile and field.
  std::set<std::pair<std::uint32_t, Field>> acks;
  for (const auto subject : {ProposalSubject::plan, ProposalSubject::poke, ProposalSubject::pokeInForce}) {
    const auto [tile, field] = proposalAckTile(subject);
    acks.insert({tile.code(), field});
  }
  EXPECT_EQ(acks.size(), 3u);
}

TEST(PacketIds, PokeIdsTellPokesApart) {
  const Poke poke = testPoke();
  EXPECT_EQ(pokeId(poke), pokeId(testPoke()));
  Poke later = poke;
  later.onsetSeconds = std::nextafter(poke.onsetSeconds, 1.0);
  Poke elsewhere = poke;
  elsewhere.face += 1;
  EXPECT_NE(pokeId(later), pokeId(poke));
  EXPECT_NE(pokeId(elsewhere), pokeId(poke));
}

TEST(PacketRoundTrip, AckAtTheLargestCount) {
  AckPayload ack;
  std::mt19937_64 rng(5);
  for (std::size_t i = 0; i < kMaxAckEntries; ++i) {
    const int depth = int(rng() % (kMaxLevel + 1));
    const int side = 1 << depth;
    ack.entries.push_back({TileId{int(rng() % 2), depth, int(rng() % std::uint64_t(side)), int(rng() % std::uint64_t(side))},
                           Field(rng() % 2), rng(), AckKind(rng() % 3)});
  }
  const Packet sent{testHeader(), ack};
  const auto d = encodePacket(testKey(), sent);
  ASSERT_TRUE(d);
  EXPECT_LE(d->size(), kMaxDatagram);
  const DecodeResult got = decodePacket(testKey(), kSession, *d);
  ASSERT_TRUE(got) << toString(got.reason);
  EXPECT_EQ(got.packet, sent);
  EXPECT_EQ(got.packet.type(), PacketType::ack);
  EXPECT_TRUE(decodePacket(testKey(), kSession, *encodePacket(testKey(), Packet{testHeader(), AckPayload{}})));
  ack.entries.push_back(ack.entries.front());
  EXPECT_FALSE(encodePacket(testKey(), Packet{testHeader(), ack}));
}

// Every combination of bits, delta, zstd and field, at maxQuantisedValues(bits) values with the
// worst differences the bound allows (|value - base| <= scale): it fits, decodes, and every
// reconstruction is within quantum/2 and equal bit for bit to the sender's own.
TEST(PacketRoundTrip, QuantisedWithinHalfAQuantumAtTheLargestCount) {
  std::uint64_t seed = 100;
  for (int bits : {1, 2, 5, 12, 16, 24, 31, 32})
    for (bool delta : {false, true})
      for (bool compress : {false, true})
        for (Field field : {Field::x, Field::v}) {
          SCOPED_TRACE("bits " + std::to_string(bits) + (delta ? " delta" : "") + (compress ? " zstd" : ""));
          const double scale = 3.5;
          const std::size_t n = maxQuantisedValues(bits);
          ASSERT_GT(n, 0u);
          const auto base = delta ? randomValues(n, 100.0, seed++) : std::vector<double>{};
          auto values = randomValues(n, scale, seed++);
          values[0] = scale;  // the extremes of the bound
          values[1] = -scale;
          if (delta)
            for (std::size_t i = 0; i < n; ++i) values[i] += base[i];
          const Quantisation q{bits, scale, delta ? std::optional<std::uint64_t>(990) : std::nullopt};
          const auto payload = quantise(kTile, field, values, q, base);
          ASSERT_TRUE(payload);
          const auto d = encodePacket(testKey(), tilePacket(*payload), {compress});
          ASSERT_TRUE(d);
          EXPECT_LE(d->size(), kMaxDatagram);
          const auto body = detail::openBody(testKey(), *d);
          ASSERT_TRUE(body);
          const bool zstdUsed = (std::uint8_t((*body)[kTileBodyPrefixBytes + 1]) & 2) != 0;
          if (!compress) {
            EXPECT_FALSE(zstdUsed);
          }
          const DecodeResult got = decodePacket(testKey(), kSession, *d);
          ASSERT_TRUE(got) << toString(got.reason);
          const auto& p = std::get<TilePayload>(got.packet.body);
          EXPECT_EQ(p, *payload);
          std::vector<double> received(n), own(n);
          ASSERT_EQ(reconstruct(p, base, received), DropReason::none);
          ASSERT_EQ(reconstruct(*payload, base, own), DropReason::none);
          EXPECT_TRUE(sameBits(received, own));
          const double quantum = std::ldexp(scale, -bits);
          for (std::size_t i = 0; i < n; ++i) ASSERT_LE(std::fabs(received[i] - values[i]), quantum / 2) << i;
        }
}

TEST(PacketRoundTrip, ZstdIsUsedOnlyWhenItIsSmaller) {
  // A tile that repeats itself (a pattern of four values) compresses; the datagram shrinks.
  std::vector<double> smooth(72), base(72, 0.0);
  for (std::size_t i = 0; i < smooth.size(); ++i) smooth[i] = 1e-3 * double(i % 4);
  const auto p = quantise(kTile, Field::x, smooth, {20, 1.0, 5}, base);
  ASSERT_TRUE(p);
  const auto packed = encodePacket(testKey(), tilePacket(*p), {true});
  const auto plain = encodePacket(testKey(), tilePacket(*p), {false});
  ASSERT_TRUE(packed && plain);
  EXPECT_LT(packed->size(), plain->size());
  EXPECT_TRUE(std::uint8_t((*detail::openBody(testKey(), *packed))[kTileBodyPrefixBytes + 1]) & 2);
  EXPECT_EQ(std::get<TilePayload>(decodePacket(testKey(), kSession, *packed).packet.body), *p);
  // Incompressible: a few random 32-bit integers; zstd would only add its frame.
  const auto noisy = quantise(kTile, Field::x, randomValues(8, 1.0, 6), {32, 1.0, std::nullopt});
  ASSERT_TRUE(noisy);
  const auto d = encodePacket(testKey(), tilePacket(*noisy), {true});
  ASSERT_TRUE(d);
  EXPECT_FALSE(std::uint8_t((*detail::openBody(testKey(), *d))[kTileBodyPrefixBytes + 1]) & 2);
}

// A coarse tile's values (a thousand and more): the varint stream may exceed what a body holds
// as it is, up to kMaxQuantisedStreamBytes, when zstd makes it fit; never without zstd.
TEST(PacketRoundTrip, LongStreamsTravelOnlyCompressed) {
  std::vector<double> values(2000), base(2000, 0.5);
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = 0.5 + 1e-3 * double(i % 3);
  const auto p = quantise(kTile, Field::x, values, {16, 1.0, 9}, base);
  ASSERT_TRUE(p);
  const auto packed = encodePacket(testKey(), tilePacket(*p), {true});
  ASSERT_TRUE(packed);
  EXPECT_LE(packed->size(), kMaxDatagram);
  EXPECT_EQ(std::get<TilePayload>(decodePacket(testKey(), kSession, *packed).packet.body), *p);
  EXPECT_FALSE(encodePacket(testKey(), tilePacket(*p), {false})) << "2000 varints do not fit a body as they are";
  const std::vector<double> tooMany(kMaxQuantisedStreamBytes + 1, 0.0);
  EXPECT_FALSE(encodePacket(testKey(), tilePacket(*quantise(kTile, Field::x, tooMany, {16, 1.0, std::nullopt})), {true}))
      << "beyond the decompression bound";
}

// Whenever quantise accepts, the bound holds, over magnitudes from far below to far above the
// quantum and bases far from zero.
TEST(PacketQuantise, ErrorBoundOverWideRanges) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(-1, 1);
  int accepted = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const int bits = 1 + int(rng() % 32);
    const double scale = std::ldexp(1.0 + unit(rng) * 0.5, int(rng() % 40) - 20);
    const bool delta = rng() % 2;
    std::vector<double> values(16), base;
    const int spread = int(rng() % 60) - 30;
    for (double& v : values) v = std::ldexp(unit(rng), spread);
    if (delta) {
      base.resize(values.size());
      const int far = int(rng() % 80) - 20;
      for (std::size_t i = 0; i < values.size(); ++i) {
        base[i] = std::ldexp(unit(rng), far);
        values[i] += base[i];
      }
    }
    const Quantisation q{bits, scale, delta ? std::optional<std::uint64_t>(1) : std::nullopt};
    const auto p = quantise(kTile, Field::x, values, q, base);
    if (!p) continue;
    ++accepted;
    std::vector<double> out(values.size());
    ASSERT_EQ(reconstruct(*p, base, out), DropReason::none);
    for (std::size_t i = 0; i < values.size(); ++i) ASSERT_LE(std::fabs(out[i] - values[i]), q.quantum() / 2);
    for (std::int64_t v : p->quanta) ASSERT_LE(std::llabs(v), kMaxQuantisedInteger);
  }
  EXPECT_GT(accepted, 500);
}

TEST(PacketQuantise, RefusesWhatCannotTravel) {
  const Quantisation q{16, 1.0, std::nullopt};
  const std::vector<double> ok{0.5, -0.25};
  EXPECT_TRUE(quantise(kTile, Field::x, ok, q));
  for (double bad : {std::nan(""), std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()})
    EXPECT_FALSE(quantise(kTile, Field::x, std::vector<double>{0.0, bad}, q));
  EXPECT_FALSE(quantise(kTile, Field::x, std::vector<double>{1e12}, q));  // |q| = 6.5e16 > 2^52
  EXPECT_TRUE(quantise(kTile, Field::x, std::vector<double>{std::ldexp(1.0, 36)}, q));  // |q| = 2^52
  EXPECT_FALSE(quantise(kTile, Field::x, std::vector<double>{std::ldexp(1.0, 36) + 1}, q));
  EXPECT_FALSE(quantise(kTile, Field::x, ok, {0, 1.0, std::nullopt}));
  EXPECT_FALSE(quantise(kTile, Field::x, ok, {33, 1.0, std::nullopt}));
  EXPECT_FALSE(quantise(kTile, Field::x, ok, {16, 0.0, std::nullopt}));
  EXPECT_FALSE(quantise(kTile, Field::x, ok, {16, -1.0, std::nullopt}));
  EXPECT_FALSE(quantise(kTile, Field::x, ok, {16, std::nan(""), std::nullopt}));
  EXPECT_FALSE(quantise(kTile, Field::x, ok, {32, 1e-320, std::nullopt}));  // the quantum underflows to 0
  const std::vector<double> base{0.0, 0.0};
  EXPECT_FALSE(quantise(kTile, Field::x, ok, q, base));                       // a base without a base step
  EXPECT_FALSE(quantise(kTile, Field::x, ok, {16, 1.0, 3}));                  // a base step without a base
  EXPECT_FALSE(quantise(kTile, Field::x, ok, {16, 1.0, 3}, std::vector<double>{0.0}));
  EXPECT_FALSE(quantise(kTile, Field::x, ok, {16, 1.0, 3}, std::vector<double>{0.0, std::nan("")}));
  EXPECT_TRUE(quantise(kTile, Field::x, ok, {16, 1.0, 3}, base));
}

TEST(PacketReconstruct, LengthsAndOverflowAreErrors) {
  const auto p = quantise(kTile, Field::x, std::vector<double>{0.5, -0.25}, {16, 1.0, 3}, std::vector<double>{1.0, 2.0});
  ASSERT_TRUE(p);
  std::vector<double> out(2, 99.0);
  EXPECT_EQ(reconstruct(*p, std::vector<double>{1.0}, out), DropReason::baseLengthMismatch);
  EXPECT_EQ(reconstruct(*p, {}, out), DropReason::baseLengthMismatch);
  std::vector<double> shortOut(1);
  EXPECT_EQ(reconstruct(*p, std::vector<double>{1.0, 2.0}, shortOut), DropReason::outputLengthMismatch);
  EXPECT_EQ(out, (std::vector<double>{99.0, 99.0}));  // untouched
  const auto a = quantise(kTile, Field::x, std::vector<double>{0.5, -0.25}, {16, 1.0, std::nullopt});
  EXPECT_EQ(reconstruct(*a, std::vector<double>{1.0, 2.0}, out), DropReason::baseLengthMismatch);
  const TilePayload raw{kTile, Field::x, Encoding::raw, {1.0, 2.0}, {}, {}};
  EXPECT_EQ(reconstruct(raw, std::vector<double>{1.0, 2.0}, out), DropReason::baseLengthMismatch);
  // A valid datagram whose reconstruction overflows: q * quantum beyond the doubles.
  TilePayload huge{kTile, Field::x, Encoding::quantised, {}, {1, 1e300, std::nullopt}, {kMaxQuantisedInteger, 1}};
  const auto d = encodePacket(testKey(), tilePacket(huge));
  ASSERT_TRUE(d);
  const DecodeResult got = decodePacket(testKey(), kSession, *d);
  ASSERT_TRUE(got);
  EXPECT_EQ(reconstruct(std::get<TilePayload>(got.packet.body), {}, out), DropReason::nonFiniteValue);
  EXPECT_EQ(out, (std::vector<double>{99.0, 99.0}));
}

TEST(PacketEncode, RefusesWhatTheDecoderWouldDrop) {
  const std::vector<double> values{1.0, 2.0};
  for (double bad : {std::nan(""), std::numeric_limits<double>::infinity()}) {
    EXPECT_FALSE(encodePacket(testKey(), tilePacket({kTile, Field::x, Encoding::raw, {1.0, bad}, {}, {}})));
    Packet p = tilePacket({kTile, Field::x, Encoding::raw, values, {}, {}});
    p.header.time = bad;
    EXPECT_FALSE(encodePacket(testKey(), p));
  }
  EXPECT_FALSE(encodePacket(testKey(), tilePacket({kTile, Field::x, Encoding::raw, {}, {}, {}})));
  EXPECT_FALSE(encodePacket(testKey(), tilePacket({TileId{0, kMaxLevel + 1, 0, 0}, Field::x, Encoding::raw, values, {}, {}})));
  EXPECT_FALSE(encodePacket(testKey(), tilePacket({TileId{2, 1, 0, 0}, Field::x, Encoding::raw, values, {}, {}})));
  EXPECT_FALSE(encodePacket(testKey(), tilePacket({kTile, Field(2), Encoding::raw, values, {}, {}})));
  EXPECT_FALSE(encodePacket(testKey(), tilePacket({kTile, Field::x, Encoding(2), values, {}, {}})));
  EXPECT_FALSE(encodePacket(testKey(), tilePacket({kTile, Field::x, Encoding::quantised, {}, {0, 1.0, {}}, {1, 2}})));
  EXPECT_FALSE(encodePacket(testKey(), tilePacket({kTile, Field::x, Encoding::quantised, {}, {16, 1.0, {}}, {kMaxQuantisedInteger + 1}})));
  // A quantised stream too long for one datagram: large integers at many nodes.
  const std::vector<std::int64_t> big(600, kMaxQuantisedInteger);
  EXPECT_FALSE(encodePacket(testKey(), tilePacket({kTile, Field::x, Encoding::quantised, {}, {16, 1.0, {}}, big}), {false}));
}

// ---- hostile bytes ----------------------------------------------------------------------------

TEST(PacketHostile, EverySingleByteCorruptionIsRejected) {
  std::mt19937_64 rng(11);
  for (const Bytes& valid : validDatagrams()) {
    ASSERT_TRUE(decodePacket(testKey(), kSession, valid));
    for (std::size_t i = 0; i < valid.size(); ++i)
      for (std::uint8_t mask : {std::uint8_t(0x01), std::uint8_t(0x80), std::uint8_t(0xFF), std::uint8_t(1 + rng() % 255)}) {
        Bytes bad = valid;
        bad[i] ^= std::byte{mask};
        const DecodeResult got = decodePacket(testKey(), kSession, bad);
        ASSERT_FALSE(got) << "byte " << i << " ^ " << int(mask);
        if (i == 0) {
          EXPECT_EQ(got.reason, DropReason::badVersion);
        } else if (i >= 8 && i < 16) {
          EXPECT_EQ(got.reason, DropReason::wrongSession);
        } else if (i >= 16) {
          EXPECT_EQ(got.reason, DropReason::unauthenticated);
        }
      }
  }
}

TEST(PacketHostile, TruncationsAndAppendedBytesAreRejected) {
  for (const Bytes& valid : validDatagrams()) {
    for (std::size_t n = 0; n < valid.size(); ++n) {
      const DecodeResult got = decodePacket(testKey(), kSession, std::span(valid).first(n));
      ASSERT_FALSE(got) << n;
      if (n < kPacketHeaderBytes + kPacketTagBytes) {
        EXPECT_EQ(got.reason, DropReason::truncated);
      }
    }
    for (std::size_t extra = 1; extra <= 16; ++extra) {
      Bytes longer = valid;
      longer.resize(valid.size() + extra, std::byte{0});
      ASSERT_FALSE(decodePacket(testKey(), kSession, longer)) << extra;
    }
  }
  Bytes huge(kMaxDatagram + 1, std::byte{1});
  EXPECT_EQ(decodePacket(testKey(), kSession, huge).reason, DropReason::oversized);
}

TEST(PacketHostile, GarbageOfEveryLengthIsRejected) {
  std::mt19937_64 rng(13);
  for (std::size_t n = 0; n <= 1300; ++n) {
    Bytes junk(n);
    for (std::byte& b : junk) b = std::byte(std::uint8_t(rng()));
    ASSERT_FALSE(decodePacket(testKey(), kSession, junk)) << n;
    // With a plausible header, it gets as far as the tag.
    if (n >= kPacketHeaderBytes + kPacketTagBytes && n <= kMaxDatagram) {
      junk[0] = std::byte{kPacketVersion};
      junk[1] = std::byte{std::uint8_t(1 + n % 3)};
      for (int i = 0; i < 8; ++i) junk[std::size_t(8 + i)] = std::byte(std::uint8_t(kSession >> (8 * i)));
      ASSERT_EQ(decodePacket(testKey(), kSession, junk).reason, DropReason::unauthenticated) << n;
    }
  }
}

TEST(PacketHostile, AnotherSessionOrKeyIsRejected) {
  for (const Bytes& valid : validDatagrams()) {
    EXPECT_EQ(decodePacket(testKey(), kSession + 1, valid).reason, DropReason::wrongSession);
    EXPECT_EQ(decodePacket(testKey(1), kSession, valid).reason, DropReason::unauthenticated);
  }
  // Sealed with another key under the right session id.
  const auto other = encodePacket(testKey(1), tilePacket({kTile, Field::x, Encoding::raw, {1.0}, {}, {}}));
  ASSERT_TRUE(other);
  EXPECT_EQ(decodePacket(testKey(), kSession, *other).reason, DropReason::unauthenticated);
  EXPECT_TRUE(decodePacket(testKey(1), kSession, *other));
}

// ---- authentic but malformed bodies -----------------------------------------------------------

constexpr std::uint8_t kTileType = 1, kAckType = 2, kHandoffType = 3, kProposalType = 4;

TEST(PacketMalformed, HeaderFields) {
  EXPECT_EQ(decodeSealed(0, Body{}.tile(kTile.code(), 0, 0, 1).f64(1).bytes), DropReason::badType);
  EXPECT_EQ(decodeSealed(5, Body{}.tile(kTile.code(), 0, 0, 1).f64(1).bytes), DropReason::badType);
  PacketHeader h = testHeader();
  h.time = std::numeric_limits<double>::infinity();
  EXPECT_EQ(decodeSealed(kTileType, Body{}.tile(kTile.code(), 0, 0, 1).f64(1).bytes, h), DropReason::nonFiniteTime);
  EXPECT_EQ(decodeSealed(kTileType, Body{}.tile(kTile.code(), 0, 0, 1).f64(1).bytes), DropReason::none);  // the control
}

TEST(PacketMalformed, TileAndHandoffBodies) {
  const std::uint32_t code = kTile.code();
  EXPECT_EQ(decodeSealed(kTileType, {}), DropReason::truncatedBody);
  EXPECT_EQ(decodeSealed(kTileType, Body{}.u32(code).u8(0).u8(0).bytes), DropReason::truncatedBody);
  EXPECT_EQ(decodeSealed(kHandoffType, Body{}.tile(code, 0, 0, 1).u32(0).bytes), DropReason::truncatedBody);
  const std::uint32_t beyond = TileId{1, kMaxLevel, (1 << kMaxLevel) - 1, (1 << kMaxLevel) - 1}.code() + 1;
  EXPECT_EQ(decodeSealed(kTileType, Body{}.tile(beyond, 0, 0, 1).f64(1).bytes), DropReason::badTileCode);
  EXPECT_EQ(decodeSealed(kTileType, Body{}.tile(0xFFFFFFFFu, 0, 0, 1).f64(1).bytes), DropReason::badTileCode);
  EXPECT_EQ(decodeSealed(kTileType, Body{}.tile(code, 2, 0, 1).f64(1).bytes), DropReason::badField);
  EXPECT_EQ(decodeSealed(kTileType, Body{}.tile(code, 0, 2, 1).f64(1).bytes), DropReason::badEncoding);
  EXPECT_EQ(decodeSealed(kHandoffType, Body{}.tile(code, 0, 1, 1).u64(3).quantised(8, 0, 1, 0).q(1).bytes),
            DropReason::badEncoding);
  EXPECT_EQ(decodeSealed(kHandoffType, Body{}.tile(code, 0, 0, 1).u64(3).f64(1).bytes), DropReason::none);
  // Raw counts: 0, beyond what the body holds, beyond what a datagram holds; trailing bytes.
  EXPECT_EQ(decodeSealed(kTileType, Body{}.tile(code, 0, 0, 0).bytes), DropReason::countOutOfRange);
  EXPECT_EQ(decodeSealed(kTileType, Body{}.tile(code, 0, 0, 3).f64(1).f64(2).bytes), DropReason::countOutOfRange);
  Body many;
  many.tile(code, 0, 0, 143);
  for (int i = 0; i < 142; ++i) many.f64(i);
  EXPECT_EQ(decodeSealed(kTileType, many.bytes), DropReason::countOutOfRange);
  EXPECT_EQ(decodeSealed(kTileType, Body{}.tile(code, 0, 0, 65535).f64(1).bytes), DropReason::countOutOfRange);
  EXPECT_EQ(decodeSealed(kTileType, Body{}.tile(code, 0, 0, 1).f64(1).u8(0).bytes), DropReason::trailingBytes);
  EXPECT_EQ(decodeSealed(kTileType, Body{}.tile(code, 0, 0, 2).f64(1).f64(std::nan("")).bytes), DropReason::nonFiniteValue);
  EXPECT_EQ(decodeSealed(kTileType, Body{}.tile(code, 0, 0, 1).f64(-std::numeric_limits<double>::infinity()).bytes),
            DropReason::nonFiniteValue);
}

TEST(PacketMalformed, QuantisedBodies) {
  const std::uint32_t code = kTile.code();
  const auto qt = [&](std::uint16_t count) { return Body{}.tile(code, 1, 1, count); };
  EXPECT_EQ(decodeSealed(kTileType, qt(2).quantised(8, 0, 1, 0).q(3).q(-3).bytes), DropReason::none);  // the control
  EXPECT_EQ(decodeSealed(kTileType, qt(2).u8(8).u8(0).f64(1).bytes), DropReason::truncatedBody);
  EXPECT_EQ(decodeSealed(kTileType, qt(1).quantised(0, 0, 1, 0).q(1).bytes), DropReason::bitsOutOfRange);
  EXPECT_EQ(decodeSealed(kTileType, qt(1).quantised(33, 0, 1, 0).q(1).bytes), DropReason::bitsOutOfRange);
  EXPECT_EQ(decodeSealed(kTileType, qt(1).quantised(8, 4, 1, 0).q(1).bytes), DropReason::badFlags);
  EXPECT_EQ(decodeSealed(kTileType, qt(1).quantised(8, 0x80, 1, 0).q(1).bytes), DropReason::badFlags);
  for (double scale : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity(), 1e-320})
    EXPECT_EQ(decodeSealed(kTileType, qt(1).quantised(32, 0, scale, 0).q(1).bytes), DropReason::badScale) << scale;
  EXPECT_EQ(decodeSealed(kTileType, qt(1).quantised(8, 0, 1, 5).q(1).bytes), DropReason::badBaseStep);
  EXPECT_EQ(decodeSealed(kTileType, qt(1).quantised(8, 1, 1, 5).q(1).bytes), DropReason::none);
  EXPECT_EQ(decodeSealed(kTileType, qt(0).quantised(8, 0, 1, 0).bytes), DropReason::countOutOfRange);
  EXPECT_EQ(decodeSealed(kTileType, qt(std::uint16_t(kMaxQuantisedStreamBytes + 1)).quantised(8, 0, 1, 0).q(1).bytes),
            DropReason::countOutOfRange);
  // Without zstd a body holds at most kMaxPlainStreamBytes varints: a larger count is refused
  // before any is read.
  EXPECT_EQ(decodeSealed(kTileType, qt(std::uint16_t(kMaxPlainStreamBytes + 1)).quantised(8, 0, 1, 0).q(1).bytes),
            DropReason::countOutOfRange);
  // Varints: running past the end, over 8 bytes, overlong, beyond 2^52.
  EXPECT_EQ(decodeSealed(kTileType, qt(3).quantised(8, 0, 1, 0).q(1).q(2).bytes), DropReason::badVarint);
  EXPECT_EQ(decodeSealed(kTileType, qt(2).quantised(8, 0, 1, 0).q(1).u8(0x80).bytes), DropReason::badVarint);
  Body nine = qt(1).quantised(8, 0, 1, 0);
  for (int i = 0; i < 8; ++i) nine.u8(0x81);
  EXPECT_EQ(decodeSealed(kTileType, nine.u8(0x01).bytes), DropReason::badVarint);
  EXPECT_EQ(decodeSealed(kTileType, qt(1).quantised(8, 0, 1, 0).u8(0x82).u8(0x00).bytes), DropReason::badVarint);
  EXPECT_EQ(decodeSealed(kTileType, qt(1).quantised(8, 0, 1, 0).q(kMaxQuantisedInteger).bytes), DropReason::none);
  EXPECT_EQ(decodeSealed(kTileType, qt(1).quantised(8, 0, 1, 0).q(-kMaxQuantisedInteger).bytes), DropReason::none);
  EXPECT_EQ(decodeSealed(kTileType, qt(1).quantised(8, 0, 1, 0).q(kMaxQuantisedInteger + 1).bytes), DropReason::valueOutOfRange);
  EXPECT_EQ(decodeSealed(kTileType, qt(1).quantised(8, 0, 1, 0).q(-kMaxQuantisedInteger - 1).bytes), DropReason::valueOutOfRange);
  EXPECT_EQ(decodeSealed(kTileType, qt(2).quantised(8, 0, 1, 0).q(1).q(2).q(3).bytes), DropReason::trailingBytes);
}

TEST(PacketMalformed, ZstdFrames) {
  const std::uint32_t code = kTile.code();
  const auto qz = [&](std::uint16_t count) { return Body{}.tile(code, 0, 1, count).quantised(8, 2, 1, 0); };
  const Bytes stream = Body{}.q(5).q(-7).q(0).bytes;
  const Bytes frame = detail::zstdFrame(stream);
  ASSERT_FALSE(frame.empty());
  EXPECT_EQ(decodeSealed(kTileType, qz(3).raw(frame).bytes), DropReason::none);  // the control
  EXPECT_EQ(decodeSealed(kTileType, qz(2).raw(frame).bytes), DropReason::trailingBytes);
  EXPECT_EQ(decodeSealed(kTileType, qz(4).raw(frame).bytes), DropReason::badVarint);
  Bytes framePlus = frame;
  framePlus.push_back(std::byte{0});
  EXPECT_EQ(decodeSealed(kTileType, qz(3).raw(framePlus).bytes), DropReason::badZstdFrame);
  Bytes twoFrames = frame;
  twoFrames.insert(twoFrames.end(), frame.begin(), frame.end());
  EXPECT_EQ(decodeSealed(kTileType, qz(3).raw(twoFrames).bytes), DropReason::badZstdFrame);
  EXPECT_EQ(decodeSealed(kTileType, qz(3).raw(Bytes(frame.begin(), frame.end() - 1)).bytes), DropReason::badZstdFrame);
  EXPECT_EQ(decodeSealed(kTileType, qz(3).bytes), DropReason::badZstdFrame);
  std::mt19937_64 rng(17);
  for (int trial = 0; trial < 50; ++trial) {
    Bytes junk(1 + rng() % 64);
    for (std::byte& b : junk) b = std::byte(std::uint8_t(rng()));
    EXPECT_EQ(decodeSealed(kTileType, qz(3).raw(junk).bytes), DropReason::badZstdFrame);
    junk.insert(junk.begin(), {std::byte{0x28}, std::byte{0xB5}, std::byte{0x2F}, std::byte{0xFD}});
    const DropReason r = decodeSealed(kTileType, qz(3).raw(junk).bytes);
    EXPECT_TRUE(r == DropReason::badZstdFrame || r == DropReason::zstdTooLarge) << toString(r);
  }
  // A bomb: a small frame of a megabyte of zeros. And one just past the bound.
  const Bytes bomb = detail::zstdFrame(Bytes(1 << 20, std::byte{0}));
  ASSERT_LT(bomb.size(), 1000u);
  EXPECT_EQ(decodeSealed(kTileType, qz(3).raw(bomb).bytes), DropReason::zstdTooLarge);
  const Bytes over = detail::zstdFrame(Bytes(kMaxQuantisedStreamBytes + 1, std::byte{0}));
  EXPECT_EQ(decodeSealed(kTileType, qz(3).raw(over).bytes), DropReason::zstdTooLarge);
  // Exactly at the bound: kMaxQuantisedStreamBytes zero varints decode.
  const Bytes atBound = detail::zstdFrame(Bytes(kMaxQuantisedStreamBytes, std::byte{0}));
  EXPECT_EQ(decodeSealed(kTileType, qz(std::uint16_t(kMaxQuantisedStreamBytes)).raw(atBound).bytes), DropReason::none);
}

TEST(PacketMalformed, AckBodies) {
  const std::uint32_t code = kTile.code();
  const auto entry = [&](Body& b, std::uint32_t c, std::uint8_t field, std::uint8_t kind) { b.u32(c).u64(9).u8(field).u8(kind); };
  Body good;
  good.u16(1);
  entry(good, code, 1, 1);
  EXPECT_EQ(decodeSealed(kAckType, good.bytes), DropReason::none);
  EXPECT_EQ(decodeSealed(kAckType, Body{}.u8(1).bytes), DropReason::truncatedBody);
  Body shortOne;
  shortOne.u16(2);
  entry(shortOne, code, 0, 0);
  EXPECT_EQ(decodeSealed(kAckType, shortOne.bytes), DropReason::countOutOfRange);
  Body tooMany;
  tooMany.u16(std::uint16_t(kMaxAckEntries + 1));
  for (std::size_t i = 0; i < kMaxAckEntries; ++i) entry(tooMany, code, 0, 0);
  EXPECT_EQ(decodeSealed(kAckType, tooMany.bytes), DropReason::countOutOfRange);
  Body trailing = good;
  trailing.u8(0);
  EXPECT_EQ(decodeSealed(kAckType, trailing.bytes), DropReason::trailingBytes);
  Body badCode, badField, badKind;
  badCode.u16(1);
  badField.u16(1);
  badKind.u16(1);
  entry(badCode, 0xFFFFFFF0u, 0, 0);
  entry(badField, code, 2, 0);
  entry(badKind, code, 0, 3);
  EXPECT_EQ(decodeSealed(kAckType, badCode.bytes), DropReason::badTileCode);
  EXPECT_EQ(decodeSealed(kAckType, badField.bytes), DropReason::badField);
  EXPECT_EQ(decodeSealed(kAckType, badKind.bytes), DropReason::badAckKind);
}

TEST(PacketMalformed, ProposalBodies) {
  EXPECT_EQ(decodeSealed(kProposalType, Body{}.u8(0).u64(2).u64(40).bytes), DropReason::none);  // the control
  EXPECT_EQ(decodeSealed(kProposalType, {}), DropReason::truncatedBody);
  EXPECT_EQ(decodeSealed(kProposalType, Body{}.u8(0).u64(2).u32(40).bytes), DropReason::truncatedBody);
  EXPECT_EQ(decodeSealed(kProposalType, Body{}.u8(0).u64(2).u64(40).u8(0).bytes), DropReason::trailingBytes);
  EXPECT_EQ(decodeSealed(kProposalType, Body{}.u8(3).u64(2).u64(40).bytes), DropReason::badProposal);
  EXPECT_EQ(decodeSealed(kProposalType, Body{}.u8(2).u64(2).u64(40).bytes), DropReason::truncatedBody);  // a poke in force without its poke
  const Poke poke = testPoke();
  const auto pokeBody = [&](const Poke& p, std::uint64_t id) {
    Body b;
    b.u8(1).u64(id).u64(40).u8(std::uint8_t(p.level)).u32(p.face);
    for (const double w : p.barycentric) b.f64(w);
    b.f64(p.forceNewtons).f64(p.radius).f64(p.onsetSeconds).f64(p.durationSeconds);
    return b;
  };
  EXPECT_EQ(decodeSealed(kProposalType, pokeBody(poke, pokeId(poke)).bytes), DropReason::none);  // the control
  EXPECT_EQ(decodeSealed(kProposalType, pokeBody(poke, pokeId(poke) ^ 1).bytes), DropReason::badProposal);
  EXPECT_EQ(decodeSealed(kProposalType, pokeBody(poke, pokeId(poke)).u8(0).bytes), DropReason::trailingBytes);
  EXPECT_EQ(decodeSealed(kProposalType, Body{}.u8(1).u64(pokeId(poke)).u64(40).u32(7).bytes), DropReason::truncatedBody);
  Poke nan = poke;
  nan.forceNewtons = std::nan("");
  EXPECT_EQ(decodeSealed(kProposalType, pokeBody(nan, pokeId(nan)).bytes), DropReason::badProposal);
  Poke offGrid = poke;
  offGrid.face = 1u << 30;
  EXPECT_EQ(decodeSealed(kProposalType, pokeBody(offGrid, pokeId(offGrid)).bytes), DropReason::badProposal);
}

// ---- replay window and sequences --------------------------------------------------------------

TEST(PacketReplay, InOrderDuplicatesAndTooOld) {
  ReplayWindow w;
  EXPECT_FALSE(w.highest());
  for (std::uint64_t c = 0; c < 5000; ++c) {
    ASSERT_TRUE(w.accept(c)) << c;
    ASSERT_FALSE(w.accept(c)) << c;
  }
  EXPECT_EQ(w.highest(), 4999u);
  for (std::uint64_t c = 0; c < 5000; ++c) ASSERT_FALSE(w.wouldAccept(c)) << c;
  EXPECT_TRUE(w.wouldAccept(5000));
  EXPECT_TRUE(w.wouldAccept(5000));  // wouldAccept changes nothing
}

TEST(PacketReplay, ReorderedWithinTheWindow) {
  ReplayWindow w;
  const std::uint64_t top = 10000;
  ASSERT_TRUE(w.accept(top));
  std::vector<std::uint64_t> late;
  for (std::uint64_t c = top - ReplayWindow::kReplayWindow + 1; c < top; ++c) late.push_back(c);
  std::shuffle(late.begin(), late.end(), std::mt19937_64(19));
  for (std::uint64_t c : late) ASSERT_TRUE(w.accept(c)) << c;
  for (std::uint64_t c : late) ASSERT_FALSE(w.accept(c)) << c;
  EXPECT_FALSE(w.accept(top - ReplayWindow::kReplayWindow));  // just too old
  EXPECT_FALSE(w.accept(0));
  EXPECT_EQ(w.highest(), top);
}

TEST(PacketReplay, LargeJumps) {
  ReplayWindow w;
  ASSERT_TRUE(w.accept(100));
  ASSERT_TRUE(w.accept(101));
  ASSERT_TRUE(w.accept(100 + 1500));  // a jump within the window keeps what it saw
  EXPECT_FALSE(w.accept(100));
  EXPECT_FALSE(w.accept(101));
  EXPECT_TRUE(w.accept(102));
  ASSERT_TRUE(w.accept(101 + ReplayWindow::kReplayWindow));  // 100 leaves the window
  EXPECT_FALSE(w.accept(100));
  EXPECT_FALSE(w.accept(1600));
  EXPECT_TRUE(w.accept(1599));
  ASSERT_TRUE(w.accept(1'000'000'000'000ULL));  // beyond the window: everything before is old
  EXPECT_FALSE(w.accept(1600 + 1));
  EXPECT_TRUE(w.accept(1'000'000'000'000ULL - 1));
  EXPECT_TRUE(w.accept(std::numeric_limits<std::uint64_t>::max()));
  EXPECT_FALSE(w.accept(std::numeric_limits<std::uint64_t>::max()));
  EXPECT_TRUE(w.accept(std::numeric_limits<std::uint64_t>::max() - 5));
}

// Against a model that remembers every counter.
TEST(PacketReplay, AgreesWithAReferenceModel) {
  std::mt19937_64 rng(23);
  ReplayWindow w;
  std::set<std::uint64_t> seen;
  std::uint64_t top = 0;
  for (int i = 0; i < 200000; ++i) {
    const std::uint64_t r = rng() % 100;
    std::uint64_t c;
    if (r < 60) c = top + 1 + rng() % 4;                       // ahead
    else if (r < 95) c = top - std::min<std::uint64_t>(top, rng() % 2500);  // behind, around the window's edge
    else c = top + rng() % 5000;                                // jumps
    const bool expected = !seen.count(c) && (seen.empty() || c > top || top - c < ReplayWindow::kReplayWindow);
    ASSERT_EQ(w.wouldAccept(c), expected) << i;
    ASSERT_EQ(w.accept(c), expected) << i;
    if (expected) {
      seen.insert(c);
      top = std::max(top, c);
    }
  }
}

TEST(PacketReplay, WindowsArePerSender) {
  ReplayWindows windows;
  EXPECT_TRUE(windows.accept(1, 5));
  EXPECT_TRUE(windows.accept(2, 5));
  EXPECT_FALSE(windows.accept(1, 5));
  windows.forget(1);
  EXPECT_TRUE(windows.accept(1, 5));
}

TEST(PacketSequence, WrapAware) {
  EXPECT_TRUE(sequenceNewer(1, 0));
  EXPECT_FALSE(sequenceNewer(0, 1));
  EXPECT_FALSE(sequenceNewer(7, 7));
  EXPECT_TRUE(sequenceNewer(0, 65535));  // across the wrap
  EXPECT_FALSE(sequenceNewer(65535, 0));
  EXPECT_TRUE(sequenceNewer(10, 65500));
  EXPECT_TRUE(sequenceNewer(32767, 0));
  EXPECT_FALSE(sequenceNewer(32768, 0));  // half the range away: older
  EXPECT_EQ(sequenceDistance(0, 65535), 1);
  EXPECT_EQ(sequenceDistance(65535, 0), -1);
  EXPECT_EQ(sequenceDistance(32768, 0), -32768);
  EXPECT_EQ(sequenceDistance(32767, 0), 32767);
  for (int a : {0, 1, 1000, 32767, 32768, 65000, 65535})
    for (int d = -32768; d <= 32767; d += 97) {
      const auto s = std::uint16_t(a + d);
      ASSERT_EQ(sequenceDistance(s, std::uint16_t(a)), d);
      ASSERT_EQ(sequenceNewer(s, std::uint16_t(a)), d > 0);
    }
}

// ---- sizes ----------------------------------------------------------------------------------

TEST(PacketSizes, PlanningTilesFitOneRawDatagramOfOneField) {
  for (int level : {6, 8}) {
    const TileTree tree{TetraGrid(level)};
    const int depth = planningTileDepth(level);
    const std::size_t worst = tree.maxOwnedNodes(depth);
    std::size_t brute = 0;
    TileId worstTile;
    for (const TileId& t : tree.tilesAtDepth(depth))
      if (tree.ownedNodeCount(t) > brute) brute = tree.ownedNodeCount(t), worstTile = t;
    ASSERT_EQ(worst, brute);
    EXPECT_LE(worst, maxRawValues(PacketType::tile));
    EXPECT_LE(worst, maxRawValues(PacketType::handoff));
    EXPECT_LE(worst, maxQuantisedValues(32));
    // Why one field a datagram: both would not fit.
    EXPECT_GT(2 * 8 * worst, kMaxBodyBytes - kTileBodyPrefixBytes);
    const auto values = randomValues(tree.ownedNodes(worstTile).size(), 1, 29);
    const auto d = encodePacket(testKey(), Packet{testHeader(), HandoffPayload{1, {worstTile, Field::x, Encoding::raw, values, {}, {}}}});
    ASSERT_TRUE(d);
    EXPECT_LE(d->size(), kMaxDatagram);
  }
  EXPECT_EQ(maxQuantisedValues(0), 0u);
  EXPECT_EQ(maxQuantisedValues(33), 0u);
}

}  // namespace
}  // namespace membrane::protocol
