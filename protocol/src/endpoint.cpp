#include "membrane/protocol/endpoint.hpp"

#include <arpa/inet.h>

#include <algorithm>
#include <array>
#include <charconv>

namespace membrane::protocol {

namespace {

/// inet_pton's check of an address literal; an IPv6 one may carry a zone ("%eth0", "%2").
bool isAddress(const std::string& text, bool v6) {
  std::array<unsigned char, 16> bytes{};
  if (!v6) return inet_pton(AF_INET, text.c_str(), bytes.data()) == 1;
  const auto percent = text.find('%');
  if (percent != std::string::npos) {
    const std::string_view zone = std::string_view(text).substr(percent + 1);
    const bool plain = !zone.empty() && std::all_of(zone.begin(), zone.end(), [](char ch) {
      return (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '_' ||
             ch == '-' || ch == '.';
    });
    if (!plain) return false;
  }
  return inet_pton(AF_INET6, text.substr(0, percent).c_str(), bytes.data()) == 1;
}

}  // namespace

std::optional<Endpoint> parseEndpoint(std::string_view text) {
  const auto colon = text.rfind(':');
  if (colon == std::string_view::npos) return std::nullopt;
  std::string_view host = text.substr(0, colon);
  const std::string_view port = text.substr(colon + 1);
  Endpoint endpoint;
  endpoint.v6 = host.size() >= 2 && host.front() == '[' && host.back() == ']';
  if (endpoint.v6) host = host.substr(1, host.size() - 2);
  endpoint.address = std::string(host);
  if (!isAddress(endpoint.address, endpoint.v6)) return std::nullopt;
  std::uint64_t number = 0;
  const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), number);
  if (port.empty() || ec != std::errc() || end != port.data() + port.size() || number > 65535) return std::nullopt;
  endpoint.port = std::uint16_t(number);
  return endpoint;
}

}  // namespace membrane::protocol
