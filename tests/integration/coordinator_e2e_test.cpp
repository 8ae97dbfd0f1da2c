// The coordinator over real sockets on loopback, with a Beast client: HTTP keep-alive, both
// WebSocket routes, frames to observers, a slow client's bounded queue, geometry transfers on
// their own thread, limits, timeouts, hostile bytes, and the graceful stop.
#include "membrane/http/server.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include "coordinator_test_support.hpp"
#include "membrane/protocol/frame.hpp"

namespace membrane::api::test {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using bhttp::verb;

/// A coordinator serving on a free loopback port from a thread of its own.
class Running {
 public:
  explicit Running(const std::filesystem::path& data, http::ServerOptions options = {}, Limits limits = {})
      : coordinator_({data, std::nullopt, limits}) {
    options.address = "127.0.0.1";
    options.port = 0;
    options.handleSignals = false;
    server_ = std::make_unique<http::Server>(coordinator_, options);
    port_ = server_->endpoint().port();
    thread_ = std::thread([this] { server_->run(); });
  }
  ~Running() { stop(); }
  void stop() {
    if (!thread_.joinable()) return;
    server_->stop();
    thread_.join();
    coordinator_.flush();
  }
  std::uint16_t port() const { return port_; }
  Coordinator& coordinator() { return coordinator_; }

 private:
  Coordinator coordinator_;
  std::unique_ptr<http::Server> server_;
  std::uint16_t port_ = 0;
  std::thread thread_;
};

/// One keep-alive HTTP connection.
class Client {
 public:
  explicit Client(std::uint16_t port) : stream_(io_) { stream_.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port)); }
  Response send(verb method, const std::string& target, const std::string& body = {}, const std::string& token = {},
                const std::string& type = "application/json") {
    Request request = makeRequest(method, target, body, token, type);
    request.keep_alive(true);
    bhttp::write(stream_, request);
    Response response;
    bhttp::response_parser<bhttp::string_body> parser;
    parser.body_limit(128u << 20);
    bhttp::read(stream_, buffer_, parser);
    return parser.release();
  }
  beast::tcp_stream& stream() { return stream_; }

 private:
  asio::io_context io_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
};

/// A WebSocket client (blocking reads with a deadline).
class Socket {
 public:
  Socket(std::uint16_t port, const std::string& target, int receiveBuffer = 0) : ws_(io_) {
    auto& socket = beast::get_lowest_layer(ws_);
    socket.socket().open(tcp::v4());
    if (receiveBuffer > 0) socket.socket().set_option(asio::socket_base::receive_buffer_size(receiveBuffer));
    socket.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
    ws_.handshake("127.0.0.1", target);
  }
  json read() {
    beast::get_lowest_layer(ws_).expires_after(std::chrono::seconds(10));
    beast::flat_buffer buffer;
    ws_.read(buffer);
    return json::parse(beast::buffers_to_string(buffer.data()));
  }
  /// Reads until a message of the type arrives; the ones before it are kept in `skipped`.
  json readType(const std::string& type, std::vector<json>* skipped = nullptr) {
    for (;;) {
      json m = read();
      if (m["type"] == type) return m;
      if (skipped) skipped->push_back(m);
    }
  }
  /// The next message, text or binary (binary: true).
  std::pair<std::string, bool> readAny() {
    beast::get_lowest_layer(ws_).expires_after(std::chrono::seconds(10));
    beast::flat_buffer buffer;
    ws_.read(buffer);
    return {beast::buffers_to_string(buffer.data()), ws_.got_binary()};
  }
  void write(const std::string& text) {
    ws_.text(true);
    ws_.write(asio::buffer(text));
  }
  void writeBinary(const std::string& bytes) {
    ws_.binary(true);
    ws_.write(asio::buffer(bytes));
  }
  void close() { ws_.close(websocket::close_code::normal); }
  websocket::stream<beast::tcp_stream>& ws() { return ws_; }

 private:
  asio::io_context io_;
  websocket::stream<beast::tcp_stream> ws_;
};

struct Session {
  std::string id, owner;
};

Session create(Client& client, double heartbeat = 2, bool observe = false) {
  const Response r = client.send(verb::post, "/api/v1/sessions", sessionBody(heartbeat, 6, observe));
  EXPECT_EQ(r.result_int(), 201) << r.body();
  return {bodyOf(r)["session"]["id"], bodyOf(r)["owner_token"]};
}

json joinPeer(Client& client, const Session& s, int port, const std::string& role = "actor") {
  const Response r = client.send(verb::post, "/api/v1/sessions/" + s.id + "/peers",
                                 json{{"role", role}, {"endpoint", "127.0.0.1:" + std::to_string(port)}}.dump(), s.owner);
  EXPECT_EQ(r.result_int(), 201) << r.body();
  return bodyOf(r);
}

TEST(CoordinatorEndToEnd, EventsAndControlOverWebSockets) {
  ScratchDir dir;
  Running server(dir.path());
  Client client(server.port());
  const Session s = create(client);
  EXPECT_EQ(client.send(verb::get, "/api/v1/sessions/" + s.id).result_int(), 200) << "keep-alive: a second request";

  Socket events(server.port(), "/api/v1/sessions/" + s.id + "/events");
  const json hello = events.read();
  EXPECT_EQ(hello["type"], "hello");
  EXPECT_EQ(hello["session"], s.id);

  const json a = joinPeer(client, s, 41000);
  const json b = joinPeer(client, s, 41001);
  const auto aId = a["peer"]["id"].get<int>();
  EXPECT_EQ(events.readType("peer_joined")["peer"]["id"], aId);
  EXPECT_EQ(events.readType("partition_changed")["partition"]["actors"], json::array({aId}));

  Socket control(server.port(), "/api/v1/sessions/" + s.id + "/peers/" + std::to_string(aId) + "/control?token=" +
                                    a["peer_token"].get<std::string>());
  const json controlHello = control.read();
  EXPECT_EQ(controlHello["type"], "hello");
  EXPECT_EQ(controlHello["partition"]["actors"].size(), 2u);

  // A poke at a's own point lands on a's control socket at once.
  const json plan = bodyOf(client.send(verb::get, "/api/v1/sessions/" + s.id + "/partition"));
  const json poke = {{"level", 6}, {"face", 0}, {"barycentric", {1, 0, 0}}, {"force_n", 2}, {"duration_s", 0.2}};
  const Response routed = client.send(verb::post, "/api/v1/sessions/" + s.id + "/pokes", poke.dump(), s.owner);
  ASSERT_EQ(routed.result_int(), 202) << routed.body();
  if (bodyOf(routed)["routed_to"] == aId) {
    EXPECT_EQ(control.readType("poke")["poke"]["force_n"], 2.0);
  }
  // A heartbeat sent over the control socket is an event for observers.
  control.write(R"({"type":"heartbeat","stats":{"fps":59.5}})");
  EXPECT_EQ(events.readType("stats")["stats"]["fps"], 59.5);
  control.write("not json");
  EXPECT_EQ(control.readType("error")["type"], "error");

  // Closing the control socket drops a at once; its tiles go to b.
  control.close();
  const json left = events.readType("peer_left");
  EXPECT_EQ(left["peer_id"], aId);
  EXPECT_EQ(left["reason"], "disconnected");
  EXPECT_EQ(events.readType("partition_changed")["partition"]["actors"], json::array({b["peer"]["id"]}));

  // A refused upgrade is an HTTP error before the handshake.
  EXPECT_THROW(Socket(server.port(), "/api/v1/sessions/" + s.id + "/peers/" + std::to_string(aId) + "/control?token=x"),
               beast::system_error);
  EXPECT_THROW(Socket(server.port(), "/api/v1/sessions/ffffffffffffffff/events"), beast::system_error);
}

TEST(CoordinatorEndToEnd, ASlowClientLosesTheOldestEventsAndIsToldHowMany) {
  ScratchDir dir;
  http::ServerOptions options;
  options.webSocketQueueLimit = 8;
  Running server(dir.path(), options);
  Client client(server.port());
  const Session s = create(client, 60);
  const json a = joinPeer(client, s, 41000);
  const std::string heartbeat = "/api/v1/sessions/" + s.id + "/peers/" + std::to_string(a["peer"]["id"].get<int>()) + "/heartbeat";

  Socket slow(server.port(), "/api/v1/sessions/" + s.id + "/events", 4096);
  const json hello = slow.read();
  const std::uint64_t first = hello["last_seq"].get<std::uint64_t>() + 1;
  // Large events, many of them, while the client reads nothing: the socket buffers fill, the
  // queue overflows.
  json stats = json::object();
  for (int k = 0; k < 32; ++k) stats["counter_with_a_long_name_to_make_the_event_big_" + std::to_string(k)] = k * 1.5;
  const std::string body = json{{"stats", stats}}.dump();
  constexpr int kEvents = 3000;
  for (int i = 0; i < kEvents; ++i) ASSERT_EQ(client.send(verb::post, heartbeat, body, a["peer_token"]).result_int(), 200);
  const std::uint64_t last = first + kEvents - 1;

  std::uint64_t received = 0;
  std::uint64_t dropped = 0;
  std::uint64_t previous = 0;
  for (;;) {
    const json m = slow.read();
    if (m["type"] == "dropped") {
      dropped += m["count"].get<std::uint64_t>();
      continue;
    }
    ASSERT_EQ(m["type"], "stats");
    const auto seq = m["seq"].get<std::uint64_t>();
    EXPECT_GT(seq, previous) << "in order";
    previous = seq;
    ++received;
    if (seq == last) break;
  }
  EXPECT_GT(dropped, 0u) << "the queue overflowed";
  EXPECT_EQ(received + dropped, std::uint64_t(kEvents)) << "every event was either delivered or counted as dropped";
  const std::string metrics = client.send(verb::get, "/metrics").body();
  EXPECT_NE(metrics.find("membrane_events_dropped_total " + std::to_string(dropped)), std::string::npos) << metrics;
}

// Frames over real sockets: the renderer uploads many large frames while one observer reads
// them all and another reads nothing; the slow one costs one frame slot, not a queue, and
// gets the newest frame when it reads again; the renderer hears frames taken as the fast one writes.
TEST(CoordinatorEndToEnd, FramesReachObserversAndTheNewestWinsForASlowOne) {
  ScratchDir dir;
  Running server(dir.path());
  Client client(server.port());
  const Session s = create(client, 60, /*observe=*/true);
  const json viewer = joinPeer(client, s, 41002, "viewer");
  const std::string viewerId = std::to_string(viewer["peer"]["id"].get<int>());
  Socket renderer(server.port(), "/api/v1/sessions/" + s.id + "/peers/" + viewerId + "/frames?token=" +
                                     viewer["peer_token"].get<std::string>());
  EXPECT_EQ(renderer.readType("views")["views"], json::array());
  const std::string frames = "/api/v1/sessions/" + s.id + "/frames";
  Socket fast(server.port(), frames), slow(server.port(), frames, 4096);
  EXPECT_EQ(fast.readType("hello")["renderer"], viewer["peer"]["id"]);
  slow.readType("hello");
  const std::string view = R"({"type": "view", "view": {"width": 320, "height": 240}})";
  fast.write(view);
  slow.write(view);
  const auto viewId = fast.readType("view")["view_id"].get<std::uint64_t>();
  EXPECT_EQ(slow.readType("view")["view_id"], viewId);
  EXPECT_EQ(renderer.readType("views")["views"].size(), 1u);

  constexpr std::uint64_t kFrames = 200;
  const auto frameOf = [&](std::uint64_t n) {
    protocol::FrameMeta meta;
    meta.view = viewId;
    meta.frame = n;
    std::vector<std::byte> jpeg(64 * 1024, std::byte{std::uint8_t(n)});
    jpeg[0] = std::byte{0xff};
    jpeg[1] = std::byte{0xd8};
    const auto bytes = protocol::encodeFrame(meta, jpeg);
    return std::string(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  };
  std::thread upload([&] {
    for (std::uint64_t n = 1; n <= kFrames; ++n) renderer.writeBinary(frameOf(n));
  });
  std::uint64_t last = 0, got = 0;
  while (last < kFrames) {
    const auto [bytes, binary] = fast.readAny();
    if (!binary) continue;
    const auto decoded = protocol::decodeFrame(std::span(reinterpret_cast<const std::byte*>(bytes.data()), bytes.size()));
    ASSERT_TRUE(decoded.meta) << decoded.error;
    EXPECT_GT(decoded.meta->frame, last) << "in order";
    last = decoded.meta->frame;
    ++got;
  }
  upload.join();
  EXPECT_GT(got, 0u);
  // The renderer heard frames taken, in order, up to the last.
  std::uint64_t taken = 0;
  while (taken < kFrames) {
    const json m = renderer.readType("taken");
    EXPECT_GT(m["frame"].get<std::uint64_t>(), taken);
    taken = m["frame"];
  }
  // The slow observer now reads: a few frames at most (its socket's buffers and one slot), the
  // newest last.
  std::uint64_t slowLast = 0, slowGot = 0;
  while (slowLast < kFrames) {
    const auto [bytes, binary] = slow.readAny();
    if (!binary) continue;
    const auto decoded = protocol::decodeFrame(std::span(reinterpret_cast<const std::byte*>(bytes.data()), bytes.size()));
    ASSERT_TRUE(decoded.meta);
    slowLast = decoded.meta->frame;
    ++slowGot;
  }
  EXPECT_LT(slowGot, kFrames / 2) << "the slow observer's frames were replaced, not queued";
  // Every frame an observer did not get was replaced in its slot, and counted.
  const std::string metrics = client.send(verb::get, "/metrics").body();
  EXPECT_NE(metrics.find("membrane_frames_dropped_total " + std::to_string((kFrames - got) + (kFrames - slowGot))), std::string::npos)
      << metrics;
}

// The geometry routes are served on server/http's bulk thread: uploads and downloads on one
// keep-alive connection, other requests on another at the same time, on one I/O thread. Every
// answer is right (the bytes come back as they went in), and the bulk connection goes on with
// ordinary requests after its transfers. (How long the others wait is bench/
// coordinator_geometry_stall.py's to measure, not a test's.)
TEST(CoordinatorEndToEnd, GeometryTransfersAreServedBesideEverythingElse) {
  ScratchDir dir;
  Running server(dir.path());
  Client bulk(server.port());
  const Response created = bulk.send(verb::post, "/api/v1/sessions", sessionBody(2, 8));
  ASSERT_EQ(created.result_int(), 201) << created.body();
  const std::string id = bodyOf(created)["session"]["id"], owner = bodyOf(created)["owner_token"];
  const std::string route = "/api/v1/sessions/" + id + "/geometry";
  const std::string mgrid = mgridBytes(8);
  std::atomic<bool> done{false};
  std::vector<std::string> wrong;
  std::thread transfers([&] {
    for (int i = 0; i < 4; ++i) {
      const Response put = bulk.send(verb::put, route, mgrid, owner, "application/octet-stream");
      if (put.result_int() != 204) wrong.push_back("PUT " + std::to_string(put.result_int()) + " " + put.body());
      const Response get = bulk.send(verb::get, route);
      if (get.result_int() != 200 || get.body() != mgrid) wrong.push_back("GET " + std::to_string(get.result_int()));
    }
    done = true;
  });
  Client other(server.port());
  int answered = 0;
  while (!done) {
    EXPECT_EQ(other.send(verb::get, "/healthz").result_int(), 200);
    EXPECT_EQ(other.send(verb::get, "/api/v1/sessions/" + id).result_int(), 200);
    ++answered;
  }
  transfers.join();
  EXPECT_EQ(wrong, std::vector<std::string>{});
  EXPECT_GT(answered, 0);
  EXPECT_TRUE(bodyOf(bulk.send(verb::get, "/api/v1/sessions/" + id))["has_geometry"]);
  EXPECT_EQ(bulk.send(verb::get, "/healthz").result_int(), 200);
}

/// The value of one line of /metrics ("name{labels} value"); -1 when the line is missing.
double metric(Client& client, const std::string& series) {
  const std::string text = client.send(verb::get, "/metrics").body();
  const std::string prefix = "\n" + series + " ";
  const auto at = text.find(prefix);
  return at == std::string::npos ? -1 : std::stod(text.substr(at + prefix.size()));
}

TEST(CoordinatorEndToEnd, LimitsTimeoutsAndHostileBytes) {
  ScratchDir dir;
  http::ServerOptions options;
  options.readTimeout = std::chrono::milliseconds(300);
  Limits limits;
  limits.geometryBytes = 64 * 1024;
  Running server(dir.path(), options, limits);
  {
    Client client(server.port());
    const Response r = client.send(verb::post, "/api/v1/sessions", std::string((1u << 20) + 1, ' '));
    EXPECT_EQ(r.result_int(), 413);
    EXPECT_EQ(bodyOf(r)["error"]["code"], "payload_too_large");
  }
  {
    Client client(server.port());
    Request request = makeRequest(verb::get, "/healthz");
    request.set("X-Filler", std::string(9000, 'x'));
    bhttp::write(client.stream(), request);
    beast::flat_buffer buffer;
    Response response;
    bhttp::read(client.stream(), buffer, response);
    EXPECT_EQ(response.result_int(), 413);
  }
  {
    // Not HTTP at all.
    Client client(server.port());
    asio::write(client.stream(), asio::buffer(std::string("\x16\x03\x01 hello tls?\r\n\r\n")));
    beast::flat_buffer buffer;
    Response response;
    bhttp::read(client.stream(), buffer, response);
    EXPECT_EQ(response.result_int(), 400);
  }
  {
    // Silent after connecting: the server hangs up after its read timeout.
    Client client(server.port());
    const auto start = std::chrono::steady_clock::now();
    char byte;
    beast::error_code ec;
    client.stream().expires_after(std::chrono::seconds(5));
    client.stream().read_some(asio::buffer(&byte, 1), ec);
    EXPECT_TRUE(ec == asio::error::eof || ec == asio::error::connection_reset) << ec.message();
    EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(3));
  }
  Client client(server.port());
  EXPECT_EQ(client.send(verb::get, "/healthz").result_int(), 200) << "still serving";
  {
    // A geometry upload over the configured limit, announced by its Content-Length.
    const Session s = create(client);
    Client uploader(server.port());
    const Response r = uploader.send(verb::put, "/api/v1/sessions/" + s.id + "/geometry", std::string(64 * 1024 + 1, 'x'),
                                     s.owner, "application/octet-stream");
    EXPECT_EQ(r.result_int(), 413);
    EXPECT_NE(r.body().find("65536"), std::string::npos) << r.body();
    // A WebSocket message over 64 KiB: the connection closes with "too big".
    Socket events(server.port(), "/api/v1/sessions/" + s.id + "/events");
    events.read();  // hello
    events.write(std::string(kMaxClientMessageBytes + 1, ' '));
    beast::error_code ec;
    beast::flat_buffer buffer;
    beast::get_lowest_layer(events.ws()).expires_after(std::chrono::seconds(10));
    while (!ec) events.ws().read(buffer, ec);
    EXPECT_EQ(ec, websocket::error::closed) << ec.message();
    EXPECT_EQ(events.ws().reason().code, websocket::close_code::too_big);
  }
  // Each of server/http's refusals is counted, under its limit's name.
  Client metrics(server.port());
  EXPECT_EQ(metric(metrics, "membrane_limit_refusals_total{limit=\"body\"}"), 1);
  EXPECT_EQ(metric(metrics, "membrane_limit_refusals_total{limit=\"header\"}"), 1);
  EXPECT_EQ(metric(metrics, "membrane_limit_refusals_total{limit=\"geometry\"}"), 1);
  for (int i = 0; i < 50 && metric(metrics, "membrane_limit_refusals_total{limit=\"message\"}") != 1; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // counted when the server's read ends
  }
  EXPECT_EQ(metric(metrics, "membrane_limit_refusals_total{limit=\"message\"}"), 1);
}

TEST(CoordinatorEndToEnd, GracefulStopClosesSocketsAndKeepsPeers) {
  ScratchDir dir;
  std::string sessionId;
  int peerId = 0;
  {
    Running server(dir.path());
    Client client(server.port());
    const Session s = create(client);
    sessionId = s.id;
    const json a = joinPeer(client, s, 41000);
    peerId = a["peer"]["id"];
    Socket control(server.port(), "/api/v1/sessions/" + s.id + "/peers/" + std::to_string(peerId) + "/control?token=" +
                                      a["peer_token"].get<std::string>());
    control.read();
    std::thread stopper([&] { server.stop(); });
    beast::error_code ec;
    beast::flat_buffer buffer;
    beast::get_lowest_layer(control.ws()).expires_after(std::chrono::seconds(10));
    control.ws().read(buffer, ec);
    EXPECT_EQ(ec, websocket::error::closed);
    EXPECT_EQ(control.ws().reason().code, websocket::close_code::going_away);
    stopper.join();
  }
  Running again(dir.path());
  Client client(again.port());
  const json session = bodyOf(client.send(verb::get, "/api/v1/sessions/" + sessionId));
  ASSERT_EQ(session["peers"].size(), 1u) << "the stop dropped nobody";
  EXPECT_EQ(session["peers"][0]["id"], peerId);
}

}  // namespace
}  // namespace membrane::api::test
