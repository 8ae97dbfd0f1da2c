// peer/control against a real coordinator (api::Coordinator + http::Server) on 127.0.0.1, port
// 0, with a scratch data directory: the REST calls a peer makes, each failure as one
// CoordinatorError with its status, code, field and message, and the control WebSocket: hello,
// re-plans, a routed poke, heartbeats, and reconnecting by itself after the coordinator is
// restarted on the same port and data directory.
#include "membrane/control/control_channel.hpp"
#include "membrane/control/coordinator_client.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <functional>
#include <optional>
#include <thread>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read_until.hpp>
#include <boost/asio/streambuf.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>

#include "coordinator_test_support.hpp"
#include "membrane/geometry/sphere.hpp"
#include "membrane/http/server.hpp"
#include "membrane/protocol/mgrid.hpp"
#include "membrane/protocol/tiles.hpp"

namespace membrane::control {
namespace {

namespace asio = boost::asio;
using api::test::ScratchDir;
using nlohmann::json;
using tcp = asio::ip::tcp;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

constexpr int kGeometryLevel = 3;
constexpr int kPhysicsLevel = 5;  // planning depth 2: 32 tiles of 8 x 8 cells

/// A coordinator serving from a thread of its own; port 0 picks a free one, a given port is
/// taken again (the restart).
class Running {
 public:
  Running(const std::filesystem::path& data, std::uint16_t port = 0) : coordinator_({data, std::nullopt}) {
    http::ServerOptions options;
    options.address = "127.0.0.1";
    options.port = port;
    options.handleSignals = false;
    options.stopDeadline = 2000ms;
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
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }

 private:
  api::Coordinator coordinator_;
  std::unique_ptr<http::Server> server_;
  std::uint16_t port_ = 0;
  std::thread thread_;
};

json scene(int physics = kPhysicsLevel) {
  return {{"name", "client test sphere"},
          {"geometry", {{"source", "sphere"}, {"level", kGeometryLevel}}},
          {"levels", {{"physics", physics}}}};
}

std::vector<std::byte> sphereMgrid(int level) {
  const geometry::GridField sphere = geometry::spherePositions(level);
  protocol::Mgrid grid;
  grid.level = level;
  grid.positions.assign(sphere.values().begin(), sphere.values().end());
  return protocol::encodeMgrid(grid);
}

/// A port nothing listens on: bound, then closed.
std::uint16_t closedPort() {
  asio::io_context io;
  tcp::acceptor acceptor(io, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0));
  const std::uint16_t port = acceptor.local_endpoint().port();
  acceptor.close();
  return port;
}

/// Every failure of `call` must be a CoordinatorError; returns it.
template <class Call>
CoordinatorError failureOf(Call call) {
  try {
    call();
  } catch (const CoordinatorError& error) {
    return error;
  } catch (const std::exception& other) {
    ADD_FAILURE() << "not a CoordinatorError: " << other.what();
    return CoordinatorError("wrong type", 9999);
  }
  ADD_FAILURE() << "no error";
  return CoordinatorError("no error", 9999);
}

bool startsWith(const std::string& text, const std::string& prefix) { return text.rfind(prefix, 0) == 0; }

/// Polls the channel until an event matches (what came before it stays in `seen`).
std::optional<ControlEvent> waitFor(ControlChannel& channel, std::vector<ControlEvent>& seen,
                                    const std::function<bool(const ControlEvent&)>& match,
                                    std::chrono::milliseconds limit = 10s) {
  const auto until = Clock::now() + limit;
  std::size_t checked = 0;
  for (;;) {
    for (ControlEvent& e : channel.poll()) seen.push_back(std::move(e));
    for (; checked < seen.size(); ++checked) {
      if (match(seen[checked])) return seen[checked];
    }
    if (Clock::now() > until) return std::nullopt;
    std::this_thread::sleep_for(10ms);
  }
}

bool isKind(const ControlEvent& e, ControlEvent::Kind kind) { return e.kind == kind; }
bool isSessionEvent(const ControlEvent& e, const std::string& type) {
  return e.kind == ControlEvent::Kind::SessionEvent && e.json.value("type", "") == type;
}

std::string hex64(char digit) { return std::string(64, digit); }

// ---- REST

TEST(CoordinatorClient, CreatesUploadsJoinsListsAndLeaves) {
  ScratchDir dir;
  Running server(dir.path());
  CoordinatorClient client(server.url());
  EXPECT_EQ(client.address().text(), "127.0.0.1:" + std::to_string(server.port()));

  const CreatedSession created = client.createSession(scene(), 7.5);
  const std::string id = created.session.id;
  EXPECT_EQ(id.size(), 16u);
  EXPECT_EQ(created.ownerToken.size(), 64u);
  EXPECT_EQ(created.session.name, "client test sphere");
  EXPECT_EQ(created.session.heartbeatTimeoutSeconds, 7.5);
  EXPECT_EQ(created.session.scene.levels.physics, kPhysicsLevel);
  EXPECT_EQ(created.session.scene.levels.network, kPhysicsLevel) << "defaults filled in";
  EXPECT_FALSE(created.session.hasGeometry);
  EXPECT_TRUE(created.session.peers.empty());

  const std::vector<std::byte> mgrid = sphereMgrid(kGeometryLevel);
  client.uploadGeometry(id, created.ownerToken, mgrid);
  EXPECT_TRUE(client.getSession(id).hasGeometry);
  EXPECT_EQ(client.downloadGeometry(id), mgrid);

  const JoinKit a = client.join(id, created.ownerToken, {protocol::PeerRole::Actor, "127.0.0.1:41000", PointOfInterest{kPhysicsLevel, 0}});
  const JoinKit b = client.join(id, created.ownerToken, {protocol::PeerRole::Actor, "127.0.0.1:41001", std::nullopt});
  const JoinKit v = client.join(id, created.ownerToken, {protocol::PeerRole::Viewer, "[::1]:41002", std::nullopt});

  EXPECT_EQ(a.self.role, protocol::PeerRole::Actor);
  EXPECT_EQ(a.self.endpoint.port, 41000);
  ASSERT_TRUE(a.self.pointOfInterest.has_value());
  EXPECT_EQ(*a.self.pointOfInterest, (PointOfInterest{kPhysicsLevel, 0}));
  EXPECT_EQ(v.self.role, protocol::PeerRole::Viewer);
  EXPECT_TRUE(v.self.endpoint.v6);
  EXPECT_EQ(v.self.endpoint.address, "::1");
  EXPECT_EQ(a.peerToken.size(), 64u);
  EXPECT_NE(a.peerToken, b.peerToken);
  EXPECT_EQ(a.sessionKey.size(), 64u);
  EXPECT_EQ(a.sessionKey, b.sessionKey) << "one key a session";
  EXPECT_EQ(a.sessionKey, v.sessionKey);
  EXPECT_TRUE(a.peers.empty());
  ASSERT_EQ(b.peers.size(), 1u);
  EXPECT_EQ(b.peers[0].id, a.self.id);
  EXPECT_EQ(b.peers[0].endpointText, "127.0.0.1:41000");
  EXPECT_EQ(v.peers.size(), 2u);

  // The partition: each actor's join re-plans, the viewer's does not.
  EXPECT_EQ(a.partition.actors, std::vector<PeerId>({a.self.id}));
  EXPECT_EQ(b.partition.actors, std::vector<PeerId>({a.self.id, b.self.id}));
  EXPECT_GT(b.partition.version, a.partition.version);
  EXPECT_EQ(v.partition, b.partition);
  EXPECT_EQ(b.partition.level, kPhysicsLevel);
  EXPECT_EQ(b.partition.tileDepth, protocol::planningTileDepth(kPhysicsLevel));
  EXPECT_EQ(b.partition.owners.size(), 2u * 16u);
  EXPECT_EQ(client.getPartition(id), b.partition);

  // Every peer's endpoint, for the UDP exchange.
  std::vector<PeerInfo> peers = client.listPeers(id);
  ASSERT_EQ(peers.size(), 3u);
  std::sort(peers.begin(), peers.end(), [](const PeerInfo& x, const PeerInfo& y) { return x.id < y.id; });
  EXPECT_EQ(peers[0].endpointText, "127.0.0.1:41000");
  EXPECT_EQ(peers[1].endpoint.port, 41001);
  EXPECT_EQ(peers[2].role, protocol::PeerRole::Viewer);
  EXPECT_FALSE(peers[0].connected) << "no control WebSocket yet";
  EXPECT_TRUE(peers[0].stats.is_null());

  // b leaves with its own token, the viewer is removed by the owner; a's tiles are all of them.
  client.leave(id, b.self.id, b.peerToken);
  client.leave(id, v.self.id, created.ownerToken);
  peers = client.listPeers(id);
  ASSERT_EQ(peers.size(), 1u);
  EXPECT_EQ(peers[0].id, a.self.id);
  const protocol::PartitionPlan after = client.getPartition(id);
  EXPECT_EQ(after.actors, std::vector<PeerId>({a.self.id}));
  EXPECT_TRUE(std::all_of(after.owners.begin(), after.owners.end(), [&](PeerId o) { return o == a.self.id; }));
  EXPECT_EQ(client.getSession(id).partitionVersion, after.version);
}

// A private session: the client reads it only with a token (useReadToken), the viewer token or
// the owner's; without one each read is a CoordinatorError with status 401.
TEST(CoordinatorClient, ReadsAPrivateSessionWithItsToken) {
  ScratchDir dir;
  Running server(dir.path());
  CoordinatorClient client(server.url());
  const CreatedSession created = client.createSession(scene(), std::nullopt, true);
  ASSERT_TRUE(created.viewerToken.has_value());
  EXPECT_EQ(created.viewerToken->size(), 64u);
  const std::string id = created.session.id;
  const std::vector<std::byte> mgrid = sphereMgrid(kGeometryLevel);
  client.uploadGeometry(id, created.ownerToken, mgrid);
  EXPECT_EQ(failureOf([&] { client.getSession(id); }).status(), 401);
  EXPECT_EQ(failureOf([&] { client.downloadGeometry(id); }).status(), 401);
  EXPECT_EQ(failureOf([&] { client.getPartition(id); }).status(), 401);
  for (const std::string& token : {*created.viewerToken, created.ownerToken}) {
    CoordinatorClient reader(server.url());
    reader.useReadToken(token);
    EXPECT_TRUE(reader.getSession(id).hasGeometry);
    EXPECT_EQ(reader.downloadGeometry(id), mgrid);
    EXPECT_EQ(reader.getPartition(id).level, kPhysicsLevel);
  }
  EXPECT_FALSE(client.createSession(scene()).viewerToken.has_value()) << "only a private session has one";
}

TEST(CoordinatorClient, EveryFailureIsACoordinatorErrorWithStatusCodeFieldAndALine) {
  ScratchDir dir;
  Running server(dir.path());
  CoordinatorClient client(server.url());
  const CreatedSession created = client.createSession(scene());
  const std::string id = created.session.id;
  const JoinRequest actor{protocol::PeerRole::Actor, "127.0.0.1:42000", std::nullopt};

  // A token that is not the owner's.
  CoordinatorError e = failureOf([&] { client.join(id, hex64('0'), actor); });
  EXPECT_EQ(e.status(), 403u);
  EXPECT_EQ(e.code(), "forbidden");
  EXPECT_TRUE(startsWith(e.what(), "session " + id + ": owner token rejected")) << e.what();
  const JoinKit a = client.join(id, created.ownerToken, actor);
  e = failureOf([&] { client.uploadGeometry(id, a.peerToken, sphereMgrid(kGeometryLevel)); });
  EXPECT_EQ(e.status(), 403u) << "a peer's token is not the owner's";
  EXPECT_TRUE(startsWith(e.what(), "session " + id + ": owner token rejected")) << e.what();
  e = failureOf([&] { client.join(id, "not a token\r\nX-Injected: 1", actor); });
  EXPECT_EQ(e.status(), 0u) << "never sent";
  EXPECT_NE(std::string(e.what()).find("64 lowercase hex"), std::string::npos) << e.what();

  // An unknown session, and ids that are not ids at all (percent-encoded, never a new target).
  e = failureOf([&] { client.getSession("0123abcd01234567"); });
  EXPECT_EQ(e.status(), 404u);
  EXPECT_EQ(e.code(), "not_found");
  EXPECT_TRUE(startsWith(e.what(), "session 0123abcd01234567: not found")) << e.what();
  e = failureOf([&] { client.join("0123abcd01234567", created.ownerToken, actor); });
  EXPECT_EQ(e.status(), 404u);
  for (const std::string bad : {"../../healthz", "a b", "x?y#z", "%2e%2e"}) {
    e = failureOf([&] { client.getSession(bad); });
    EXPECT_TRUE(e.status() == 404u || e.status() == 400u) << bad << ": " << e.what();
  }
  e = failureOf([&] { client.getSession(""); });
  EXPECT_EQ(e.status(), 0u) << "not the list of sessions: " << e.what();
  e = failureOf([&] { client.leave(id, 999, created.ownerToken); });
  EXPECT_EQ(e.status(), 404u);
  EXPECT_TRUE(startsWith(e.what(), "session " + id + ", peer 999: not found")) << e.what();

  // A scene the coordinator refuses: its field named, as data and first in the line.
  json bad = scene();
  bad["levels"]["physics"] = 14;
  e = failureOf([&] { client.createSession(bad); });
  EXPECT_EQ(e.status(), 400u);
  EXPECT_EQ(e.code(), "invalid_field");
  EXPECT_EQ(e.field(), "scene.levels.physics");
  EXPECT_TRUE(startsWith(e.what(), "scene.levels.physics: ")) << e.what();
  e = failureOf([&] { client.createSession(scene(), 0.01); });
  EXPECT_EQ(e.field(), "heartbeat_timeout_s") << e.what();
  // Geometry of another level than the scene's.
  e = failureOf([&] { client.uploadGeometry(id, created.ownerToken, sphereMgrid(kGeometryLevel + 1)); });
  EXPECT_EQ(e.status(), 400u);
  EXPECT_EQ(e.field(), "body");
  // A second peer on the same endpoint.
  e = failureOf([&] { client.join(id, created.ownerToken, actor); });
  EXPECT_EQ(e.status(), 409u);
  EXPECT_EQ(e.field(), "endpoint");
  e = failureOf([&] { client.join(id, created.ownerToken, {protocol::PeerRole::Actor, "localhost:1", std::nullopt}); });
  EXPECT_EQ(e.status(), 400u);
  EXPECT_EQ(e.field(), "endpoint");
  e = failureOf([&] { client.downloadGeometry(id); });
  EXPECT_EQ(e.status(), 404u) << "no geometry yet";

  // Nobody listening.
  const std::uint16_t closed = closedPort();
  CoordinatorClient nowhere("http://127.0.0.1:" + std::to_string(closed), {std::chrono::milliseconds(1000)});
  e = failureOf([&] { nowhere.getSession(id); });
  EXPECT_EQ(e.status(), 0u);
  EXPECT_TRUE(e.code().empty());
  EXPECT_EQ(std::string(e.what()), "coordinator 127.0.0.1:" + std::to_string(closed) + ": connection refused");
}

TEST(CoordinatorClient, RefusesUrlsThatAreNotHttpHostPort) {
  for (const char* bad : {"127.0.0.1:8080", "https://127.0.0.1:8080", "http://127.0.0.1", "http://127.0.0.1:0", "http://127.0.0.1:65536",
                          "http://127.0.0.1:80x", "http://127.0.0.1:8080/api", "http://user@host:1", "http://[::1:8080", "http://:8080",
                          ""}) {
    try {
      CoordinatorClient client(bad);
      ADD_FAILURE() << bad << " accepted";
    } catch (const std::invalid_argument& error) {
      EXPECT_TRUE(startsWith(error.what(), "--coordinator: ")) << error.what();
      EXPECT_NE(std::string(error.what()).find("expected http://HOST:PORT"), std::string::npos) << error.what();
    }
  }
  EXPECT_EQ(parseCoordinatorUrl("http://coordinator:8080/").text(), "coordinator:8080");
  EXPECT_EQ(parseCoordinatorUrl("http://[::1]:8080").host, "::1");
  EXPECT_EQ(parseCoordinatorUrl("http://[::1]:8080").text(), "[::1]:8080");
}

/// A server that answers every connection with `response` (or never, when empty), to check that
/// what is not the API's answer is a CoordinatorError, never a crash.
class FakeServer {
 public:
  explicit FakeServer(std::string response) : acceptor_(io_, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0)) {
    thread_ = std::thread([this, response = std::move(response)] {
      for (;;) {
        tcp::socket socket(io_);
        boost::system::error_code ec;
        acceptor_.accept(socket, ec);
        if (ec || stopping_) return;
        asio::streambuf request;
        asio::read_until(socket, request, "\r\n\r\n", ec);
        if (response.empty()) {
          held_.push_back(std::move(socket));  // never answers
          continue;
        }
        asio::write(socket, asio::buffer(response), ec);
        socket.shutdown(tcp::socket::shutdown_both, ec);
      }
    });
  }
  ~FakeServer() {
    stopping_ = true;
    boost::system::error_code ec;
    tcp::socket poke(io_);
    poke.connect(acceptor_.local_endpoint(), ec);
    thread_.join();
  }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(acceptor_.local_endpoint().port()); }

 private:
  asio::io_context io_;
  tcp::acceptor acceptor_;
  std::vector<tcp::socket> held_;
  std::atomic<bool> stopping_{false};
  std::thread thread_;
};

TEST(CoordinatorClient, AResponseThatIsNotTheApisIsACoordinatorError) {
  const auto reply = [](const std::string& status, const std::string& body) {
    return "HTTP/1.1 " + status + "\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
           "\r\nConnection: close\r\n\r\n" + body;
  };
  const std::string id = "0123abcd01234567";
  {
    FakeServer fake(reply("200 OK", "not json"));
    const CoordinatorError e = failureOf([&] { CoordinatorClient(fake.url()).getSession(id); });
    EXPECT_EQ(e.status(), 200u);
    EXPECT_NE(std::string(e.what()).find("malformed response to GET /api/v1/sessions/" + id), std::string::npos) << e.what();
  }
  {
    FakeServer fake(reply("200 OK", R"({"id": 5})"));
    const CoordinatorError e = failureOf([&] { CoordinatorClient(fake.url()).getSession(id); });
    EXPECT_NE(std::string(e.what()).find("response.id"), std::string::npos) << e.what();
  }
  {
    FakeServer fake(reply("200 OK", R"({"version": 1, "level": 5, "tile_depth": 2, "actors": [1], "owners": [1, 2],
                                       "imbalance": 0, "cut_edges": 0, "fragments": 0, "planning_ms": 0})"));
    const CoordinatorError e = failureOf([&] { CoordinatorClient(fake.url()).getPartition(id); });
    EXPECT_NE(std::string(e.what()).find("malformed response"), std::string::npos) << e.what();
  }
  {
    FakeServer fake(reply("502 Bad Gateway", "<html>proxy</html>"));
    const CoordinatorError e = failureOf([&] { CoordinatorClient(fake.url()).getSession(id); });
    EXPECT_EQ(e.status(), 502u);
    EXPECT_TRUE(e.code().empty());
  }
  {
    FakeServer fake("HTTP/1.1 200 OK\r\nContent-Length: 99999999999999999999\r\n\r\n");
    const CoordinatorError e = failureOf([&] { CoordinatorClient(fake.url()).getSession(id); });
    EXPECT_EQ(e.status(), 0u) << e.what();
  }
  {
    FakeServer silent("");
    const auto start = Clock::now();
    const CoordinatorError e = failureOf([&] { CoordinatorClient(silent.url(), {std::chrono::milliseconds(300)}).getSession(id); });
    EXPECT_LT(Clock::now() - start, 3s);
    EXPECT_EQ(e.status(), 0u);
    EXPECT_NE(std::string(e.what()).find("no response within 0.3 s"), std::string::npos) << e.what();
  }
}

// ---- the control WebSocket

/// The first face at `level` whose first node a's tiles own (a poke there is routed to a).
protocol::FaceId faceOwnedBy(PeerId actor, const protocol::PartitionPlan& plan, int level) {
  const protocol::TetraGrid grid(level);
  const protocol::TileTree tree(grid);
  const std::vector<protocol::TileId> tiles = tree.tilesAtDepth(plan.tileDepth);
  for (protocol::FaceId f = 0; f < grid.triangleCount(); f += 2) {
    const protocol::TileId tile = tree.ownerAt(plan.tileDepth, grid.distinctId(grid.faceNodes(f)[0]));
    const auto at = std::find(tiles.begin(), tiles.end(), tile);
    if (plan.owners.at(std::size_t(at - tiles.begin())) == actor) return f;
  }
  ADD_FAILURE() << "actor " << actor << " owns nothing";
  return 0;
}

TEST(ControlChannel, HelloReplanRoutedPokeAndHeartbeats) {
  ScratchDir dir;
  Running server(dir.path());
  CoordinatorClient client(server.url());
  const CreatedSession created = client.createSession(scene(), 10);
  const std::string id = created.session.id;
  const JoinKit a = client.join(id, created.ownerToken, {protocol::PeerRole::Actor, "127.0.0.1:43000", std::nullopt});

  std::vector<ControlEvent> seen;
  std::optional<ControlChannel> channel;
  channel.emplace(server.url(), id, a.self.id, a.peerToken);
  const auto hello = waitFor(*channel, seen, [](const ControlEvent& e) { return isKind(e, ControlEvent::Kind::Hello); });
  ASSERT_TRUE(hello.has_value());
  EXPECT_EQ(hello->peerId, a.self.id);
  ASSERT_TRUE(hello->partition.has_value());
  EXPECT_EQ(*hello->partition, a.partition);
  EXPECT_TRUE(channel->connected());
  EXPECT_EQ(channel->reconnects(), 0u);

  // Heartbeats with stats reach the coordinator.
  EXPECT_TRUE(channel->sendHeartbeat({{"fps", 59.5}, {"step_ms", 1.25}}));
  EXPECT_TRUE(channel->sendHeartbeat());
  EXPECT_TRUE(channel->sendHeartbeat({{"fps", 60}}));
  bool heard = false;
  for (const auto until = Clock::now() + 5s; !heard && Clock::now() < until; std::this_thread::sleep_for(20ms)) {
    const std::vector<PeerInfo> peers = client.listPeers(id);
    heard = peers.size() == 1 && peers[0].connected && peers[0].stats.is_object() && peers[0].stats.value("fps", 0.0) == 60.0;
  }
  EXPECT_TRUE(heard) << "the last heartbeat's stats on the coordinator";

  // A second actor: a re-plan, and the session's event.
  const JoinKit b = client.join(id, created.ownerToken, {protocol::PeerRole::Actor, "127.0.0.1:43001", std::nullopt});
  const auto replan = waitFor(*channel, seen, [](const ControlEvent& e) { return isKind(e, ControlEvent::Kind::Partition); });
  ASSERT_TRUE(replan.has_value());
  ASSERT_TRUE(replan->partition.has_value());
  EXPECT_EQ(*replan->partition, b.partition);
  EXPECT_EQ(replan->partition->actors, std::vector<PeerId>({a.self.id, b.self.id}));
  const auto joined = waitFor(*channel, seen, [](const ControlEvent& e) { return isSessionEvent(e, "peer_joined"); });
  ASSERT_TRUE(joined.has_value());
  EXPECT_EQ(joined->json["peer"]["id"], b.self.id);

  // A poke aimed at one of a's tiles is routed to a, once, as a protocol::Poke.
  protocol::Poke poke;
  poke.level = kPhysicsLevel;
  poke.face = faceOwnedBy(a.self.id, b.partition, kPhysicsLevel);
  poke.barycentric = {1, 0, 0};
  poke.forceNewtons = -2.5;
  poke.radius = 0.05;
  poke.durationSeconds = 0.25;
  const PokeRouted routed = client.postPoke(id, created.ownerToken, poke);
  EXPECT_EQ(routed.routedTo, a.self.id);
  EXPECT_TRUE(routed.delivered);
  const auto logged = waitFor(*channel, seen, [](const ControlEvent& e) { return isSessionEvent(e, "poke"); });
  ASSERT_TRUE(logged.has_value()) << "the session's log entry";
  EXPECT_EQ(logged->json["routed_to"], a.self.id);
  const auto pokes = std::count_if(seen.begin(), seen.end(), [](const ControlEvent& e) { return isKind(e, ControlEvent::Kind::Poke); });
  EXPECT_EQ(pokes, 1) << "the log entry is not a second poke to apply";
  const auto got = std::find_if(seen.begin(), seen.end(), [](const ControlEvent& e) { return isKind(e, ControlEvent::Kind::Poke); });
  ASSERT_NE(got, seen.end());
  ASSERT_TRUE(got->poke.has_value());
  EXPECT_EQ(*got->poke, poke);
  // A peer may poke with its own token too.
  EXPECT_EQ(client.postPoke(id, b.peerToken, poke).routedTo, a.self.id);

  // A heartbeat the coordinator does not accept is answered with an error; the channel stays.
  EXPECT_TRUE(channel->sendHeartbeat({{"fps", "fast"}}));
  const auto complaint = waitFor(*channel, seen, [](const ControlEvent& e) { return isKind(e, ControlEvent::Kind::Error); });
  ASSERT_TRUE(complaint.has_value());
  EXPECT_NE(complaint->message.find("refused a message"), std::string::npos) << complaint->message;
  EXPECT_TRUE(channel->connected());
  EXPECT_THROW(channel->sendHeartbeat(json::array({1, 2})), std::invalid_argument);

  // Destroying the channel closes the socket at once (bounded), and the coordinator drops a.
  const auto start = Clock::now();
  channel.reset();
  EXPECT_LT(Clock::now() - start, 3s);
  bool dropped = false;
  for (const auto until = Clock::now() + 5s; !dropped && Clock::now() < until; std::this_thread::sleep_for(20ms)) {
    const std::vector<PeerInfo> peers = client.listPeers(id);
    dropped = std::none_of(peers.begin(), peers.end(), [&](const PeerInfo& p) { return p.id == a.self.id; });
  }
  EXPECT_TRUE(dropped);
}

TEST(ControlChannel, ARefusedUpgradeIsReportedOnceAndRetried) {
  ScratchDir dir;
  Running server(dir.path());
  CoordinatorClient client(server.url());
  const CreatedSession created = client.createSession(scene(), 10);
  const JoinKit a = client.join(created.session.id, created.ownerToken, {protocol::PeerRole::Actor, "127.0.0.1:44000", std::nullopt});

  ControlChannelOptions fast;
  fast.initialBackoff = 20ms;
  fast.maxBackoff = 40ms;
  ControlChannel channel(server.url(), created.session.id, a.self.id, hex64('e'), fast);  // not a's token
  std::vector<ControlEvent> seen;
  const auto refused = waitFor(channel, seen, [](const ControlEvent& e) { return isKind(e, ControlEvent::Kind::Error); });
  ASSERT_TRUE(refused.has_value());
  EXPECT_EQ(refused->status, 403u);
  EXPECT_NE(refused->message.find("refused the control connection"), std::string::npos) << refused->message;
  std::this_thread::sleep_for(300ms);
  for (ControlEvent& e : channel.poll()) seen.push_back(std::move(e));
  EXPECT_EQ(std::count_if(seen.begin(), seen.end(), [](const ControlEvent& e) { return isKind(e, ControlEvent::Kind::Error); }), 1)
      << "the same refusal is not repeated";
  EXPECT_FALSE(channel.connected());
  EXPECT_FALSE(channel.sendHeartbeat()) << "dropped while not connected";
  EXPECT_NE(channel.lastError().find("HTTP 403"), std::string::npos) << channel.lastError();
  EXPECT_THROW(ControlChannel("http://127.0.0.1:1", created.session.id, a.self.id, "short"), std::invalid_argument);
}

/// A WebSocket server that sends hostile messages, then a valid hello, then waits for the close.
class HostileControlServer {
 public:
  explicit HostileControlServer(std::vector<std::string> messages)
      : acceptor_(io_, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0)) {
    thread_ = std::thread([this, messages = std::move(messages)] {
      boost::system::error_code ec;
      tcp::socket socket(io_);
      acceptor_.accept(socket, ec);
      if (ec) return;
      boost::beast::websocket::stream<tcp::socket> ws(std::move(socket));
      ws.accept(ec);
      for (const std::string& m : messages) {
        ws.text(m.empty() || m[0] != '\x01');
        ws.write(asio::buffer(m), ec);
      }
      boost::beast::flat_buffer buffer;
      while (!ec) ws.read(buffer, ec);  // until the channel closes
    });
  }
  ~HostileControlServer() { thread_.join(); }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(acceptor_.local_endpoint().port()); }

 private:
  asio::io_context io_;
  tcp::acceptor acceptor_;
  std::thread thread_;
};

TEST(ControlChannel, AMessageItCannotParseIsAnErrorEventNeverACrash) {
  const std::string plan = R"({"version": 1, "level": 5, "tile_depth": 2, "actors": [1], "owners": [)" + [] {
    std::string owners;
    for (int i = 0; i < 32; ++i) owners += (i ? ", " : "") + std::string("1");
    return owners;
  }() + R"(], "imbalance": 0, "cut_edges": 0, "fragments": 0, "planning_ms": 0.1})";
  const std::vector<std::string> hostile = {
      "not json",
      "[1, 2, 3]",
      R"({"type": 7})",
      R"({"type": "hello", "peer_id": "one", "partition": )" + plan + "}",
      R"({"type": "hello", "peer_id": 2, "partition": )" + plan + "}",
      R"({"type": "partition", "partition": {"version": 2, "level": 5, "tile_depth": 2, "actors": [1], "owners": [9]}})",
      R"({"type": "poke", "poke": {"level": 5, "face": 99999999, "barycentric": [1, 0, 0], "force_n": 1, "duration_s": 1}})",
      R"({"type": "poke", "poke": {"level": 5, "face": 3, "barycentric": [0.5, 0.5, 0.5], "force_n": 1, "duration_s": 1}})",
      R"({"type": "dropped", "count": -4})",
      R"({"type": "error"})",
      std::string("\x01\xff\xfe binary"),
      R"({"type": "hello", "peer_id": 1, "partition": )" + plan + "}",
  };
  HostileControlServer server(hostile);
  ControlChannel channel(server.url(), "0123abcd01234567", 1, hex64('a'));
  std::vector<ControlEvent> seen;
  const auto hello = waitFor(channel, seen, [](const ControlEvent& e) { return isKind(e, ControlEvent::Kind::Hello); });
  ASSERT_TRUE(hello.has_value()) << "the valid hello after the hostile ones";
  EXPECT_EQ(hello->partition->owners.size(), 32u);
  ASSERT_EQ(seen.size(), hostile.size());
  for (std::size_t i = 0; i + 1 < seen.size(); ++i) {
    EXPECT_EQ(seen[i].kind, ControlEvent::Kind::Error) << hostile[i];
    EXPECT_FALSE(seen[i].message.empty());
    EXPECT_EQ(seen[i].message.find('\n'), std::string::npos) << "one line";
  }
  EXPECT_TRUE(channel.connected());
}

TEST(ControlChannel, ReconnectsByItselfWhenTheCoordinatorRestartsOnTheSamePort) {
  ScratchDir dir;
  std::optional<Running> server;
  server.emplace(dir.path());
  const std::uint16_t port = server->port();
  const std::string url = server->url();
  CoordinatorClient client(url);
  const CreatedSession created = client.createSession(scene(), 30);  // a restored peer has this long to come back
  const std::string id = created.session.id;
  const JoinKit a = client.join(id, created.ownerToken, {protocol::PeerRole::Actor, "127.0.0.1:45000", std::nullopt});

  ControlChannel channel(url, id, a.self.id, a.peerToken);
  std::vector<ControlEvent> seen;
  ASSERT_TRUE(waitFor(channel, seen, [](const ControlEvent& e) { return isKind(e, ControlEvent::Kind::Hello); }).has_value());

  // The coordinator goes away (graceful stop: "going away"); the channel notices and retries.
  server.reset();
  const auto gone = waitFor(channel, seen, [](const ControlEvent& e) { return isKind(e, ControlEvent::Kind::Disconnected); });
  ASSERT_TRUE(gone.has_value());
  EXPECT_FALSE(channel.connected());
  EXPECT_FALSE(channel.sendHeartbeat({{"fps", 1}})) << "nothing queued to be sent late";
  std::this_thread::sleep_for(700ms);  // a few refused attempts while nobody listens
  EXPECT_FALSE(channel.connected());
  EXPECT_FALSE(channel.lastError().empty());

  // A new coordinator on the same port and data directory: hello again, by itself.
  server.emplace(dir.path(), port);
  seen.clear();
  const auto again = waitFor(channel, seen, [](const ControlEvent& e) { return isKind(e, ControlEvent::Kind::Hello); }, 10s);
  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(again->peerId, a.self.id);
  ASSERT_TRUE(again->partition.has_value());
  EXPECT_EQ(again->partition->actors, std::vector<PeerId>({a.self.id}));
  EXPECT_TRUE(channel.connected());
  EXPECT_EQ(channel.reconnects(), 1u);
  EXPECT_TRUE(channel.sendHeartbeat({{"fps", 30}}));
  bool back = false;
  for (const auto until = Clock::now() + 5s; !back && Clock::now() < until; std::this_thread::sleep_for(20ms)) {
    const std::vector<PeerInfo> peers = client.listPeers(id);
    back = peers.size() == 1 && peers[0].connected && peers[0].stats.is_object() && peers[0].stats.value("fps", 0.0) == 30.0;
  }
  EXPECT_TRUE(back) << "the restarted coordinator hears the same peer";
}

}  // namespace
}  // namespace membrane::control
