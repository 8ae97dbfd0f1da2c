// /api/v1/sessions and /sessions/{id}: create, list, read, delete with the owner's token, and
// bad requests answered with the field they are about.
#include <gtest/gtest.h>

#include "api_test_support.hpp"

namespace membrane::api::test {
namespace {

TEST(Coordinator, CreatesListsGetsAndDeletesSessions) {
  ScratchDir dir;
  Coordinator c({dir.path(), std::nullopt});
  const Created s = createSession(c);
  EXPECT_EQ(s.owner.size(), 64u);
  const json list = bodyOf(handle(c, makeRequest(verb::get, "/api/v1/sessions")));
  ASSERT_EQ(list["sessions"].size(), 1u);
  EXPECT_EQ(list["sessions"][0]["id"], s.id);
  EXPECT_EQ(list["sessions"][0]["name"], "test sphere");

  const json got = bodyOf(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id)));
  EXPECT_EQ(got["heartbeat_timeout_s"], 2.0);
  EXPECT_EQ(got["scene"]["levels"]["physics"], 6);
  EXPECT_EQ(got["scene"]["material"]["tension"], 1.0) << "defaults filled in";
  EXPECT_FALSE(got["has_geometry"]);

  EXPECT_EQ(handle(c, makeRequest(verb::delete_, "/api/v1/sessions/" + s.id)).result_int(), 401);
  EXPECT_EQ(handle(c, makeRequest(verb::delete_, "/api/v1/sessions/" + s.id, {}, std::string(64, 'a'))).result_int(), 403);
  EXPECT_EQ(handle(c, makeRequest(verb::delete_, "/api/v1/sessions/" + s.id, {}, s.owner)).result_int(), 204);
  EXPECT_EQ(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id)).result_int(), 404);
  EXPECT_EQ(handle(c, makeRequest(verb::delete_, "/api/v1/sessions/" + s.id, {}, s.owner)).result_int(), 404);
}

TEST(Coordinator, BadRequestsNameTheField) {
  ScratchDir dir;
  Coordinator c({dir.path(), std::nullopt});
  const auto post = [&](const std::string& body) { return handle(c, makeRequest(verb::post, "/api/v1/sessions", body)); };

  Response r = post("{not json");
  EXPECT_EQ(r.result_int(), 400);
  EXPECT_EQ(errorOf(r)["code"], "invalid_json");
  // A number past a double is not a parse_error but out_of_range in nlohmann's parser: it was a
  // 500 ("the coordinator failed") until fuzz_coordinator sent one to POST .../peers.
  r = post(R"({"scene": 7777777e7777777777777377})");
  EXPECT_EQ(r.result_int(), 400) << r.body();
  EXPECT_EQ(errorOf(r)["code"], "invalid_json");
  EXPECT_EQ(errorOf(r)["field"], "body");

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

  r = handle(c, makeRequest(verb::post, "/api/v1/sessions", sessionBody(), {}, "text/plain"));
  EXPECT_EQ(r.result_int(), 415);

  r = handle(c, makeRequest(verb::patch, "/api/v1/sessions"));
  EXPECT_EQ(r.result_int(), 405);
  EXPECT_EQ(r[bhttp::field::allow], "GET, POST");

  for (const char* target : {"/api/v2/sessions", "/api/v1/nothing", "/api/v1/sessions/0123456789abcdef", "/nothing",
                             "/api/v1/sessions/../../etc/passwd"}) {
    const Response miss = handle(c, makeRequest(verb::get, target));
    EXPECT_TRUE(miss.result_int() == 404 || miss.result_int() == 400) << target << " " << miss.result_int();
    EXPECT_TRUE(bodyOf(miss).contains("error")) << target;
  }
}

// A session created with "private": true: its state, geometry, partition, event log and both
// observer streams need its viewer token, the owner's or a peer's (401 without, 403 with
// another); it says it is private, and stays private over a restart. Others are open to all.
TEST(Coordinator, APrivateSessionIsReadWithItsViewerTokenOnly) {
  ScratchDir dir;
  std::string id, viewer, owner;
  {
    Coordinator c({dir.path(), std::nullopt});
    json body = json::parse(sessionBody(2, 4));
    body["private"] = true;
    const Response created = handle(c, makeRequest(verb::post, "/api/v1/sessions", body.dump()));
    ASSERT_EQ(created.result_int(), 201) << created.body();
    id = bodyOf(created)["session"]["id"];
    owner = bodyOf(created)["owner_token"];
    viewer = bodyOf(created)["viewer_token"];
    EXPECT_EQ(viewer.size(), 64u);
    EXPECT_TRUE(bodyOf(created)["session"]["private"]);
    const Joined peer = join(c, {id, owner}, "viewer", 40001);
    ASSERT_EQ(handle(c, makeRequest(verb::put, "/api/v1/sessions/" + id + "/geometry", mgridBytes(4), owner,
                                    "application/octet-stream"))
                  .result_int(),
              204);
    const std::string base = "/api/v1/sessions/" + id;
    for (const std::string& target : {base, base + "/geometry", base + "/partition", base + "/events"}) {
      EXPECT_EQ(handle(c, makeRequest(verb::get, target)).result_int(), 401) << target;
      EXPECT_EQ(handle(c, makeRequest(verb::get, target, {}, std::string(64, '7'))).result_int(), 403) << target;
      for (const std::string& token : {viewer, owner, peer.token}) {
        EXPECT_EQ(handle(c, makeRequest(verb::get, target, {}, token)).result_int(), 200) << target;
      }
    }
    for (const std::string& stream : {base + "/events", base + "/frames"}) {
      const auto refused = c.authorizeWebSocket(makeRequest(verb::get, stream));
      ASSERT_TRUE(std::holds_alternative<Response>(refused)) << stream;
      EXPECT_EQ(std::get<Response>(refused).result_int(), 401);
      const auto wrong = c.authorizeWebSocket(makeRequest(verb::get, stream + "?token=" + std::string(64, '7')));
      ASSERT_TRUE(std::holds_alternative<Response>(wrong)) << stream;
      EXPECT_EQ(std::get<Response>(wrong).result_int(), 403);
      EXPECT_TRUE(std::holds_alternative<WebSocketRoute>(c.authorizeWebSocket(makeRequest(verb::get, stream + "?token=" + viewer))))
          << stream;
    }
    // Listed, as private, with nothing that needs the token.
    const json list = bodyOf(handle(c, makeRequest(verb::get, "/api/v1/sessions")))["sessions"];
    ASSERT_EQ(list.size(), 1u);
    EXPECT_TRUE(list[0]["private"]);
    // The viewer token reads, it does not write.
    EXPECT_EQ(handle(c, makeRequest(verb::delete_, base, {}, viewer)).result_int(), 403);
    // A session that did not ask is open to everybody.
    const Created open = createSession(c, 2, 4);
    EXPECT_EQ(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + open.id)).result_int(), 200);
    EXPECT_FALSE(bodyOf(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + open.id)))["private"]);
    // "private" must be a boolean.
    json bad = json::parse(sessionBody(2, 4));
    bad["private"] = "yes";
    const Response refused = handle(c, makeRequest(verb::post, "/api/v1/sessions", bad.dump()));
    EXPECT_EQ(refused.result_int(), 400);
    EXPECT_EQ(errorOf(refused)["field"], "private");
  }
  Coordinator again({dir.path(), std::nullopt});
  EXPECT_EQ(handle(again, makeRequest(verb::get, "/api/v1/sessions/" + id)).result_int(), 401);
  EXPECT_EQ(handle(again, makeRequest(verb::get, "/api/v1/sessions/" + id, {}, viewer)).result_int(), 200);
}

}  // namespace
}  // namespace membrane::api::test
