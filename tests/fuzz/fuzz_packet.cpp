// libFuzzer target: protocol::decodePacket, the peers' UDP datagrams, under a fixed session key.
// Two ways in: the bytes as a datagram (the authentication turns nearly all away), and the
// bytes sealed as a packet's payload with a valid header, so that the decoder behind the
// authentication sees them too.
#include <cstddef>
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "membrane/protocol/packet.hpp"

namespace {

const membrane::protocol::SessionKey& key() {
  static const membrane::protocol::SessionKey k = [] {
    std::array<std::uint8_t, membrane::protocol::SessionKey::kBytes> bytes{};
    for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = std::uint8_t(37 * i + 11);
    return membrane::protocol::SessionKey(bytes);
  }();
  return k;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace membrane::protocol;
  constexpr std::uint64_t kSession = 0x5eed;
  const auto bytes = std::span(reinterpret_cast<const std::byte*>(data), size);
  (void)decodePacket(key(), kSession, bytes);
  // The first byte is the packet type; the body (past the header sealBody writes) must fit.
  if (size >= 1 && size - 1 <= kMaxBodyBytes) {
    PacketHeader header;
    header.session = kSession;
    header.sender = 2;
    header.counter = 7;
    const std::vector<std::byte> sealed = detail::sealBody(key(), header, std::uint8_t(data[0]), bytes.subspan(1));
    (void)decodePacket(key(), kSession, sealed);
  }
  return 0;
}
