#include "reconnecting_socket.hpp"

#include <algorithm>
#include <atomic>
#include <deque>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include "url.hpp"

namespace membrane::control::detail {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace bhttp = beast::http;
namespace websocket = beast::websocket;
using nlohmann::json;
using tcp = asio::ip::tcp;
using error_code = boost::system::error_code;

std::string excerpt(std::string_view text, std::size_t limit) {
  std::string out(text.substr(0, limit));
  for (char& ch : out) {
    if (static_cast<unsigned char>(ch) < 0x20) ch = ' ';
  }
  if (text.size() > limit) out += "...";
  return out;
}

namespace {

using WebSocket = websocket::stream<beast::tcp_stream>;

/// One connection attempt and, once open, the connection: shared by every handler of its
/// operations, so it outlives them whatever happens to the channel's current one.
struct Connection {
  explicit Connection(asio::io_context& io) : ws(io) {}
  WebSocket ws;
  beast::flat_buffer buffer;
  websocket::response_type upgrade;
  std::string inFlight;  // the message being written
};

}  // namespace

struct ReconnectingSocket::Impl {
  // IMPORTANT: io first, so that everything holding its sockets is destroyed before it.
  asio::io_context io;
  asio::executor_work_guard<asio::io_context::executor_type> work{io.get_executor()};
  tcp::resolver resolver{io};
  asio::steady_timer timer{io};      // the resolver's deadline, then the wait before reconnecting
  asio::steady_timer stopTimer{io};  // bounds the closing handshake at shutdown

  CoordinatorAddress address;
  std::string target;
  std::string token;
  std::string what;
  SocketOptions options;
  SocketHandlers handlers;

  // The io thread's own.
  std::shared_ptr<Connection> current;
  bool open = false;
  bool writing = false;
  bool stopping = false;
  std::uint64_t generation = 0;  // bumped when a connection ends: its late handlers do nothing
  std::deque<std::pair<std::string, bool>> outbox;  // message, binary
  std::chrono::milliseconds backoff{0};
  std::string lastReported;  // the last failure told as an event since the last open, not repeated

  // Shared with the caller's threads.
  mutable std::mutex mutex;
  std::string lastError;
  std::atomic<bool> connectedFlag{false};
  std::atomic<std::uint64_t> connections{0};
  std::thread thread;

  void setLastError(std::string why) {
    std::lock_guard lock(mutex);
    lastError = std::move(why);
  }

  std::string coordinatorName() const { return "coordinator " + address.text(); }

  // ---- connecting: resolve, connect, upgrade

  void connect() {
    if (stopping) return;
    const std::uint64_t g = ++generation;
    current = std::make_shared<Connection>(io);
    timer.expires_after(options.timeout);
    timer.async_wait([this, g](error_code ec) {
      if (!ec && g == generation) resolver.cancel();
    });
    resolver.async_resolve(address.host, std::to_string(address.port),
                           [this, g, c = current](error_code ec, tcp::resolver::results_type endpoints) {
                             if (g != generation || stopping) return;
                             timer.cancel();
                             if (ec) return lost(g, "cannot resolve " + address.host + ": " + detail::lowerFirst(ec.message()));
                             onResolved(g, c, endpoints);
                           });
  }

  void onResolved(std::uint64_t g, const std::shared_ptr<Connection>& c, const tcp::resolver::results_type& endpoints) {
    beast::get_lowest_layer(c->ws).expires_after(options.timeout);
    beast::get_lowest_layer(c->ws).async_connect(endpoints, [this, g, c](error_code ec, const tcp::endpoint&) {
      if (g != generation || stopping) return;
      if (ec == beast::error::timeout) return lost(g, "no answer to connecting");
      if (ec) return lost(g, detail::lowerFirst(ec.message()));
      // IMPORTANT: no Nagle. A frame's last segment would otherwise wait for the coordinator's
      // delayed acknowledgement of the one before (40 ms on Linux): most of a poke's way to pixels.
      error_code ignored;
      beast::get_lowest_layer(c->ws).socket().set_option(tcp::no_delay(true), ignored);
      c->ws.set_option(websocket::stream_base::decorator([token = token](websocket::request_type& request) {
        request.set(bhttp::field::authorization, "Bearer " + token);
        request.set(bhttp::field::user_agent, "membrane-peer");
      }));
      beast::get_lowest_layer(c->ws).expires_after(options.timeout);
      c->ws.async_handshake(c->upgrade, address.text(), target, [this, g, c](error_code ec2) {
        if (g != generation || stopping) return;
        if (ec2) return refused(g, c, ec2);
        onOpen(g, c);
      });
    });
  }

  /// The upgrade failed: with an HTTP answer (the peer was dropped, its token is wrong, the
  /// session deleted), an Error event with its status and the coordinator's message; else the
  /// connection's fault.
  void refused(std::uint64_t g, const std::shared_ptr<Connection>& c, error_code ec) {
    if (ec == beast::error::timeout) return lost(g, "no answer to the WebSocket upgrade");
    if (ec != websocket::error::upgrade_declined) return lost(g, "the WebSocket upgrade failed: " + detail::lowerFirst(ec.message()));
    const unsigned status = c->upgrade.result_int();
    std::string why = "HTTP " + std::to_string(status);
    const json body = json::parse(c->upgrade.body(), nullptr, false);
    if (body.is_object() && body.contains("error") && body["error"].is_object() && body["error"].contains("message") &&
        body["error"]["message"].is_string()) {
      why += ": " + excerpt(body["error"]["message"].get<std::string>(), 200);
    }
    const std::string message = coordinatorName() + " refused the " + what + " (" + why + ")";
    if (message != lastReported) {
      lastReported = message;
      handlers.onRefused(status, message, body.is_discarded() ? json(nullptr) : body);
    }
    lost(g, message);
  }

  void onOpen(std::uint64_t g, const std::shared_ptr<Connection>& c) {
    auto& lowest = beast::get_lowest_layer(c->ws);
    lowest.expires_never();
    // Beast's own timeouts from here: the closing handshake within options.timeout, and pings
    // when the coordinator is silent, so a vanished one (no FIN) is noticed.
    websocket::stream_base::timeout timeouts{};
    timeouts.handshake_timeout = options.timeout;
    timeouts.idle_timeout = std::max<std::chrono::milliseconds>(options.timeout * 2, std::chrono::seconds(2));
    timeouts.keep_alive_pings = true;
    c->ws.set_option(timeouts);
    c->ws.read_message_max(options.readLimit);
    open = true;
    writing = false;
    outbox.clear();
    backoff = options.initialBackoff;
    lastReported.clear();
    connections.fetch_add(1);
    connectedFlag.store(true);
    read(g, c);
  }

  // ---- the open connection

  void read(std::uint64_t g, const std::shared_ptr<Connection>& c) {
    c->ws.async_read(c->buffer, [this, g, c](error_code ec, std::size_t) {
      if (g != generation || stopping) return;
      if (ec) {
        std::string why = ec == websocket::error::closed ? "the coordinator closed the connection" : detail::lowerFirst(ec.message());
        const auto& reason = c->ws.reason().reason;
        if (ec == websocket::error::closed && !reason.empty()) why += " (" + excerpt(std::string_view(reason.data(), reason.size())) + ")";
        return lost(g, why);
      }
      std::string message = beast::buffers_to_string(c->buffer.data());
      c->buffer.consume(c->buffer.size());
      handlers.onMessage(std::move(message), c->ws.got_binary());
      read(g, c);
    });
  }

  void queue(std::string message, bool binary) {
    if (!open || stopping) return;  // nothing stale is sent after a reconnection
    outbox.emplace_back(std::move(message), binary);
    while (outbox.size() > std::max<std::size_t>(options.sendLimit, 1)) outbox.pop_front();
    if (!writing) write();
  }

  void write() {
    if (outbox.empty() || !open) return;
    writing = true;
    const std::uint64_t g = generation;
    const std::shared_ptr<Connection> c = current;
    c->inFlight = std::move(outbox.front().first);
    c->ws.binary(outbox.front().second);
    outbox.pop_front();
    c->ws.async_write(asio::buffer(c->inFlight), [this, g, c](error_code ec, std::size_t) {
      if (g != generation || stopping) return;
      writing = false;
      if (ec) return lost(g, "sending failed: " + detail::lowerFirst(ec.message()));
      write();
    });
  }

  /// The attempt or connection `g` ended: say so, drop what was queued, retry after the backoff.
  void lost(std::uint64_t g, const std::string& why) {
    if (g != generation || stopping) return;
    ++generation;
    const bool wasOpen = open;
    open = false;
    writing = false;
    outbox.clear();
    connectedFlag.store(false);
    setLastError(why);
    if (current) {
      error_code ignored;
      beast::get_lowest_layer(current->ws).socket().close(ignored);
      current.reset();
    }
    if (wasOpen) handlers.onDisconnected(coordinatorName() + ": " + why + "; reconnecting");
    if (backoff.count() <= 0) backoff = options.initialBackoff;
    timer.expires_after(backoff);
    backoff = std::min(backoff * 2, std::max(options.maxBackoff, options.initialBackoff));
    timer.async_wait([this](error_code ec) {
      if (!ec) connect();
    });
  }

  // ---- shutdown

  void beginStop() {
    stopping = true;
    timer.cancel();
    resolver.cancel();
    stopTimer.expires_after(options.timeout);
    stopTimer.async_wait([this](error_code ec) {
      if (!ec) finishStop();
    });
    const std::shared_ptr<Connection> c = current;
    if (open && c) {
      c->ws.async_close(websocket::close_code::normal, [this, c](error_code) { finishStop(); });
    } else {
      finishStop();
    }
  }

  void finishStop() {
    open = false;
    connectedFlag.store(false);
    if (current) {
      error_code ignored;
      beast::get_lowest_layer(current->ws).socket().close(ignored);
    }
    stopTimer.cancel();
    work.reset();
    io.stop();
  }
};

ReconnectingSocket::ReconnectingSocket(CoordinatorAddress address, std::string target, std::string token, std::string what,
                                       SocketOptions options, SocketHandlers handlers)
    : impl_(std::make_shared<Impl>()) {
  Impl& m = *impl_;
  if (options.timeout.count() <= 0 || options.initialBackoff.count() <= 0) {
    throw std::invalid_argument("the " + what + "'s timeout and backoff must be positive");
  }
  m.address = std::move(address);
  m.target = std::move(target);
  m.token = std::move(token);
  m.what = std::move(what);
  m.options = options;
  m.handlers = std::move(handlers);
  m.backoff = options.initialBackoff;
  asio::post(m.io, [&m] { m.connect(); });
  m.thread = std::thread([&m] { m.io.run(); });
}

ReconnectingSocket::~ReconnectingSocket() {
  Impl& m = *impl_;
  asio::post(m.io, [&m] { m.beginStop(); });
  if (m.thread.joinable()) m.thread.join();
}

bool ReconnectingSocket::send(std::string message, bool binary) {
  if (!impl_->connectedFlag.load()) return false;
  Impl& m = *impl_;
  asio::post(m.io, [&m, message = std::move(message), binary]() mutable { m.queue(std::move(message), binary); });
  return true;
}

bool ReconnectingSocket::connected() const { return impl_->connectedFlag.load(); }

std::uint64_t ReconnectingSocket::reconnects() const {
  const std::uint64_t n = impl_->connections.load();
  return n == 0 ? 0 : n - 1;
}

std::string ReconnectingSocket::lastError() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->lastError;
}

std::unique_ptr<ReconnectingSocket> peerSocket(std::string_view coordinatorUrl, std::string_view sessionId, PeerId peer,
                                               std::string token, std::string_view route, std::string what,
                                               const SocketOptions& options, SocketHandlers handlers) {
  CoordinatorAddress address = parseCoordinatorUrl(coordinatorUrl);
  if (!isToken(token)) throw std::invalid_argument("the peer token must be 64 lowercase hex characters");
  if (peer == 0) throw std::invalid_argument("peer ids count from 1");
  return std::make_unique<ReconnectingSocket>(
      std::move(address), "/api/v1/sessions/" + pathSegment(sessionId) + "/peers/" + std::to_string(peer) + "/" + std::string(route),
      std::move(token), std::move(what), options, std::move(handlers));
}

}  // namespace membrane::control::detail
