// The coordinator as a whole, without sockets: heartbeat timeouts and the write-behind of
// heartbeats, a restart on the same data directory, and hostile requests at random.
#include "membrane/api/coordinator.hpp"

#include <gtest/gtest.h>

#include <random>
#include <set>
#include <thread>
#include <tuple>

#include "api_test_support.hpp"

namespace membrane::api::test {
namespace {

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
  handle(c, makeRequest(verb::post, "/api/v1/sessions/" + s.id + "/peers/" + std::to_string(b.id) + "/heartbeat", "", b.token));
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
  const json log = bodyOf(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/events?after=0&limit=100")));
  std::set<std::string> types;
  for (const json& e : log["events"]) types.insert(e["type"]);
  EXPECT_TRUE(types.count("peer_timed_out") && types.count("peer_joined") && types.count("partition_changed"));
  for (std::size_t i = 1; i < log["events"].size(); ++i) {
    EXPECT_LT(log["events"][i - 1]["seq"].get<std::uint64_t>(), log["events"][i]["seq"].get<std::uint64_t>());
  }
  EXPECT_EQ(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/events?limit=0")).result_int(), 400);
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
    ASSERT_EQ(handle(c, makeRequest(verb::post, target, json{{"stats", {{"fps", fps}}}}.dump(), p.token)).result_int(), 200);
  };
  const auto statsOf = [&](Coordinator& c) {
    const json session = bodyOf(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id)));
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
    ASSERT_EQ(handle(c, makeRequest(verb::put, "/api/v1/sessions/" + s.id + "/geometry", geometry, s.owner,
                                   "application/octet-stream"))
                  .result_int(),
              204);
    auto control = std::make_shared<RecordingSink>();
    ASSERT_TRUE(c.attach({WebSocketRoute::Kind::Control, s.id, a.id}, control));
    before = bodyOf(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id)));
    log = bodyOf(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/events")));
    c.beginShutdown();
    c.detach(control);  // the socket closing during shutdown drops nobody
    c.flush();
  }
  Coordinator c({dir.path(), std::nullopt});
  json after = bodyOf(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id)));
  // Only the liveness of connections differs: nobody is connected to the new process yet.
  for (auto& p : before["peers"]) p["connected"] = false;
  EXPECT_EQ(after, before);
  EXPECT_EQ(bodyOf(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/events"))), log);
  EXPECT_EQ(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/geometry")).body(), geometry);
  // The peer's token still works, the owner's too, and the event numbering carries on.
  EXPECT_EQ(handle(c, makeRequest(verb::post, "/api/v1/sessions/" + s.id + "/peers/" + std::to_string(a.id) + "/heartbeat", "", a.token))
                .result_int(),
            200);
  auto control = std::make_shared<RecordingSink>();
  ASSERT_TRUE(c.attach({WebSocketRoute::Kind::Control, s.id, a.id}, control));
  EXPECT_EQ(control->messages().front()["partition"],
            bodyOf(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/partition"))));
  EXPECT_EQ(control->messages().front()["partition"]["version"], before["partition_version"]);
  const Joined c3 = join(c, s, "actor", 40002);
  EXPECT_EQ(c3.id, b.id + 1) << "peer ids carry on";
  const json newLog = bodyOf(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/events?after=" +
                                                  std::to_string(log["events"].back()["seq"].get<std::uint64_t>()))));
  ASSERT_FALSE(newLog["events"].empty());
  EXPECT_EQ(newLog["events"][0]["seq"], log["events"].back()["seq"].get<std::uint64_t>() + 1);
  EXPECT_EQ(handle(c, makeRequest(verb::delete_, "/api/v1/sessions/" + s.id, {}, s.owner)).result_int(), 204);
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
    const Response r = handle(c, makeRequest(method, target, body, token));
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
  EXPECT_EQ(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + sid)).result_int(), 200);
  EXPECT_EQ(handle(c, makeRequest(verb::get, "/healthz")).result_int(), 200);
}

}  // namespace
}  // namespace membrane::api::test
