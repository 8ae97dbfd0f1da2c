#pragma once
// server/http: the coordinator's sockets, on Boost.Beast (STYLE.md, "Servers"). One strand per
// connection; every read has a timeout; requests go to api::Coordinator::handle, upgrades to a
// WebSocket connection that the coordinator feeds as an EventSink. May use server/api only.
//
// Graceful stop (stop(), SIGINT, SIGTERM): the listener closes, WebSockets are closed with
// "going away" (peers are not dropped: they reconnect to the next coordinator), idle keep-alive
// connections close, requests in flight finish and their responses go out, then run() returns;
// at options.stopDeadline whatever is still busy (a client that sends slowly or never reads) is
// dropped and run() returns anyway.

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include <boost/asio/ip/tcp.hpp>

#include "membrane/api/coordinator.hpp"

namespace membrane::http {

struct ServerOptions {
  std::string address = "127.0.0.1";
  std::uint16_t port = 8080;                       // 0: any free port (see endpoint())
  int threads = 1;  // the coordinator's state has one lock; on 2 cores a second thread costs more than it gives
  std::chrono::milliseconds readTimeout{30000};    // a request's header and body, and keep-alive idleness
  std::chrono::milliseconds expiryInterval{100};   // how often silent peers are dropped and heartbeats written
  std::chrono::milliseconds stopDeadline{5000};    // how long a stop waits for requests in flight, then drops them
  std::size_t webSocketQueueLimit = 256;           // messages queued for one slow client
  bool handleSignals = true;                       // SIGINT and SIGTERM stop the server
};

class Server {
 public:
  /// Binds and listens; std::runtime_error naming the address when that fails.
  Server(api::Coordinator& coordinator, ServerOptions options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// The bound address (the real port when options.port was 0).
  boost::asio::ip::tcp::endpoint endpoint() const;
  /// Serves until stopped; returns after the graceful stop.
  void run();
  /// Starts the graceful stop; thread-safe, from any thread.
  void stop();

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

}  // namespace membrane::http
