// /api/v1/sessions/{id}/peers...: joining with the owner's token and the kit a peer gets, leaving,
// heartbeats over HTTP and whose token may send them.
#include <gtest/gtest.h>

#include "api_test_support.hpp"

namespace membrane::api::test {
namespace {

TEST(Coordinator, PeersJoinWithOwnerTokenAndGetTheirKit) {
  ScratchDir dir;
  Coordinator c({dir.path(), std::nullopt});
  const Created s = createSession(c);
  const std::string peers = "/api/v1/sessions/" + s.id + "/peers";
  const std::string body = json{{"role", "actor"}, {"endpoint", "127.0.0.1:40000"}}.dump();
  EXPECT_EQ(handle(c, makeRequest(verb::post, peers, body)).result_int(), 401);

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
  EXPECT_EQ(handle(c, makeRequest(verb::post, peers, json{{"role", "viewer"}, {"endpoint", "127.0.0.1:1"}}.dump(), a.token))
                .result_int(),
            403);
  // Bad fields, each named.
  const auto fieldOf = [&](const json& j) { return errorOf(handle(c, makeRequest(verb::post, peers, j.dump(), s.owner)))["field"]; };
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
  EXPECT_EQ(handle(c, makeRequest(verb::post, peers, body, s.owner)).result_int(), 409);
  // IPv6 endpoints are fine.
  EXPECT_EQ(handle(c, makeRequest(verb::post, peers, json{{"role", "viewer"}, {"endpoint", "[::1]:5000"}}.dump(), s.owner))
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

  Response r = handle(c, makeRequest(verb::post, base + std::to_string(a.id) + "/heartbeat", stats, a.token));
  EXPECT_EQ(r.result_int(), 200) << r.body();
  EXPECT_EQ(bodyOf(r)["partition_version"], bodyOf(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/partition")))["version"]);
  EXPECT_EQ(handle(c, makeRequest(verb::post, base + std::to_string(a.id) + "/heartbeat", stats, b.token)).result_int(), 403);
  EXPECT_EQ(handle(c, makeRequest(verb::post, base + std::to_string(a.id) + "/heartbeat", stats, s.owner)).result_int(), 403);
  EXPECT_EQ(handle(c, makeRequest(verb::post, base + std::to_string(a.id) + "/heartbeat", "", a.token)).result_int(), 200)
      << "a heartbeat without a body";
  r = handle(c, makeRequest(verb::post, base + std::to_string(a.id) + "/heartbeat", json{{"stats", {{"x", "fast"}}}}.dump(), a.token));
  EXPECT_EQ(errorOf(r)["field"], "stats.x") << r.body();

  const json session = bodyOf(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id)));
  EXPECT_EQ(session["peers"][0]["stats"]["steps_per_s"], 900.5);

  EXPECT_EQ(handle(c, makeRequest(verb::delete_, base + std::to_string(a.id), {}, b.token)).result_int(), 403);
  EXPECT_EQ(handle(c, makeRequest(verb::delete_, base + std::to_string(a.id), {}, a.token)).result_int(), 204);
  EXPECT_EQ(handle(c, makeRequest(verb::delete_, base + std::to_string(a.id), {}, a.token)).result_int(), 404);
  EXPECT_EQ(handle(c, makeRequest(verb::delete_, base + "x7", {}, s.owner)).result_int(), 404);
  const json plan = bodyOf(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/partition")));
  EXPECT_EQ(plan["actors"], json::array({b.id})) << "the leaver's tiles went to the other actor";
}

}  // namespace
}  // namespace membrane::api::test
