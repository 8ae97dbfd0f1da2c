// The coordinator without sockets: every route through Coordinator::handle, tokens, errors that
// name the field, heartbeat timeouts, WebSocket sinks, and a restart on the same data directory.
#include "membrane/api/coordinator.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <tuple>
#include <set>
#include <thread>

#include "coordinator_test_support.hpp"
#include "membrane/api/request_target.hpp"
#include "membrane/planner/partition_planner.hpp"
#include "membrane/protocol/mgrid.hpp"
#include "membrane/protocol/partition.hpp"
#include "membrane/protocol/tetra_grid.hpp"

namespace membrane::api::test {
namespace {

using bhttp::verb;

struct Created {
  std::string id;
  std::string owner;
};

Created createSession(Coordinator& c, double heartbeat = 2, int level = 6) {
  const Response r = c.handle(makeRequest(verb::post, "/api/v1/sessions", sessionBody(heartbeat, level)));
  EXPECT_EQ(r.result_int(), 201) << r.body();
  const json body = bodyOf(r);
  EXPECT_EQ(r[bhttp::field::location], "/api/v1/sessions/" + body["session"]["id"].get<std::string>());
  return {body["session"]["id"], body["owner_token"]};
}

struct Joined {
  protocol::PeerId id = 0;
  std::string token;
  json body;
};

Joined join(Coordinator& c, const Created& s, const std::string& role, int port, std::optional<int> face = std::nullopt) {
  json body = {{"role", role}, {"endpoint", "127.0.0.1:" + std::to_string(port)}};
  if (face) body["point_of_interest"] = {{"level", 6}, {"face", *face}};
  const Response r = c.handle(makeRequest(verb::post, "/api/v1/sessions/" + s.id + "/peers", body.dump(), s.owner));
  EXPECT_EQ(r.result_int(), 201) << r.body();
  const json out = bodyOf(r);
  return {out["peer"]["id"].get<protocol::PeerId>(), out["peer_token"], out};
}

json errorOf(const Response& r) { return bodyOf(r).at("error"); }

/// A valid .mgrid file of a level: each node's position made from its distinct id, so that
/// seam duplicates agree as the decoder demands.
std::string mgridBytes(int level) {
  const protocol::TetraGrid tetra(level);
  protocol::Mgrid grid;
  grid.level = level;
  grid.positions.resize(3 * tetra.gridNodeCount());
  for (std::size_t i = 0; i < tetra.gridNodeCount(); ++i) {
    const auto id = tetra.distinctId(tetra.node(i));
    for (int k = 0; k < 3; ++k) grid.positions[3 * i + std::size_t(k)] = double(id) * 0.01 + k;
  }
  const auto bytes = protocol::encodeMgrid(grid);
  return std::string(reinterpret_cast<const char*>(bytes.data()), bytes.size());
}

TEST(RequestTarget, SplitsAndRefusesWhatNoRouteMeans) {
  const auto t = parseTarget("/api/v1/sessions/ab%20c?after=3&x=a+b");
  ASSERT_TRUE(t);
  EXPECT_EQ(t->segments, (std::vector<std::string>{"api", "v1", "sessions", "ab c"}));
  EXPECT_EQ(t->query.at("after"), "3");
  EXPECT_EQ(t->query.at("x"), "a b");
  EXPECT_TRUE(parseTarget("/")->segments.empty());
  for (const char* bad : {"", "relative", "/a/../b", "/a/./b", "/a//b", "/%zz", "/%4", "/a%00b", "/..", "/?k=%"}) {
    EXPECT_FALSE(parseTarget(bad)) << bad;
  }
}

TEST(Coordinator, CreatesListsGetsAndDeletesSessions) {
  ScratchDir dir;
  Coordinator c({dir.path(), std::nullopt});
  const Created s = createSession(c);
  EXPECT_EQ(s.owner.size(), 64u);
  const json list = bodyOf(c.handle(makeRequest(verb::get, "/api/v1/sessions")));
  ASSERT_EQ(list["sessions"].size(), 1u);
  EXPECT_EQ(list["sessions"][0]["id"], s.id);
  EXPECT_EQ(list["sessions"][0]["name"], "test sphere");

  const json got = bodyOf(c.handle(makeRequest(verb::get, "/api/v1/sessions/" + s.id)));
  EXPECT_EQ(got["heartbeat_timeout_s"], 2.0);
  EXPECT_EQ(got["scene"]["levels"]["physics"], 6);
  EXPECT_EQ(got["scene"]["material"]["tension"], 1.0) << "defaults filled in";
  EXPECT_FALSE(got["has_geometry"]);

  EXPECT_EQ(c.handle(makeRequest(verb::delete_, "/api/v1/sessions/" + s.id)).result_int(), 401);
  EXPECT_EQ(c.handle(makeRequest(verb::delete_, "/api/v1/sessions/" + s.id, {}, std::string(64, 'a'))).result_int(), 403);
  EXPECT_EQ(c.handle(makeRequest(verb::delete_, "/api/v1/sessions/" + s.id, {}, s.owner)).result_int(), 204);
  EXPECT_EQ(c.handle(makeRequest(verb::get, "/api/v1/sessions/" + s.id)).result_int(), 404);
  EXPECT_EQ(c.handle(makeRequest(verb::delete_, "/api/v1/sessions/" + s.id, {}, s.owner)).result_int(), 404);
}

TEST(Coordinator, BadRequestsNameTheField) {
  ScratchDir dir;
  Coordinator c({dir.path(), std::nullopt});
  const auto post = [&](const std::string& body) { return c.handle(makeRequest(verb::post, "/api/v1/sessions", body)); };

  Response r = post("{not json");
  EXPECT_EQ(r.result_int(), 400);
  EXPECT_EQ(errorOf(r)["code"], "invalid_json");

  json scene = json::parse(sessionBody());
  scene["scene"]["material"] = {{"tension", -1}};
  r = post(scene.dump());
  EXPECT_EQ(r.result_int(), 400);
  EXPECT_EQ(errorOf(r)["field"], "scene.material.tension") << r.body();

  r = post(json{{"scene", json::parse(sessionBody())["scene"]}, {"colour", "red"}}.dump());
  EXPECT_EQ(r.result_int(), 400);
  EXPECT_EQ(errorOf(r)["field"], "colour") << r.body();

  r = post(json{{"scene", json::parse(sessionBody())["scene"]}, {"heartbeat_timeout_s", 0.01}}.dump());
  EXPECT_EQ(errorOf(r)["field"], "heartbeat_timeout_s") << r.body();

  r = post(json{{"heartbeat_timeout_s", 1}}.dump());
  EXPECT_EQ(errorOf(r)["field"], "scene") << r.body();

  r = post("[1, 2]");
  EXPECT_EQ(r.result_int(), 400);

  r = c.handle(makeRequest(verb::post, "/api/v1/sessions", sessionBody(), {}, "text/plain"));
  EXPECT_EQ(r.result_int(), 415);

  r = c.handle(makeRequest(verb::patch, "/api/v1/sessions"));
  EXPECT_EQ(r.result_int(), 405);
  EXPECT_EQ(r[bhttp::field::allow], "GET, POST");

  for (const char* target : {"/api/v2/sessions", "/api/v1/nothing", "/api/v1/sessions/0123456789abcdef", "/nothing",
                             "/api/v1/sessions/../../etc/passwd"}) {
    const Response miss = c.handle(makeRequest(verb::get, target));
    EXPECT_TRUE(miss.result_int() == 404 || miss.result_int() == 400) << target << " " << miss.result_int();
    EXPECT_TRUE(bodyOf(miss).contains("error")) << target;
  }
}

TEST(Coordinator, PeersJoinWithOwnerTokenAndGetTheirKit) {
  ScratchDir dir;
  Coordinator c({dir.path(), std::nullopt});
  const Created s = createSession(c);
  const std::string peers = "/api/v1/sessions/" + s.id + "/peers";
  const std::string body = json{{"role", "actor"}, {"endpoint", "127.0.0.1:40000"}}.dump();
  EXPECT_EQ(c.handle(makeRequest(verb::post, peers, body)).result_int(), 401);

  const Joined a = join(c, s, "actor", 40000, 100);
  EXPECT_EQ(a.body["session_key"].get<std::string>().size(), 64u);
  EXPECT_TRUE(a.body["peers"].empty());
  EXPECT_EQ(a.body["partition"]["actors"], json::array({a.id}));

  const Joined b = join(c, s, "actor", 40001);
  ASSERT_EQ(b.body["peers"].size(), 1u);
  EXPECT_EQ(b.body["peers"][0]["id"], a.id);
  EXPECT_EQ(b.body["session_key"], a.body["session_key"]);
  const auto plan = protocol::partitionPlanFromJson(b.body["partition"]);
  EXPECT_EQ(plan.actors.size(), 2u);
  EXPECT_EQ(plan.owners.size(), 2u * 64u);  // level 6: depth 3
  EXPECT_LE(plan.figures.imbalance, 0.05);

  const Joined v = join(c, s, "viewer", 40002);
  EXPECT_EQ(protocol::partitionPlanFromJson(v.body["partition"]).actors.size(), 2u) << "viewers own no tiles";

  // A peer token is not the owner's: it cannot add peers.
  EXPECT_EQ(c.handle(makeRequest(verb::post, peers, json{{"role", "viewer"}, {"endpoint", "127.0.0.1:1"}}.dump(), a.token))
                .result_int(),
            403);
  // Bad fields, each named.
  const auto fieldOf = [&](const json& j) { return errorOf(c.handle(makeRequest(verb::post, peers, j.dump(), s.owner)))["field"]; };
  EXPECT_EQ(fieldOf({{"role", "pilot"}, {"endpoint", "127.0.0.1:1"}}), "role");
  EXPECT_EQ(fieldOf({{"role", "actor"}, {"endpoint", "localhost:1"}}), "endpoint");
  EXPECT_EQ(fieldOf({{"role", "actor"}, {"endpoint", "127.0.0.1:70000"}}), "endpoint");
  EXPECT_EQ(fieldOf({{"role", "actor"}, {"endpoint", "::1:5"}}), "endpoint");
  EXPECT_EQ(fieldOf({{"role", "viewer"}, {"endpoint", "127.0.0.1:9"}, {"point_of_interest", {{"level", 6}, {"face", 1}}}}),
            "point_of_interest");
  EXPECT_EQ(fieldOf({{"role", "actor"}, {"endpoint", "127.0.0.1:9"}, {"point_of_interest", {{"level", 6}, {"face", 16384}}}}),
            "point_of_interest.face");
  EXPECT_EQ(fieldOf({{"endpoint", "127.0.0.1:9"}}), "role");
  // The same endpoint twice is a conflict.
  EXPECT_EQ(c.handle(makeRequest(verb::post, peers, body, s.owner)).result_int(), 409);
  // IPv6 endpoints are fine.
  EXPECT_EQ(c.handle(makeRequest(verb::post, peers, json{{"role", "viewer"}, {"endpoint", "[::1]:5000"}}.dump(), s.owner))
                .result_int(),
            201);
}

TEST(Coordinator, LeaveHeartbeatAndTokensOfOtherPeers) {
  ScratchDir dir;
  Coordinator c({dir.path(), std::nullopt});
  const Created s = createSession(c);
  const Joined a = join(c, s, "actor", 40000);
  const Joined b = join(c, s, "actor", 40001);
  const std::string base = "/api/v1/sessions/" + s.id + "/peers/";
  const std::string stats = json{{"stats", {{"steps_per_s", 900.5}, {"tiles", 12}}}}.dump();

  Response r = c.handle(makeRequest(verb::post, base + std::to_string(a.id) + "/heartbeat", stats, a.token));
  EXPECT_EQ(r.result_int(), 200) << r.body();
  EXPECT_EQ(bodyOf(r)["partition_version"], bodyOf(c.handle(makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/partition")))["version"]);
  EXPECT_EQ(c.handle(makeRequest(verb::post, base + std::to_string(a.id) + "/heartbeat", stats, b.token)).result_int(), 403);
  EXPECT_EQ(c.handle(makeRequest(verb::post, base + std::to_string(a.id) + "/heartbeat", stats, s.owner)).result_int(), 403);
  EXPECT_EQ(c.handle(makeRequest(verb::post, base + std::to_string(a.id) + "/heartbeat", "", a.token)).result_int(), 200)
      << "a heartbeat without a body";
  r = c.handle(makeRequest(verb::post, base + std::to_string(a.id) + "/heartbeat", json{{"stats", {{"x", "fast"}}}}.dump(), a.token));
  EXPECT_EQ(errorOf(r)["field"], "stats.x") << r.body();

  const json session = bodyOf(c.handle(makeRequest(verb::get, "/api/v1/sessions/" + s.id)));
  EXPECT_EQ(session["peers"][0]["stats"]["steps_per_s"], 900.5);

  EXPECT_EQ(c.handle(makeRequest(verb::delete_, base + std::to_string(a.id), {}, b.token)).result_int(), 403);
  EXPECT_EQ(c.handle(makeRequest(verb::delete_, base + std::to_string(a.id), {}, a.token)).result_int(), 204);
  EXPECT_EQ(c.handle(makeRequest(verb::delete_, base + std::to_string(a.id), {}, a.token)).result_int(), 404);
  EXPECT_EQ(c.handle(makeRequest(verb::delete_, base + "x7", {}, s.owner)).result_int(), 404);
  const json plan = bodyOf(c.handle(makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/partition")));
  EXPECT_EQ(plan["actors"], json::array({b.id})) << "the leaver's tiles went to the other actor";
}

TEST(Coordinator, PartitionRequestsMoveThePointOfInterest) {
  ScratchDir dir;
  Coordinator c({dir.path(), std::nullopt});
  const Created s = createSession(c);
  const Joined a = join(c, s, "actor", 40000, 10);
  const Joined b = join(c, s, "actor", 40001, 9000);
  const Joined v = join(c, s, "viewer", 40002);
  const std::string route = "/api/v1/sessions/" + s.id + "/partition";
  const auto ask = [&](protocol::PeerId peer, int face, const std::string& token) {
    return c.handle(makeRequest(verb::post, route,
                                json{{"peer_id", peer}, {"point_of_interest", {{"level", 6}, {"face", face}}}}.dump(), token));
  };
  const std::uint64_t before = bodyOf(c.handle(makeRequest(verb::get, route)))["version"];
  Response r = ask(a.id, 12000, a.token);
  ASSERT_EQ(r.result_int(), 200) << r.body();
  const auto plan = protocol::partitionPlanFromJson(bodyOf(r));
  EXPECT_EQ(plan.version, before + 1);

  // The tile of the new point is a's.
  EXPECT_EQ(plan.owners.at(planner::PartitionPlanner(6).tileOf({6, 12000})), a.id);

  EXPECT_EQ(ask(a.id, 5, b.token).result_int(), 403);
  EXPECT_EQ(ask(v.id, 5, v.token).result_int(), 409);
  EXPECT_EQ(ask(77, 5, s.owner).result_int(), 404);
  EXPECT_EQ(ask(b.id, 5, s.owner).result_int(), 200) << "the owner may move anyone's point";
}

TEST(Coordinator, PokesGoToTheActorThatOwnsThePokedNode) {
  ScratchDir dir;
  Coordinator c({dir.path(), std::nullopt});
  const Created s = createSession(c);
  const std::string pokes = "/api/v1/sessions/" + s.id + "/pokes";
  const json poke = {{"level", 6}, {"face", 10}, {"barycentric", {0.2, 0.3, 0.5}}, {"force_n", 1}, {"duration_s", 0.1}};
  EXPECT_EQ(c.handle(makeRequest(verb::post, pokes, poke.dump(), s.owner)).result_int(), 409) << "no actor yet";

  const Joined a = join(c, s, "actor", 40000, 10);
  const Joined b = join(c, s, "actor", 40001, 9000);
  auto sinkA = std::make_shared<RecordingSink>();
  auto sinkB = std::make_shared<RecordingSink>();
  ASSERT_TRUE(c.attach({WebSocketRoute::Kind::Control, s.id, a.id}, sinkA));
  ASSERT_TRUE(c.attach({WebSocketRoute::Kind::Control, s.id, b.id}, sinkB));

  // At each actor's point of interest, the poke goes to that actor (its tile is its own).
  for (const auto& [face, expected, sink] : {std::tuple{10, a.id, sinkA}, std::tuple{9000, b.id, sinkB}}) {
    json p = poke;
    p["face"] = face;
    const Response r = c.handle(makeRequest(verb::post, pokes, p.dump(), b.token));
    ASSERT_EQ(r.result_int(), 202) << r.body();
    EXPECT_EQ(bodyOf(r)["routed_to"], expected);
    EXPECT_TRUE(bodyOf(r)["delivered"]);
    const auto received = sink->ofType("poke");
    ASSERT_FALSE(received.empty());
    EXPECT_EQ(received.back()["poke"]["face"], face);
  }
  json bad = poke;
  bad["barycentric"] = {0.5, 0.5, 0.5};
  Response r = c.handle(makeRequest(verb::post, pokes, bad.dump(), s.owner));
  EXPECT_EQ(errorOf(r)["field"], "barycentric") << r.body();
  bad = poke;
  bad["face"] = -1;
  EXPECT_EQ(errorOf(c.handle(makeRequest(verb::post, pokes, bad.dump(), s.owner)))["field"], "face");
  EXPECT_EQ(c.handle(makeRequest(verb::post, pokes, poke.dump())).result_int(), 401);
}

TEST(Coordinator, GeometryRoundTripsAndIsChecked) {
  ScratchDir dir;
  Coordinator c({dir.path(), std::nullopt});
  const Created s = createSession(c, 2, 3);
  const std::string route = "/api/v1/sessions/" + s.id + "/geometry";
  EXPECT_EQ(c.handle(makeRequest(verb::get, route)).result_int(), 404);

  const std::string body = mgridBytes(3);
  EXPECT_EQ(c.handle(makeRequest(verb::put, route, body, s.owner, "application/json")).result_int(), 415);
  EXPECT_EQ(c.handle(makeRequest(verb::put, route, body, {}, "application/octet-stream")).result_int(), 401);
  std::string corrupt = body;
  corrupt[100] ^= 1;
  Response r = c.handle(makeRequest(verb::put, route, corrupt, s.owner, "application/octet-stream"));
  EXPECT_EQ(r.result_int(), 400);
  EXPECT_EQ(errorOf(r)["field"], "body");
  EXPECT_EQ(c.handle(makeRequest(verb::put, route, body, s.owner, "application/octet-stream")).result_int(), 204);
  r = c.handle(makeRequest(verb::get, route));
  EXPECT_EQ(r.result_int(), 200);
  EXPECT_EQ(r.body(), body);
  EXPECT_TRUE(bodyOf(c.handle(makeRequest(verb::get, "/api/v1/sessions/" + s.id)))["has_geometry"]);

  // A file of another level than the scene's geometry.level.
  const Created other = createSession(c, 2, 4);
  r = c.handle(makeRequest(verb::put, "/api/v1/sessions/" + other.id + "/geometry", body, other.owner, "application/octet-stream"));
  EXPECT_EQ(r.result_int(), 400);
  EXPECT_NE(errorOf(r)["message"].get<std::string>().find("level 3"), std::string::npos) << r.body();
}

TEST(Coordinator, SilentPeersTimeOutAndTheirTilesAreReassigned) {
  ScratchDir dir;
  Coordinator c({dir.path(), std::nullopt});
  const Created s = createSession(c, 0.5);
  const Joined a = join(c, s, "actor", 40000);
  const Joined b = join(c, s, "actor", 40001);
  auto events = std::make_shared<RecordingSink>();
  ASSERT_TRUE(c.attach({WebSocketRoute::Kind::Events, s.id}, events));
  EXPECT_EQ(events->messages().front()["type"], "hello");

  const auto start = Clock::now();
  EXPECT_EQ(c.expireSilentPeers(start + std::chrono::milliseconds(100)), 0u);
  // b keeps talking; a does not.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  c.handle(makeRequest(verb::post, "/api/v1/sessions/" + s.id + "/peers/" + std::to_string(b.id) + "/heartbeat", "", b.token));
  const auto heardB = Clock::now();
  EXPECT_EQ(c.expireSilentPeers(heardB + std::chrono::milliseconds(400)), 1u) << "a: silent 600 ms, b: 400 ms";
  const auto timedOut = events->ofType("peer_timed_out");
  ASSERT_EQ(timedOut.size(), 1u);
  EXPECT_EQ(timedOut[0]["peer_id"], a.id);
  const auto changed = events->ofType("partition_changed");
  ASSERT_FALSE(changed.empty());
  EXPECT_EQ(changed.back()["partition"]["actors"], json::array({b.id}));
  EXPECT_FALSE(changed.back()["partition"].contains("owners")) << "the event carries the summary";
  // And it is in the log.
  const json log = bodyOf(c.handle(makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/events?after=0&limit=100")));
  std::set<std::string> types;
  for (const json& e : log["events"]) types.insert(e["type"]);
  EXPECT_TRUE(types.count("peer_timed_out") && types.count("peer_joined") && types.count("partition_changed"));
  for (std::size_t i = 1; i < log["events"].size(); ++i) {
    EXPECT_LT(log["events"][i - 1]["seq"].get<std::uint64_t>(), log["events"][i]["seq"].get<std::uint64_t>());
  }
  EXPECT_EQ(c.handle(makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/events?limit=0")).result_int(), 400);
}

TEST(Coordinator, ClosingTheControlConnectionDropsThePeerAtOnce) {
  ScratchDir dir;
  Coordinator c({dir.path(), std::nullopt});
  const Created s = createSession(c);
  const Joined a = join(c, s, "actor", 40000);
  const Joined b = join(c, s, "actor", 40001);
  auto control = std::make_shared<RecordingSink>();
  auto events = std::make_shared<RecordingSink>();
  ASSERT_TRUE(c.attach({WebSocketRoute::Kind::Control, s.id, a.id}, control));
  ASSERT_TRUE(c.attach({WebSocketRoute::Kind::Events, s.id}, events));
  const json hello = control->messages().front();
  EXPECT_EQ(hello["type"], "hello");
  EXPECT_EQ(hello["peer_id"], a.id);
  EXPECT_EQ(protocol::partitionPlanFromJson(hello["partition"]).actors.size(), 2u);
  EXPECT_TRUE(bodyOf(c.handle(makeRequest(verb::get, "/api/v1/sessions/" + s.id)))["peers"][0]["connected"]);

  // A heartbeat over the control connection, then one it does not understand.
  EXPECT_FALSE(c.onControlMessage(control, R"({"type":"heartbeat","stats":{"fps":60}})"));
  const auto reply = c.onControlMessage(control, R"({"type":"dance"})");
  ASSERT_TRUE(reply);
  EXPECT_NE(reply->find("message.type"), std::string::npos) << *reply;
  EXPECT_TRUE(c.onControlMessage(control, "{{{"));
  EXPECT_EQ(events->ofType("stats").size(), 1u);

  c.detach(control);
  const auto left = events->ofType("peer_left");
  ASSERT_EQ(left.size(), 1u);
  EXPECT_EQ(left[0]["peer_id"], a.id);
  EXPECT_EQ(left[0]["reason"], "disconnected");
  EXPECT_EQ(bodyOf(c.handle(makeRequest(verb::get, "/api/v1/sessions/" + s.id)))["peers"].size(), 1u);
  // A control connection for a peer that is gone is refused.
  EXPECT_FALSE(c.attach({WebSocketRoute::Kind::Control, s.id, a.id}, std::make_shared<RecordingSink>()));

  // Upgrade requests are authorised before the handshake.
  const auto denied = c.authorizeWebSocket(makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/peers/" + std::to_string(b.id) + "/control"));
  ASSERT_TRUE(std::holds_alternative<Response>(denied));
  EXPECT_EQ(std::get<Response>(denied).result_int(), 401);
  const auto wrong = c.authorizeWebSocket(makeRequest(
      verb::get, "/api/v1/sessions/" + s.id + "/peers/" + std::to_string(b.id) + "/control?token=" + a.token));
  EXPECT_EQ(std::get<Response>(wrong).result_int(), 403);
  const auto ok = c.authorizeWebSocket(makeRequest(
      verb::get, "/api/v1/sessions/" + s.id + "/peers/" + std::to_string(b.id) + "/control?token=" + b.token));
  ASSERT_TRUE(std::holds_alternative<WebSocketRoute>(ok));
  EXPECT_EQ(std::get<WebSocketRoute>(ok).peerId, b.id);

  // Deleting the session closes its connections.
  ASSERT_EQ(c.handle(makeRequest(verb::delete_, "/api/v1/sessions/" + s.id, {}, s.owner)).result_int(), 204);
  EXPECT_TRUE(events->closed());
  EXPECT_EQ(events->messages().back()["type"], "session_deleted");
}

// Heartbeats change memory only; saveHeard() (the server's timer) writes every peer heard since
// its last call in one go, so what a process that dies without flush() loses is one interval.
TEST(Coordinator, HeartbeatsAreWrittenBySaveHeard) {
  ScratchDir dir;
  Created s;
  Joined a;
  Joined b;
  const auto heartbeat = [&](Coordinator& c, const Joined& p, double fps) {
    const std::string target = "/api/v1/sessions/" + s.id + "/peers/" + std::to_string(p.id) + "/heartbeat";
    ASSERT_EQ(c.handle(makeRequest(verb::post, target, json{{"stats", {{"fps", fps}}}}.dump(), p.token)).result_int(), 200);
  };
  const auto statsOf = [&](Coordinator& c) {
    const json session = bodyOf(c.handle(makeRequest(verb::get, "/api/v1/sessions/" + s.id)));
    return std::vector<json>{session["peers"][0]["stats"], session["peers"][1]["stats"]};
  };
  {
    Coordinator c({dir.path(), std::nullopt});
    s = createSession(c);
    a = join(c, s, "actor", 40000);
    b = join(c, s, "viewer", 40001);
    EXPECT_EQ(c.saveHeard(), 0u) << "nobody was heard since joining";
    for (int i = 0; i < 100; ++i) heartbeat(c, a, i);
    heartbeat(c, b, 5);
    EXPECT_EQ(c.saveHeard(), 2u) << "101 heartbeats of two peers: two writes";
    EXPECT_EQ(c.saveHeard(), 0u);
    heartbeat(c, a, 1000);  // never saved: the process "dies" without flush()
    EXPECT_EQ(statsOf(c), (std::vector<json>{{{"fps", 1000}}, {{"fps", 5}}}));
  }
  {
    Coordinator c({dir.path(), std::nullopt});
    EXPECT_EQ(statsOf(c), (std::vector<json>{{{"fps", 99}}, {{"fps", 5}}})) << "the last saved heartbeat, not the unsaved one";
    heartbeat(c, a, 7);
    c.flush();  // a clean stop writes them
  }
  Coordinator c({dir.path(), std::nullopt});
  EXPECT_EQ(statsOf(c), (std::vector<json>{{{"fps", 7}}, {{"fps", 5}}}));
}

TEST(Coordinator, RestartLosesNothingAndPeersCarryOn) {
  ScratchDir dir;
  Created s;
  Joined a;
  Joined b;
  json before;
  json log;
  std::string geometry;
  {
    Coordinator c({dir.path(), std::nullopt});
    s = createSession(c, 2, 3);
    a = join(c, s, "actor", 40000, 3);
    b = join(c, s, "viewer", 40001);
    geometry = mgridBytes(3);
    ASSERT_EQ(c.handle(makeRequest(verb::put, "/api/v1/sessions/" + s.id + "/geometry", geometry, s.owner,
                                   "application/octet-stream"))
                  .result_int(),
              204);
    auto control = std::make_shared<RecordingSink>();
    ASSERT_TRUE(c.attach({WebSocketRoute::Kind::Control, s.id, a.id}, control));
    before = bodyOf(c.handle(makeRequest(verb::get, "/api/v1/sessions/" + s.id)));
    log = bodyOf(c.handle(makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/events")));
    c.beginShutdown();
    c.detach(control);  // the socket closing during shutdown drops nobody
    c.flush();
  }
  Coordinator c({dir.path(), std::nullopt});
  json after = bodyOf(c.handle(makeRequest(verb::get, "/api/v1/sessions/" + s.id)));
  // Only the liveness of connections differs: nobody is connected to the new process yet.
  for (auto& p : before["peers"]) p["connected"] = false;
  EXPECT_EQ(after, before);
  EXPECT_EQ(bodyOf(c.handle(makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/events"))), log);
  EXPECT_EQ(c.handle(makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/geometry")).body(), geometry);
  // The peer's token still works, the owner's too, and the event numbering carries on.
  EXPECT_EQ(c.handle(makeRequest(verb::post, "/api/v1/sessions/" + s.id + "/peers/" + std::to_string(a.id) + "/heartbeat", "", a.token))
                .result_int(),
            200);
  auto control = std::make_shared<RecordingSink>();
  ASSERT_TRUE(c.attach({WebSocketRoute::Kind::Control, s.id, a.id}, control));
  EXPECT_EQ(control->messages().front()["partition"],
            bodyOf(c.handle(makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/partition"))));
  EXPECT_EQ(control->messages().front()["partition"]["version"], before["partition_version"]);
  const Joined c3 = join(c, s, "actor", 40002);
  EXPECT_EQ(c3.id, b.id + 1) << "peer ids carry on";
  const json newLog = bodyOf(c.handle(makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/events?after=" +
                                                  std::to_string(log["events"].back()["seq"].get<std::uint64_t>()))));
  ASSERT_FALSE(newLog["events"].empty());
  EXPECT_EQ(newLog["events"][0]["seq"], log["events"].back()["seq"].get<std::uint64_t>() + 1);
  EXPECT_EQ(c.handle(makeRequest(verb::delete_, "/api/v1/sessions/" + s.id, {}, s.owner)).result_int(), 204);
}

TEST(Coordinator, HealthMetricsOpenApiAndStaticFiles) {
  ScratchDir dir;
  ScratchDir web;
  std::ofstream(web.path() / "index.html") << "<html>membrane</html>";
  std::filesystem::create_directories(web.path() / "js");
  std::ofstream(web.path() / "js" / "app.js") << "console.log(1)";
  std::ofstream(dir.path() / "secret.txt") << "no";
  Coordinator c({dir.path() / "data", web.path()});
  createSession(c);
  const json health = bodyOf(c.handle(makeRequest(verb::get, "/healthz")));
  EXPECT_EQ(health["status"], "ok");
  EXPECT_EQ(health["sessions"], 1);
  const Response metrics = c.handle(makeRequest(verb::get, "/metrics"));
  EXPECT_NE(metrics[bhttp::field::content_type].find("text/plain"), std::string::npos);
  EXPECT_NE(metrics.body().find("membrane_sessions 1\n"), std::string::npos) << metrics.body();
  EXPECT_NE(metrics.body().find("membrane_http_requests_total{route=\"/api/v1/sessions\",method=\"POST\",status=\"201\"} 1"),
            std::string::npos)
      << metrics.body();
  const Response openapi = c.handle(makeRequest(verb::get, "/api/v1/openapi.yaml"));
  EXPECT_EQ(openapi.result_int(), 200);
  std::ifstream file(kSourceDir / "server/api/openapi.yaml");
  const std::string onDisk((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  EXPECT_EQ(openapi.body(), onDisk) << "the served document is the checked one";

  EXPECT_EQ(c.handle(makeRequest(verb::get, "/")).body(), "<html>membrane</html>");
  const Response js = c.handle(makeRequest(verb::get, "/js/app.js"));
  EXPECT_EQ(js.result_int(), 200);
  EXPECT_NE(js[bhttp::field::content_type].find("javascript"), std::string::npos);
  for (const char* escape : {"/../secret.txt", "/js/../../secret.txt", "/%2e%2e/secret.txt", "/js/%2F..%2Fsecret.txt", "/missing.html"}) {
    const Response r = c.handle(makeRequest(verb::get, escape));
    EXPECT_TRUE(r.result_int() == 400 || r.result_int() == 404) << escape << " " << r.result_int();
    EXPECT_EQ(r.body().find("no\n"), std::string::npos);
  }
  EXPECT_EQ(c.handle(makeRequest(verb::post, "/index.html", "x")).result_int(), 405);
}

// Hostile input: valid requests with their targets, methods, tokens and bodies mutated at random
// (fixed seed). Every answer is a response the API describes (never a 500) with a JSON error body
// for every 4xx, and the coordinator still answers correctly afterwards.
TEST(Coordinator, MutatedRequestsNeverCrashNorFailInternally) {
  ScratchDir dir;
  Coordinator c({dir.path(), std::nullopt});
  const Created s = createSession(c);
  const Joined a = join(c, s, "actor", 40000, 10);
  const std::string sid = s.id;
  const std::string pid = std::to_string(a.id);
  const std::vector<std::tuple<verb, std::string, std::string>> seeds = {
      {verb::post, "/api/v1/sessions", sessionBody()},
      {verb::post, "/api/v1/sessions/" + sid + "/peers", R"({"role":"viewer","endpoint":"127.0.0.1:5","point_of_interest":null})"},
      {verb::post, "/api/v1/sessions/" + sid + "/peers/" + pid + "/heartbeat", R"({"stats":{"fps":60,"tiles":3}})"},
      {verb::post, "/api/v1/sessions/" + sid + "/partition", R"({"peer_id":1,"point_of_interest":{"level":6,"face":77}})"},
      {verb::post, "/api/v1/sessions/" + sid + "/pokes",
       R"({"level":6,"face":12,"barycentric":[0.2,0.3,0.5],"force_n":1,"radius_m":0.1,"duration_s":0.5})"},
      {verb::get, "/api/v1/sessions/" + sid + "/events?after=2&limit=5", ""},
      {verb::get, "/api/v1/sessions/" + sid, ""},
  };
  const std::vector<verb> methods = {verb::get, verb::post, verb::put, verb::delete_, verb::patch, verb::head, verb::options};
  const std::string alphabet = "{}[]\":,0123456789.-+eE truefalsnul\\/%?&=#\x01\xff\xc3\xa9";
  std::mt19937 random(20261213);
  const auto pick = [&](std::size_t n) { return std::size_t(random() % n); };
  std::size_t byStatus[600] = {};
  for (int round = 0; round < 4000; ++round) {
    auto [method, target, body] = seeds[pick(seeds.size())];
    const int mutations = 1 + int(pick(4));
    for (int m = 0; m < mutations; ++m) {
      switch (pick(7)) {
        case 0: method = methods[pick(methods.size())]; break;
        case 1:
          if (!target.empty()) target[pick(target.size())] = alphabet[pick(alphabet.size())];
          break;
        case 2:
          if (!body.empty()) body[pick(body.size())] = alphabet[pick(alphabet.size())];
          break;
        case 3:
          if (!body.empty()) body.erase(pick(body.size()), 1 + pick(8));
          break;
        case 4: body.insert(body.empty() ? 0 : pick(body.size()), std::string(1 + pick(3), alphabet[pick(alphabet.size())])); break;
        case 5: target += pick(2) ? "/x" : "?after=-1&limit=99999999999999999999"; break;
        default: body = body.substr(0, pick(body.size() + 1)); break;
      }
    }
    // DELETE with a real token would end the session or the peer the other requests use.
    std::string token = pick(3) == 0 ? std::string() : pick(2) ? s.owner : a.token;
    if (method == verb::delete_ && !token.empty()) token = std::string(64, 'f');
    const Response r = c.handle(makeRequest(method, target, body, token));
    ASSERT_LT(r.result_int(), 500u) << r.body() << " for " << target << " " << body;
    ++byStatus[r.result_int()];
    if (r.result_int() >= 400) {
      const json error = json::parse(r.body(), nullptr, false);
      ASSERT_TRUE(error.is_object() && error.contains("error")) << r.body();
      EXPECT_EQ(error["error"]["status"], r.result_int());
    }
  }
  EXPECT_GT(byStatus[400], 100u) << "the mutations reach the field checks";
  EXPECT_GT(byStatus[200] + byStatus[201] + byStatus[202], 50u) << "and some still pass them";
  EXPECT_EQ(c.handle(makeRequest(verb::get, "/api/v1/sessions/" + sid)).result_int(), 200);
  EXPECT_EQ(c.handle(makeRequest(verb::get, "/healthz")).result_int(), 200);
}

}  // namespace
}  // namespace membrane::api::test
