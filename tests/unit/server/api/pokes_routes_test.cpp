// /api/v1/sessions/{id}/pokes: a poke reaches the actor that owns the poked node, over its
// control connection; bad pokes name their field.
#include <gtest/gtest.h>

#include <tuple>

#include "api_test_support.hpp"

namespace membrane::api::test {
namespace {

// Every actor gets every poke (its radius may reach several actors' tiles); routed_to names the
// owner of the poked node's tile.
TEST(Coordinator, PokesGoToEveryActorAndNameTheOwnerOfThePokedNode) {
  ScratchDir dir;
  Coordinator c({dir.path(), std::nullopt});
  const Created s = createSession(c);
  const std::string pokes = "/api/v1/sessions/" + s.id + "/pokes";
  const json poke = {{"level", 6}, {"face", 10}, {"barycentric", {0.2, 0.3, 0.5}}, {"force_n", 1}, {"duration_s", 0.1}};
  EXPECT_EQ(handle(c, makeRequest(verb::post, pokes, poke.dump(), s.owner)).result_int(), 409) << "no actor yet";

  const Joined a = join(c, s, "actor", 40000, 10);
  const Joined b = join(c, s, "actor", 40001, 9000);
  auto sinkA = std::make_shared<RecordingSink>();
  auto sinkB = std::make_shared<RecordingSink>();
  ASSERT_TRUE(c.attach({WebSocketRoute::Kind::Control, s.id, a.id}, sinkA));
  ASSERT_TRUE(c.attach({WebSocketRoute::Kind::Control, s.id, b.id}, sinkB));

  // At each actor's point of interest, the poke names that actor (its tile is its own), and
  // both actors receive it.
  std::size_t sent = 0;
  for (const auto& [face, expected] : {std::pair{10, a.id}, std::pair{9000, b.id}}) {
    json p = poke;
    p["face"] = face;
    const Response r = handle(c, makeRequest(verb::post, pokes, p.dump(), b.token));
    ASSERT_EQ(r.result_int(), 202) << r.body();
    ++sent;
    EXPECT_EQ(bodyOf(r)["routed_to"], expected);
    EXPECT_TRUE(bodyOf(r)["delivered"]);
    EXPECT_EQ(bodyOf(r)["delivered_to"], json::array({std::min(a.id, b.id), std::max(a.id, b.id)}));
    for (const auto& sink : {sinkA, sinkB}) {
      std::vector<json> received;  // the poke messages, not the session's poke events (those have a seq)
      for (const json& m : sink->ofType("poke")) {
        if (!m.contains("seq")) received.push_back(m);
      }
      ASSERT_EQ(received.size(), sent);
      EXPECT_EQ(received.back()["poke"]["face"], face);
    }
  }
  json bad = poke;
  bad["barycentric"] = {0.5, 0.5, 0.5};
  Response r = handle(c, makeRequest(verb::post, pokes, bad.dump(), s.owner));
  EXPECT_EQ(errorOf(r)["field"], "barycentric") << r.body();
  bad = poke;
  bad["face"] = -1;
  EXPECT_EQ(errorOf(handle(c, makeRequest(verb::post, pokes, bad.dump(), s.owner)))["field"], "face");
  EXPECT_EQ(handle(c, makeRequest(verb::post, pokes, poke.dump())).result_int(), 401);
}

}  // namespace
}  // namespace membrane::api::test
