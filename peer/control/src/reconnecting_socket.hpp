#pragma once
// Private to peer/control: one WebSocket to the coordinator, on a thread of its own, that
// reconnects by itself with a bounded backoff for as long as it lives. The control channel and
// the frame channel are each one of these with their own route and messages.
//
// Messages arrive through onMessage on the socket's thread (it must not block); sends queue
// without blocking and are dropped while disconnected, never sent late. A refused upgrade (an
// HTTP answer: the peer dropped, a wrong token, a route that says no) is reported once through
// onRefused with its status and the coordinator's message until a connection opens again; a
// connection that was open and ended, through onDisconnected.

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "membrane/control/coordinator_client.hpp"

namespace membrane::control::detail {

struct SocketOptions {
  std::chrono::milliseconds timeout{5000};
  std::chrono::milliseconds initialBackoff{100};
  std::chrono::milliseconds maxBackoff{2000};
  std::size_t sendLimit = 64;              // messages waiting to be written; the oldest go beyond
  std::size_t readLimit = 16u << 20;       // the largest message accepted from the coordinator
};

struct SocketHandlers {
  std::function<void(std::string message, bool binary)> onMessage;
  /// status: the HTTP status; message: one line naming the coordinator and why; body: its JSON or null.
  std::function<void(unsigned status, std::string message, nlohmann::json body)> onRefused;
  std::function<void(std::string message)> onDisconnected;
};

class ReconnectingSocket {
 public:
  /// Starts connecting at once. what: what the connection is, for messages ("control connection").
  ReconnectingSocket(CoordinatorAddress address, std::string target, std::string token, std::string what,
                     SocketOptions options, SocketHandlers handlers);
  /// The closing handshake within options.timeout, then the thread is joined.
  ~ReconnectingSocket();
  ReconnectingSocket(const ReconnectingSocket&) = delete;
  ReconnectingSocket& operator=(const ReconnectingSocket&) = delete;

  /// Queues a message; false (and dropped) when not connected. Thread-safe.
  bool send(std::string message, bool binary);
  bool connected() const;
  std::uint64_t reconnects() const;
  std::string lastError() const;

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

/// A peer's own WebSocket, /api/v1/sessions/{sessionId}/peers/{peer}/{route}, with its token:
/// std::invalid_argument for a bad URL, token or peer id. options: any channel's options with
/// timeout, initialBackoff, maxBackoff and sendLimit.
template <class ChannelOptions>
std::unique_ptr<ReconnectingSocket> peerSocket(std::string_view coordinatorUrl, std::string_view sessionId, PeerId peer,
                                               std::string token, std::string_view route, std::string what,
                                               const ChannelOptions& options, SocketHandlers handlers);

/// One line of at most `limit` characters of text from the network, for messages.
std::string excerpt(std::string_view text, std::size_t limit = 120);

std::unique_ptr<ReconnectingSocket> peerSocket(std::string_view coordinatorUrl, std::string_view sessionId, PeerId peer,
                                               std::string token, std::string_view route, std::string what,
                                               const SocketOptions& options, SocketHandlers handlers);

template <class ChannelOptions>
std::unique_ptr<ReconnectingSocket> peerSocket(std::string_view coordinatorUrl, std::string_view sessionId, PeerId peer,
                                               std::string token, std::string_view route, std::string what,
                                               const ChannelOptions& options, SocketHandlers handlers) {
  SocketOptions socket;
  socket.timeout = options.timeout;
  socket.initialBackoff = options.initialBackoff;
  socket.maxBackoff = options.maxBackoff;
  socket.sendLimit = options.sendLimit;
  return peerSocket(coordinatorUrl, sessionId, peer, std::move(token), route, std::move(what), socket, std::move(handlers));
}

}  // namespace membrane::control::detail
