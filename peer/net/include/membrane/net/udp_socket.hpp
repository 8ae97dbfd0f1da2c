#pragma once
// peer/net: the UDP transport between peers (DESIGN.md, "Tiles, partitions, packets") and the
// fault injector that tests and the bench put in front of it (fault_injector.hpp). This layer
// moves opaque datagrams: it knows nothing of packets' contents (protocol/ decodes them) and
// nothing of tiles (the exchange above it decides what to send). It may use protocol/ (for
// endpoints as users write them) and Boost.Asio, nothing else of ours.
//
// UdpSocket is built for a single-threaded simulation loop that polls, not for an event loop
// with handlers: sendTo never blocks, receive drains what is pending and returns, wait sleeps
// until a datagram is readable or a timeout passes (the loop's sleep until its next tick).
//
// IMPORTANT: only the constructor throws (a bad address or a failed bind, with a message naming
// the address). After it, every fault is an error value and a counter: a full socket buffer, a
// port that answered ICMP "unreachable", an oversize datagram either way. The network is
// hostile and lossy by nature; the loop above must never unwind because of it.

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/udp.hpp>

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <system_error>

#include "membrane/protocol/endpoint.hpp"

namespace membrane::net {

/// The largest datagram either way, payload bytes (DESIGN.md: a packet fits a 1200-byte payload).
/// 1200 bytes plus IPv6 and UDP headers stay below the 1280-byte minimum IPv6 MTU, so no
/// datagram we send is ever fragmented.
inline constexpr std::size_t kMaxDatagram = 1200;

/// The kernel buffers each socket asks for, both ways. A lockstep step at level 8 sends a burst
/// of a few hundred ghost datagrams to each neighbour at once, and a loopback datagram costs the
/// receive buffer 1.3 KB (640 bytes of payload) to 2.3 KB (1200) of accounting: Linux's default
/// (208 KiB) holds 166 to 92 of them, and the rest of a burst was dropped unread.
inline constexpr std::size_t kSocketBufferBytes = std::size_t(4) << 20;

using UdpEndpoint = boost::asio::ip::udp::endpoint;

/// The socket address of `endpoint`: an IPv6 zone becomes its scope id ("%eth0" by interface
/// name, "%2" as the number). std::nullopt where the literal is refused or the zone names no
/// interface of this machine.
std::optional<UdpEndpoint> toUdpEndpoint(const protocol::Endpoint& endpoint);
/// parseEndpoint then toUdpEndpoint: "127.0.0.1:9000", "[::1]:9000".
std::optional<UdpEndpoint> parseUdpEndpoint(std::string_view text);

/// Everything a socket counted since construction. Each failed send is in exactly one of
/// oversizeRefused or sendErrors; a datagram in datagramsSent was handed to the kernel (UDP
/// promises no more).
struct UdpCounters {
  std::uint64_t datagramsSent = 0;
  std::uint64_t bytesSent = 0;
  std::uint64_t datagramsReceived = 0;  // delivered to a handler; oversize ones are not in it
  std::uint64_t bytesReceived = 0;
  std::uint64_t sendErrors = 0;       // full buffer, refused or unreachable port, any other send fault
  std::uint64_t oversizeRefused = 0;  // sendTo with more than kMaxDatagram bytes: never sent
  std::uint64_t oversizeDropped = 0;  // received with more than kMaxDatagram bytes: dropped unread
  std::uint64_t receiveErrors = 0;    // faults reading (an ICMP error reported on receive, ...)
};

/// One datagram as received; `bytes` views the socket's buffer and stays valid until the next
/// receive call on that socket.
struct Datagram {
  UdpEndpoint from;
  std::span<const std::byte> bytes;
};

/// The last fault a socket met after construction, for logs: what it was doing, with whom.
struct SocketFault {
  std::error_code code;
  const char* what = "";  // "send", "receive", "wait"
  UdpEndpoint peer;       // the destination of a send, the source of a receive where known
};

class UdpSocket {
 public:
  /// Binds `hostPort` ("127.0.0.1:0", "[::1]:9000"; port 0 takes any free port). `label` names
  /// where the address came from in errors: "--udp 127.0.0.1:9: address already in use".
  /// Throws std::invalid_argument when `hostPort` is not HOST:PORT with an address literal,
  /// std::runtime_error when the socket cannot be opened or bound.
  explicit UdpSocket(std::string_view hostPort, std::string_view label = "--udp");
  /// Binds an address already parsed; errors name it as `label` ADDRESS.
  explicit UdpSocket(const UdpEndpoint& local, std::string_view label = "--udp");
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;
  ~UdpSocket();

  /// The address bound, with the port the system chose for port 0.
  UdpEndpoint localEndpoint() const;

  /// Sends one datagram without blocking. Returns {} when the kernel took it, else the error
  /// (also counted): std::errc::message_size for more than kMaxDatagram bytes (nothing sent),
  /// operation_would_block for a full socket buffer, connection_refused where an earlier
  /// datagram's ICMP "port unreachable" surfaces here, ...
  std::error_code sendTo(const UdpEndpoint& to, std::span<const std::byte> bytes) noexcept;

  /// The next pending datagram, or std::nullopt when none is (never blocks). Oversize
  /// datagrams and receive faults are counted and skipped, not returned.
  std::optional<Datagram> tryReceive() noexcept;

  /// Calls handler(const UdpEndpoint& from, std::span<const std::byte> bytes) for each pending
  /// datagram, at most `maxDatagrams` of them; returns how many. Never blocks. The span is
  /// valid only during the call. (A handler that throws unwinds through here: that one is the
  /// caller's own exception, not the network's.)
  template <class Handler>
  std::size_t receive(Handler&& handler, std::size_t maxDatagrams = std::numeric_limits<std::size_t>::max()) {
    std::size_t count = 0;
    while (count < maxDatagrams) {
      const auto datagram = tryReceive();
      if (!datagram) break;
      handler(datagram->from, datagram->bytes);
      ++count;
    }
    return count;
  }

  /// Blocks until a datagram (or a pending socket error) is readable or `timeout` has passed;
  /// true when readable. A zero or negative timeout only checks; Clock::duration::max() waits
  /// for a datagram (for a year at most). Rounds up to whole milliseconds, so it never returns
  /// early for lack of resolution.
  bool wait(std::chrono::steady_clock::duration timeout) noexcept;

  const UdpCounters& counters() const noexcept { return counters_; }
  /// The kernel buffers granted (as getsockopt reports them): kSocketBufferBytes where the
  /// process may exceed net.core.rmem_max / wmem_max, else up to those limits.
  std::size_t receiveBufferBytes() const noexcept { return receiveBufferBytes_; }
  std::size_t sendBufferBytes() const noexcept { return sendBufferBytes_; }
  /// The last fault after construction, if any.
  const std::optional<SocketFault>& lastFault() const noexcept { return lastFault_; }

 private:
  void open(const UdpEndpoint& local, std::string_view label, std::string_view written);
  void fail(const boost::system::error_code& ec, const char* what, const UdpEndpoint& peer) noexcept;
  std::size_t enlargeBuffer(int option, int forced) noexcept;

  boost::asio::io_context io_;
  boost::asio::ip::udp::socket socket_;
  UdpCounters counters_;
  std::optional<SocketFault> lastFault_;
  std::size_t receiveBufferBytes_ = 0;
  std::size_t sendBufferBytes_ = 0;
  // One byte more than the largest datagram: a read that fills it was truncated (Linux's
  // recvfrom returns the buffer's size, not the datagram's, when it truncates).
  std::array<std::byte, kMaxDatagram + 1> buffer_{};
};

}  // namespace membrane::net
