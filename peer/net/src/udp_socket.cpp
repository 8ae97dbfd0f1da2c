#include "membrane/net/udp_socket.hpp"

#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>

#include <boost/asio/buffer.hpp>
#include <boost/asio/ip/address.hpp>
#include <boost/asio/ip/v6_only.hpp>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <stdexcept>

namespace membrane::net {

namespace asio = boost::asio;
using Clock = std::chrono::steady_clock;

namespace {

/// "127.0.0.1:9000", "[::1]:9000": the form users write (protocol/endpoint.hpp).
std::string formatEndpoint(const UdpEndpoint& endpoint) {
  const std::string address = endpoint.address().to_string();
  const std::string port = std::to_string(endpoint.port());
  return endpoint.address().is_v6() ? "[" + address + "]:" + port : address + ":" + port;
}

/// "Address already in use" -> "address already in use", to read well after a colon.
std::string lowerFirst(std::string message) {
  if (!message.empty()) message.front() = char(std::tolower(static_cast<unsigned char>(message.front())));
  return message;
}

[[noreturn]] void throwBindError(std::string_view label, std::string_view written, const boost::system::error_code& ec) {
  throw std::runtime_error(std::string(label) + " " + std::string(written) + ": " + lowerFirst(ec.message()));
}

/// Errors a receive reports for one earlier datagram (an ICMP answer) or an interrupted call:
/// the socket itself is fine, so draining goes on.
bool transient(const boost::system::error_code& ec) {
  return ec == asio::error::connection_refused || ec == asio::error::connection_reset ||
         ec == asio::error::host_unreachable || ec == asio::error::network_unreachable ||
         ec == asio::error::interrupted || ec == asio::error::message_size;
}

}  // namespace

std::optional<UdpEndpoint> toUdpEndpoint(const protocol::Endpoint& endpoint) {
  boost::system::error_code ec;
  if (!endpoint.v6) {
    const auto address = asio::ip::make_address_v4(endpoint.address, ec);
    if (ec) return std::nullopt;
    return UdpEndpoint(address, endpoint.port);
  }
  // The zone by hand: Asio turns a zone naming no interface into scope 0 without a word, which
  // would send a link-local datagram out of whichever interface the kernel picks.
  const auto percent = endpoint.address.find('%');
  auto address = asio::ip::make_address_v6(endpoint.address.substr(0, percent), ec);
  if (ec) return std::nullopt;
  if (percent != std::string::npos) {
    const std::string zone = endpoint.address.substr(percent + 1);
    unsigned long scope = 0;
    const auto [end, parsed] = std::from_chars(zone.data(), zone.data() + zone.size(), scope);
    if (parsed != std::errc() || end != zone.data() + zone.size()) scope = ::if_nametoindex(zone.c_str());
    if (scope == 0 || scope > 0xFFFFFFFFul) return std::nullopt;
    address.scope_id(scope);
  }
  return UdpEndpoint(address, endpoint.port);
}

std::optional<UdpEndpoint> parseUdpEndpoint(std::string_view text) {
  const auto endpoint = protocol::parseEndpoint(text);
  if (!endpoint) return std::nullopt;
  return toUdpEndpoint(*endpoint);
}

UdpSocket::UdpSocket(std::string_view hostPort, std::string_view label) : socket_(io_) {
  const auto parsed = protocol::parseEndpoint(hostPort);
  if (!parsed) {
    throw std::invalid_argument(std::string(label) + " " + std::string(hostPort) +
                                ": not HOST:PORT with an IPv4 address or a bracketed IPv6 one "
                                "(\"127.0.0.1:9000\", \"[::1]:9000\")");
  }
  const auto local = toUdpEndpoint(*parsed);
  if (!local) {
    throw std::invalid_argument(std::string(label) + " " + std::string(hostPort) +
                                ": the IPv6 zone names no interface of this machine");
  }
  open(*local, label, hostPort);
}

UdpSocket::UdpSocket(const UdpEndpoint& local, std::string_view label) : socket_(io_) {
  open(local, label, formatEndpoint(local));
}

UdpSocket::~UdpSocket() {
  boost::system::error_code ignored;
  socket_.close(ignored);
}

void UdpSocket::open(const UdpEndpoint& local, std::string_view label, std::string_view written) {
  boost::system::error_code ec;
  socket_.open(local.protocol(), ec);
  if (ec) throwBindError(label, written, ec);
  // An IPv6 socket carries IPv6 only, whatever net.ipv6.bindv6only says: "[::]:9000" must not
  // also take IPv4 peers as ::ffff:a.b.c.d, which an IPv4 endpoint would never match.
  if (local.address().is_v6()) {
    socket_.set_option(asio::ip::v6_only(true), ec);
    if (ec) throwBindError(label, written, ec);
  }
  socket_.bind(local, ec);
  if (ec) throwBindError(label, written, ec);
  socket_.non_blocking(true, ec);
  if (ec) throwBindError(label, written, ec);
  receiveBufferBytes_ = enlargeBuffer(SO_RCVBUF, SO_RCVBUFFORCE);
  sendBufferBytes_ = enlargeBuffer(SO_SNDBUF, SO_SNDBUFFORCE);
}

std::size_t UdpSocket::enlargeBuffer(int option, int forced) noexcept {
  // The FORCE option passes net.core.rmem_max (wmem_max) where the process may (root,
  // CAP_NET_ADMIN); the plain one is capped there by the kernel without a word. Neither
  // failing is a fault: the socket works with the default, it only overflows sooner.
  const int fd = socket_.native_handle();
  const int wanted = int(kSocketBufferBytes);
  if (::setsockopt(fd, SOL_SOCKET, forced, &wanted, sizeof wanted) != 0) {
    (void)::setsockopt(fd, SOL_SOCKET, option, &wanted, sizeof wanted);
  }
  int granted = 0;
  socklen_t size = sizeof granted;
  if (::getsockopt(fd, SOL_SOCKET, option, &granted, &size) != 0 || granted < 0) return 0;
  return std::size_t(granted);  // Linux reports twice what it was given: its bookkeeping is in it
}

UdpEndpoint UdpSocket::localEndpoint() const {
  boost::system::error_code ec;
  return socket_.local_endpoint(ec);  // bound at construction: cannot fail short of a closed fd
}

void UdpSocket::fail(const boost::system::error_code& ec, const char* what, const UdpEndpoint& peer) noexcept {
  lastFault_ = SocketFault{std::error_code(ec), what, peer};
}

std::error_code UdpSocket::sendTo(const UdpEndpoint& to, std::span<const std::byte> bytes) noexcept {
  if (bytes.size() > kMaxDatagram) {
    ++counters_.oversizeRefused;
    const auto ec = asio::error::message_size;
    fail(ec, "send", to);
    return std::make_error_code(std::errc::message_size);
  }
  boost::system::error_code ec;
  socket_.send_to(asio::buffer(bytes.data(), bytes.size()), to, 0, ec);
  if (ec) {
    ++counters_.sendErrors;
    fail(ec, "send", to);
    return ec;
  }
  ++counters_.datagramsSent;
  counters_.bytesSent += bytes.size();
  return {};
}

std::optional<Datagram> UdpSocket::tryReceive() noexcept {
  // Bounded, so a socket that keeps failing cannot hold the loop: each transient error consumes
  // one queued ICMP report, each oversize drop one datagram.
  for (int faults = 0; faults < 64;) {
    UdpEndpoint from;
    boost::system::error_code ec;
    const std::size_t size = socket_.receive_from(asio::buffer(buffer_.data(), buffer_.size()), from, 0, ec);
    if (ec == asio::error::would_block || ec == asio::error::try_again) return std::nullopt;
    if (ec) {
      ++counters_.receiveErrors;
      fail(ec, "receive", from);
      if (!transient(ec)) return std::nullopt;
      ++faults;
      continue;
    }
    if (size > kMaxDatagram) {
      ++counters_.oversizeDropped;
      continue;
    }
    ++counters_.datagramsReceived;
    counters_.bytesReceived += size;
    return Datagram{from, std::span<const std::byte>(buffer_.data(), size)};
  }
  return std::nullopt;
}

bool UdpSocket::wait(Clock::duration timeout) noexcept {
  // poll(2) rather than an io_context run with a timer: one system call, no handler to cancel,
  // and the socket stays in the plain non-blocking mode the rest of this class relies on.
  // Capped so that Clock::duration::max() ("until a datagram comes") cannot overflow the deadline.
  constexpr Clock::duration kLongest = std::chrono::hours(24 * 365);
  const auto deadline = Clock::now() + std::clamp(timeout, Clock::duration::zero(), kLongest);
  for (;;) {
    const auto left = std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now());
    const int ms = int(std::clamp<std::chrono::milliseconds::rep>(left.count(), 0, 1 << 30));
    pollfd descriptor{socket_.native_handle(), POLLIN, 0};
    const int ready = ::poll(&descriptor, 1, ms);
    if (ready > 0) return true;
    if (ready == 0) {
      if (Clock::now() >= deadline) return false;
      continue;  // woke before the deadline (coarse kernel timer): sleep the rest
    }
    if (errno != EINTR) {
      fail(boost::system::error_code(errno, boost::system::system_category()), "wait", UdpEndpoint());
      return false;
    }
  }
}

}  // namespace membrane::net
