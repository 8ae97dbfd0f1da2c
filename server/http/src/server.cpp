#include "membrane/http/server.hpp"

#include <array>
#include <deque>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>
#include <variant>
#include <vector>

#include <boost/asio/bind_executor.hpp>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/asio/thread_pool.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

namespace membrane::http {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace bhttp = boost::beast::http;
namespace websocket = boost::beast::websocket;
using tcp = asio::ip::tcp;
using Clock = std::chrono::steady_clock;

namespace {

/// The one place connection faults are reported: a closed or timed-out connection is routine.
void fail(const beast::error_code& ec, const char* what) {
  if (ec == asio::error::operation_aborted || ec == websocket::error::closed || ec == bhttp::error::end_of_stream ||
      ec == beast::error::timeout || ec == asio::error::eof || ec == asio::error::connection_reset ||
      ec == asio::error::broken_pipe || ec == asio::error::not_connected) {
    return;
  }
  std::cerr << "coordinator: " << what << ": " << ec.message() << "\n";
}

class Registry;

/// A WebSocket: an event stream, a peer's control connection, an observer's frame stream or the
/// renderer's upload. Bounded text queue, one frame slot (the newest wins), one write in flight.
class WebSocketSession : public api::EventSink, public std::enable_shared_from_this<WebSocketSession> {
 public:
  WebSocketSession(beast::tcp_stream&& stream, api::Coordinator& coordinator, api::WebSocketRoute route,
                   std::size_t queueLimit)
      : ws_(std::move(stream)), coordinator_(coordinator), route_(std::move(route)), queueLimit_(queueLimit) {
    coordinator_.connectionMetrics().webSocketClients++;
  }
  ~WebSocketSession() override { coordinator_.connectionMetrics().webSocketClients--; }

  void run(api::Request request) {
    beast::get_lowest_layer(ws_).expires_never();
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.read_message_max(route_.kind == api::WebSocketRoute::Kind::FrameUpload ? api::kMaxFrameUploadBytes
                                                                               : api::kMaxClientMessageBytes);
    ws_.async_accept(request, beast::bind_front_handler(&WebSocketSession::onAccept, shared_from_this()));
  }

  void deliver(std::shared_ptr<const std::string> message) override {
    asio::post(ws_.get_executor(), [self = shared_from_this(), message = std::move(message)]() mutable {
      self->enqueue(std::move(message));
    });
  }

  void deliverFrame(std::shared_ptr<const std::string> frame, std::uint64_t number) override {
    asio::post(ws_.get_executor(), [self = shared_from_this(), frame = std::move(frame), number]() mutable {
      if (self->closing_ || self->finished_) return;
      if (self->frame_) self->coordinator_.connectionMetrics().framesDropped++;  // the newest wins
      self->frame_ = std::move(frame);
      self->frameNumber_ = number;
      if (!self->writing_ && self->accepted_) self->doWrite();
    });
  }

  void close() override {
    asio::post(ws_.get_executor(), [self = shared_from_this()] {
      self->closing_ = true;
      if (!self->writing_) self->doClose();
    });
  }

 private:
  void onAccept(beast::error_code ec) {
    if (ec) return fail(ec, "websocket accept");
    accepted_ = true;
    if (!coordinator_.attach(route_, shared_from_this())) {
      closing_ = true;
      closeCode_ = websocket::close_code::policy_error;
      doClose();
      return;
    }
    doRead();
  }

  void doRead() { ws_.async_read(buffer_, beast::bind_front_handler(&WebSocketSession::onRead, shared_from_this())); }

  void onRead(beast::error_code ec, std::size_t) {
    if (ec) {
      if (ec == websocket::error::message_too_big) coordinator_.connectionMetrics().refused(api::Limit::Message);
      if (ec != websocket::error::closed) fail(ec, "websocket read");
      finish();
      return;
    }
    std::optional<std::string> reply;
    using Kind = api::WebSocketRoute::Kind;
    if (route_.kind == Kind::Control && ws_.got_text()) {
      reply = coordinator_.onControlMessage(shared_from_this(), beast::buffers_to_string(buffer_.data()));
    } else if (route_.kind == Kind::Frames && ws_.got_text()) {
      reply = coordinator_.onObserverMessage(shared_from_this(), beast::buffers_to_string(buffer_.data()));
    } else if (route_.kind == Kind::FrameUpload && ws_.got_binary()) {
      reply = coordinator_.onFrame(shared_from_this(), beast::buffers_to_string(buffer_.data()));
    }
    if (reply) enqueue(std::make_shared<const std::string>(std::move(*reply)));
    buffer_.consume(buffer_.size());
    doRead();
  }

  void enqueue(std::shared_ptr<const std::string> message) {
    if (closing_ || finished_) return;
    queue_.push_back(std::move(message));
    if (queue_.size() > queueLimit_) {
      queue_.pop_front();  // the oldest goes; the client is told how many before the next one
      ++droppedUnsent_;
      coordinator_.connectionMetrics().eventsDropped++;
    }
    if (!writing_ && accepted_) doWrite();
  }

  void doWrite() {
    if (droppedUnsent_ > 0) {
      current_ = std::make_shared<const std::string>("{\"type\":\"dropped\",\"count\":" + std::to_string(droppedUnsent_) + "}");
      droppedUnsent_ = 0;
    } else if (!queue_.empty()) {
      current_ = std::move(queue_.front());
      queue_.pop_front();
    } else if (frame_) {
      current_ = std::move(frame_);
      frame_.reset();
      writing_ = true;
      writingFrame_ = true;
      writingNumber_ = frameNumber_;
      ws_.binary(true);
      ws_.async_write(asio::buffer(*current_), beast::bind_front_handler(&WebSocketSession::onWrite, shared_from_this()));
      return;
    } else {
      writing_ = false;
      if (closing_) doClose();
      return;
    }
    writing_ = true;
    ws_.text(true);
    ws_.async_write(asio::buffer(*current_), beast::bind_front_handler(&WebSocketSession::onWrite, shared_from_this()));
  }

  void onWrite(beast::error_code ec, std::size_t bytes) {
    if (ec) {
      fail(ec, "websocket write");
      writing_ = false;
      finish();
      return;
    }
    coordinator_.connectionMetrics().bytesRelayed += bytes;
    if (writingFrame_) {
      writingFrame_ = false;
      coordinator_.connectionMetrics().framesRelayed++;
      coordinator_.frameSent(shared_from_this(), writingNumber_);
    }
    doWrite();
  }

  void doClose() {
    if (closeSent_ || finished_ || !accepted_) return;
    closeSent_ = true;
    ws_.async_close(closeCode_, [self = shared_from_this()](beast::error_code ec) {
      if (ec) fail(ec, "websocket close");
    });
  }

  void finish() {
    if (finished_) return;
    finished_ = true;
    queue_.clear();
    frame_.reset();
    coordinator_.detach(shared_from_this());
  }

  websocket::stream<beast::tcp_stream> ws_;
  api::Coordinator& coordinator_;
  api::WebSocketRoute route_;
  std::size_t queueLimit_;
  beast::flat_buffer buffer_;
  std::deque<std::shared_ptr<const std::string>> queue_;
  std::shared_ptr<const std::string> current_;
  std::shared_ptr<const std::string> frame_;  // the newest frame not yet written (observers)
  std::uint64_t frameNumber_ = 0;    // the renderer's number of frame_
  bool writingFrame_ = false;
  std::uint64_t writingNumber_ = 0;  // of the frame being written
  std::uint64_t droppedUnsent_ = 0;
  bool accepted_ = false;
  bool writing_ = false;
  bool closing_ = false;
  bool closeSent_ = false;
  bool finished_ = false;
  websocket::close_reason closeCode_{websocket::close_code::going_away};
};

class HttpSession;

/// The open HTTP connections, so that a stop can close the idle ones. A std::map rather than an
/// unordered one: a std::map's lookups after its destructor read its freed nodes, so ASan reports
/// a connection deregistering from a destroyed registry (server_stop_test guards Server::Impl's
/// member order with it); an emptied unordered_map reads nothing and the fault goes unseen.
class Registry {
 public:
  void add(HttpSession* key, std::weak_ptr<HttpSession> session) {
    std::lock_guard lock(mutex_);
    sessions_[key] = std::move(session);
  }
  void remove(HttpSession* key) {
    std::lock_guard lock(mutex_);
    sessions_.erase(key);
  }
  std::vector<std::shared_ptr<HttpSession>> all() {
    std::lock_guard lock(mutex_);
    std::vector<std::shared_ptr<HttpSession>> out;
    for (auto& [key, weak] : sessions_) {
      if (auto s = weak.lock()) out.push_back(std::move(s));
    }
    return out;
  }

 private:
  std::mutex mutex_;
  std::map<HttpSession*, std::weak_ptr<HttpSession>> sessions_;
};

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket&& socket, api::Coordinator& coordinator, const ServerOptions& options, Registry& registry,
              std::atomic<bool>& stopping, asio::thread_pool& bulk)
      : stream_(std::move(socket)), coordinator_(coordinator), options_(options), registry_(registry), stopping_(stopping),
        bulk_(bulk) {
    coordinator_.connectionMetrics().httpConnections++;
  }
  ~HttpSession() {
    registry_.remove(this);
    coordinator_.connectionMetrics().httpConnections--;
  }

  void run() {
    registry_.add(this, weak_from_this());
    asio::dispatch(stream_.get_executor(), beast::bind_front_handler(&HttpSession::doRead, shared_from_this()));
  }

  /// Graceful stop: an idle connection closes now, a busy one after its response.
  void shutdown() {
    asio::post(stream_.get_executor(), [self = shared_from_this()] {
      if (!self->busy_) {
        beast::error_code ec;
        self->stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
        self->stream_.close();
      }
    });
  }

 private:
  void doRead() {
    if (stopping_) return closeAfterWrite();
    busy_ = false;
    parser_.emplace();
    parser_->header_limit(api::kMaxHeaderBytes);
    // The route's own limit is applied once the target is known (onHeader); this one only
    // keeps the header parser from refusing a large geometry upload before that.
    parser_->body_limit(coordinator_.maxBodyLimit());
    stream_.expires_after(options_.readTimeout);
    bhttp::async_read_header(stream_, buffer_, *parser_,
                             beast::bind_front_handler(&HttpSession::onHeader, shared_from_this()));
  }

  void onHeader(beast::error_code ec, std::size_t) {
    busy_ = true;
    if (ec == bhttp::error::end_of_stream) return closeAfterWrite();
    if (ec == bhttp::error::body_limit) {
      coordinator_.connectionMetrics().refused(coordinator_.bodyLimitKind(parser_->get().target()));
      return reply(api::errorResponse(413, "payload_too_large", "the body is over the limit of " +
                                                                    std::to_string(coordinator_.maxBodyLimit()) + " bytes",
                                      {}, 11, false));
    }
    if (ec == bhttp::error::header_limit) {
      coordinator_.connectionMetrics().refused(api::Limit::Header);
      // 413 rather than 431 so that every size limit reads the same to clients (the API's contract).
      return reply(api::errorResponse(413, "payload_too_large", "the request's header is over 8 KiB", {}, 11, false));
    }
    if (ec) {
      if (ec != beast::error::timeout && ec != asio::error::operation_aborted) {
        return reply(api::errorResponse(400, "invalid_request", "not an HTTP/1.1 request: " + ec.message(), {}, 11, false));
      }
      fail(ec, "read header");
      return closeAfterWrite();
    }
    const auto& header = parser_->get();
    const std::uint64_t limit = coordinator_.bodyLimit(header.target());
    if (const auto length = parser_->content_length(); length && *length > limit) {
      coordinator_.connectionMetrics().refused(coordinator_.bodyLimitKind(header.target()));
      return reply(api::errorResponse(413, "payload_too_large",
                                      "the body of " + std::to_string(*length) + " bytes is over this route's limit of " +
                                          std::to_string(limit),
                                      {}, header.version(), false));
    }
    parser_->body_limit(limit);
    stream_.expires_after(options_.readTimeout);
    bhttp::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&HttpSession::onRead, shared_from_this()));
  }

  void onRead(beast::error_code ec, std::size_t) {
    if (ec == bhttp::error::body_limit) {
      coordinator_.connectionMetrics().refused(coordinator_.bodyLimitKind(parser_->get().target()));
      return reply(api::errorResponse(413, "payload_too_large", "the body is over this route's limit of " +
                                                                    std::to_string(coordinator_.bodyLimit(parser_->get().target())) + " bytes",
                                      {}, 11, false));
    }
    if (ec) {
      if (ec != beast::error::timeout && ec != asio::error::operation_aborted && ec != bhttp::error::end_of_stream) {
        return reply(api::errorResponse(400, "invalid_request", "the request could not be read: " + ec.message(), {}, 11, false));
      }
      fail(ec, "read");
      return closeAfterWrite();
    }
    api::Request request = parser_->release();
    if (websocket::is_upgrade(request)) {
      auto decision = coordinator_.authorizeWebSocket(request);
      if (auto* route = std::get_if<api::WebSocketRoute>(&decision)) {
        registry_.remove(this);
        std::make_shared<WebSocketSession>(std::move(stream_), coordinator_, std::move(*route), options_.webSocketQueueLimit)
            ->run(std::move(request));
        return;
      }
      return reply(std::move(std::get<api::Response>(decision)));
    }
    if (api::servedApart(request)) return serveApart(std::move(request));
    std::visit([this](auto&& response) { reply(std::move(response)); }, coordinator_.handle(request));
  }

  /// A bulk transfer (a session's geometry): handled on the bulk thread, so that decoding and
  /// storing 64 MiB holds up no other connection of this I/O thread; the response is written
  /// back on this connection's strand. The connection reads nothing more meanwhile.
  void serveApart(api::Request request) {
    asio::post(bulk_, [self = shared_from_this(), executor = stream_.get_executor(), request = std::move(request)]() mutable {
      std::optional<api::Reply> answer;
      try {
        answer.emplace(self->coordinator_.handle(request));
      } catch (const std::exception& error) {  // handle() does not throw; memory may still run out
        answer.emplace(api::errorResponse(500, "internal", std::string("the coordinator failed: ") + error.what(), {},
                                          request.version(), false));
      }
      asio::post(executor, [self = std::move(self), answer = std::move(answer)]() mutable {
        std::visit([&self](auto&& response) { self->reply(std::move(response)); }, std::move(*answer));
      });
    });
  }

  /// A response in memory (api::Response) or a static file streamed from disk (api::FileResponse).
  template <class Body>
  void reply(bhttp::response<Body> response) {
    if (stopping_) response.keep_alive(false);
    auto message = std::make_shared<bhttp::response<Body>>(std::move(response));
    keepAlive_ = message->keep_alive();
    response_ = message;  // kept until its write completes, whatever its body type
    stream_.expires_after(options_.readTimeout);
    bhttp::async_write(stream_, *message, beast::bind_front_handler(&HttpSession::onWrite, shared_from_this()));
  }

  void onWrite(beast::error_code ec, std::size_t) {
    const bool keepAlive = response_ && keepAlive_;
    response_.reset();
    if (ec) return fail(ec, "write");
    if (!keepAlive) return closeAfterWrite();
    doRead();
  }

  /// Half-closes, then reads and discards what the client still sends (a body we refused) for
  /// a moment: closing with unread bytes would reset the connection and lose our response.
  void closeAfterWrite() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    if (ec) return;
    stream_.expires_after(std::chrono::seconds(1));
    linger();
  }

  void linger() {
    stream_.async_read_some(asio::buffer(discard_), [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (!ec) self->linger();
    });
  }

  beast::tcp_stream stream_;
  api::Coordinator& coordinator_;
  const ServerOptions& options_;
  Registry& registry_;
  std::atomic<bool>& stopping_;
  asio::thread_pool& bulk_;
  beast::flat_buffer buffer_;
  std::optional<bhttp::request_parser<bhttp::string_body>> parser_;
  std::shared_ptr<void> response_;
  bool keepAlive_ = false;
  std::array<char, 4096> discard_{};
  bool busy_ = false;
};

}  // namespace

struct Server::Impl : std::enable_shared_from_this<Server::Impl> {
  Impl(api::Coordinator& c, ServerOptions o)
      : coordinator(c), options(std::move(o)), io(std::max(1, options.threads)), acceptor(asio::make_strand(io)),
        signals(io), expiry(io), deadline(io), acceptPause(io) {}

  api::Coordinator& coordinator;
  ServerOptions options;
  // IMPORTANT: what the connections refer to is declared before `io`, so it is destroyed after
  // it. A stop that reaches its deadline calls io.stop() with connections still busy; their
  // handlers stay in `io` until `io` is destroyed, and destroying them destroys the connections,
  // whose destructors remove themselves from `registry`.
  Registry registry;
  std::atomic<bool> stopping{false};
  asio::io_context io;
  tcp::acceptor acceptor;
  asio::signal_set signals;
  asio::steady_timer expiry;
  asio::steady_timer deadline;  // polls for the last connection during a stop
  asio::steady_timer acceptPause;
  // Bulk transfers (api::servedApart), one at a time: the store's geometry file serves one
  // anyway. Declared after `io`, so destroyed (joined) first: its jobs post their responses to
  // `io`.
  asio::thread_pool bulk{1};
  std::once_flag stopOnce;

  void doAccept() {
    acceptor.async_accept(asio::make_strand(io), [self = shared_from_this()](beast::error_code ec, tcp::socket socket) {
      if (ec) {
        if (self->stopping || ec == asio::error::operation_aborted) return;
        fail(ec, "accept");
        // Out of descriptors (or memory): retrying at once would spin; connections queue meanwhile.
        self->acceptPause.expires_after(std::chrono::milliseconds(100));
        self->acceptPause.async_wait([self](beast::error_code waitEc) {
          if (!waitEc && !self->stopping) self->doAccept();
        });
        return;
      } else {
        beast::error_code ignored;
        socket.set_option(tcp::no_delay(true), ignored);
        std::make_shared<HttpSession>(std::move(socket), self->coordinator, self->options, self->registry, self->stopping,
                                      self->bulk)
            ->run();
      }
      self->doAccept();
    });
  }

  void scheduleExpiry() {
    expiry.expires_after(options.expiryInterval);
    expiry.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (ec || self->stopping) return;
      self->coordinator.expireSilentPeers();
      self->coordinator.expireIdleSessions();
      self->coordinator.saveHeard();
      self->scheduleExpiry();
    });
  }

  /// The stop is over when the last connection has gone (then the loop runs out of work and
  /// run() returns), or at the deadline, whatever is left.
  void waitForConnections(Clock::time_point until) {
    const auto& metrics = coordinator.connectionMetrics();
    if (metrics.httpConnections == 0 && metrics.webSocketClients == 0) return;
    if (Clock::now() > until) {
      io.stop();
      return;
    }
    deadline.expires_after(std::chrono::milliseconds(10));
    deadline.async_wait([self = shared_from_this(), until](beast::error_code ec) {
      if (!ec) self->waitForConnections(until);
    });
  }

  void beginStop() {
    std::call_once(stopOnce, [this] {
      stopping = true;
      asio::post(acceptor.get_executor(), [self = shared_from_this()] {
        beast::error_code ec;
        self->acceptor.close(ec);
        self->signals.cancel(ec);
        self->expiry.cancel();
        self->acceptPause.cancel();
        self->waitForConnections(Clock::now() + self->options.stopDeadline);
      });
      coordinator.beginShutdown();
      for (const auto& session : registry.all()) session->shutdown();
    });
  }
};

Server::Server(api::Coordinator& coordinator, ServerOptions options)
    : impl_(std::make_shared<Impl>(coordinator, std::move(options))) {
  Impl& m = *impl_;
  beast::error_code ec;
  const auto address = asio::ip::make_address(m.options.address, ec);
  if (ec) throw std::runtime_error("--listen: \"" + m.options.address + "\" is not an IP address (" + ec.message() + ")");
  const tcp::endpoint endpoint{address, m.options.port};
  const std::string where = m.options.address + ":" + std::to_string(m.options.port);
  m.acceptor.open(endpoint.protocol(), ec);
  if (!ec) m.acceptor.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) m.acceptor.bind(endpoint, ec);
  if (!ec) m.acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) throw std::runtime_error("cannot listen on " + where + ": " + ec.message());
}

Server::~Server() {
  impl_->beginStop();
  impl_->io.stop();
  impl_->bulk.join();  // no transfer may call the coordinator once the server is gone
}

boost::asio::ip::tcp::endpoint Server::endpoint() const { return impl_->acceptor.local_endpoint(); }

void Server::run() {
  Impl& m = *impl_;
  if (m.options.handleSignals) {
    m.signals.add(SIGINT);
    m.signals.add(SIGTERM);
    m.signals.async_wait([self = impl_](beast::error_code ec, int) {
      if (!ec) self->beginStop();
    });
  }
  m.doAccept();
  m.scheduleExpiry();
  std::vector<std::thread> threads;
  for (int i = 1; i < m.options.threads; ++i) threads.emplace_back([&m] { m.io.run(); });
  m.io.run();
  for (auto& t : threads) t.join();
  m.bulk.join();  // a transfer the stop's deadline cut off still finishes its call into the coordinator
}

void Server::stop() { impl_->beginStop(); }

}  // namespace membrane::http
