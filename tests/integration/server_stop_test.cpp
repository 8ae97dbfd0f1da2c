// server/http's stop when a connection is still busy at the deadline (issue 10, item 4): run()
// returns at options.stopDeadline, and destroying the server afterwards destroys what that
// connection's handlers own without touching anything the server has destroyed before. Real
// sockets on loopback; .ci/test runs it under AddressSanitizer as well.
#include "membrane/http/server.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>

#include "coordinator_test_support.hpp"

namespace membrane::api::test {
namespace {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
using namespace std::chrono_literals;

/// A client that starts a request and never finishes it: the header promises a body of 1000
/// bytes, 10 come. The server's connection stays busy (reading the body) until its read timeout.
class StalledClient {
 public:
  explicit StalledClient(std::uint16_t port) : socket_(io_) {
    socket_.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
    const std::string start =
        "POST /api/v1/sessions HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
        "Content-Length: 1000\r\n\r\n{\"scene\":";
    asio::write(socket_, asio::buffer(start));
  }
  /// Whether the server has closed the connection (a read sees the end of the stream or a reset).
  bool closedByServer() {
    char byte = 0;
    boost::system::error_code ec;
    asio::read(socket_, asio::buffer(&byte, 1), ec);
    return ec == asio::error::eof || ec == asio::error::connection_reset;
  }

 private:
  asio::io_context io_;
  tcp::socket socket_;
};

TEST(ServerStop, AConnectionBusyPastTheDeadlineIsDroppedAndTheServerIsDestroyedCleanly) {
  ScratchDir dir;
  Coordinator coordinator({dir.path(), std::nullopt});
  http::ServerOptions options;
  options.address = "127.0.0.1";
  options.port = 0;
  options.handleSignals = false;
  options.readTimeout = 30s;         // far beyond the deadline: only the deadline ends the request
  options.stopDeadline = 300ms;
  auto server = std::make_unique<http::Server>(coordinator, options);
  std::thread running([&] { server->run(); });

  StalledClient client(server->endpoint().port());
  // The server has read the header once the connection counts and a moment has passed; the
  // request is then in flight (its body read pending) and a graceful stop waits for it.
  const auto connected = std::chrono::steady_clock::now() + 5s;
  while (coordinator.connectionMetrics().httpConnections == 0 && std::chrono::steady_clock::now() < connected) {
    std::this_thread::sleep_for(1ms);
  }
  ASSERT_EQ(coordinator.connectionMetrics().httpConnections, 1u);
  std::this_thread::sleep_for(100ms);

  const auto stopAt = std::chrono::steady_clock::now();
  server->stop();
  running.join();
  const auto stopped = std::chrono::steady_clock::now() - stopAt;
  EXPECT_GE(stopped, options.stopDeadline) << "the stop waited for the request in flight";
  EXPECT_LT(stopped, options.stopDeadline + 2s) << "and gave up on it at the deadline, not at the read timeout";
  EXPECT_EQ(coordinator.connectionMetrics().httpConnections, 1u) << "the busy connection outlived run()";

  // IMPORTANT: the defect this test is for: destroying the server destroys the busy connection's
  // handlers, whose destructor deregisters the connection from the server's registry.
  server.reset();
  EXPECT_EQ(coordinator.connectionMetrics().httpConnections, 0u) << "destroying the server closed the connection";
  EXPECT_TRUE(client.closedByServer());
}

}  // namespace
}  // namespace membrane::api::test
