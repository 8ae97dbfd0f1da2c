#pragma once
// Endpoints as users and peers write them, "HOST:PORT": the coordinator's --listen, a peer's UDP
// endpoint in the API (POST /sessions/{id}/peers) and the peer's --udp. The host is an address,
// never a name (what others send to must not depend on their resolver): IPv4 in dotted decimal
// ("127.0.0.1:8080") or IPv6 in brackets ("[::1]:8080", "[fe80::1%eth0]:9000").

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace membrane::protocol {

struct Endpoint {
  std::string address;     // as written, without the brackets: "127.0.0.1", "::1", "fe80::1%eth0"
  std::uint16_t port = 0;  // 0..65535; 0 asks the system for any free port where one is bound
  bool v6 = false;
};

/// std::nullopt unless `text` is HOST:PORT as above (an unbracketed IPv6 address, a bracketed
/// IPv4 one, a name, a missing or non-decimal port or one above 65535 are refused).
std::optional<Endpoint> parseEndpoint(std::string_view text);

}  // namespace membrane::protocol
