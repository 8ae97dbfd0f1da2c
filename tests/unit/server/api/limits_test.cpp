// The coordinator's limits (api::Limits, membrane-coordinator's --max-* and --session-idle):
// each is reached with an error naming it and its flag, each refusal is counted in /metrics,
// and an idle session without peers expires with an event, a metric and nothing else deleted.
#include <gtest/gtest.h>

#include <stdexcept>
#include <thread>

#include "api_test_support.hpp"
#include "membrane/store/store.hpp"

namespace membrane::api::test {
namespace {

/// The value of one line of /metrics ("name{labels} value"); -1 when the line is missing.
double metric(Coordinator& c, const std::string& series) {
  const std::string text = handle(c, makeRequest(verb::get, "/metrics")).body();
  const std::string prefix = "\n" + series + " ";
  const auto at = text.find(prefix);
  return at == std::string::npos ? -1 : std::stod(text.substr(at + prefix.size()));
}

Coordinator withLimits(const ScratchDir& dir, Limits limits) { return Coordinator({dir.path(), std::nullopt, limits}); }

TEST(Limits, EveryRefusalNamesItsFlagAndIsCounted) {
  ScratchDir dir;
  Limits limits;
  limits.sessions = 2;
  limits.peersPerSession = 1;
  limits.level = 6;
  limits.observersPerSession = 2;
  Coordinator c = withLimits(dir, limits);
  for (const char* name : {"header", "body", "geometry", "message", "level", "sessions", "peers", "observers"}) {
    EXPECT_EQ(metric(c, std::string("membrane_limit_refusals_total{limit=\"") + name + "\"}"), 0) << name;
  }

  // Levels: each of the four, named as the field.
  json scene = json::parse(sessionBody(2, 6));
  scene["scene"]["levels"]["render"] = 7;
  Response r = handle(c, makeRequest(verb::post, "/api/v1/sessions", scene.dump()));
  EXPECT_EQ(r.result_int(), 400);
  EXPECT_EQ(errorOf(r)["field"], "scene.levels.render");
  EXPECT_NE(errorOf(r)["message"].get<std::string>().find("--max-level"), std::string::npos) << r.body();
  r = handle(c, makeRequest(verb::post, "/api/v1/sessions", sessionBody(2, 7)));
  EXPECT_EQ(errorOf(r)["field"], "scene.geometry.level");
  EXPECT_EQ(metric(c, "membrane_limit_refusals_total{limit=\"level\"}"), 2);

  // Sessions.
  const Created a = createSession(c, 2, 6);
  createSession(c, 2, 6);
  r = handle(c, makeRequest(verb::post, "/api/v1/sessions", sessionBody(2, 6)));
  EXPECT_EQ(r.result_int(), 409);
  EXPECT_EQ(errorOf(r)["code"], "limit_reached");
  EXPECT_NE(errorOf(r)["message"].get<std::string>().find("--max-sessions"), std::string::npos) << r.body();
  EXPECT_EQ(metric(c, "membrane_limit_refusals_total{limit=\"sessions\"}"), 1);
  EXPECT_EQ(metric(c, "membrane_sessions"), 2);

  // Peers.
  join(c, a, "actor", 40001);
  r = handle(c, makeRequest(verb::post, "/api/v1/sessions/" + a.id + "/peers",
                            json{{"role", "viewer"}, {"endpoint", "127.0.0.1:40002"}}.dump(), a.owner));
  EXPECT_EQ(r.result_int(), 409);
  EXPECT_EQ(errorOf(r)["code"], "limit_reached");
  EXPECT_NE(errorOf(r)["message"].get<std::string>().find("--max-peers"), std::string::npos) << r.body();
  EXPECT_EQ(metric(c, "membrane_limit_refusals_total{limit=\"peers\"}"), 1);

  // Observers: event and frame streams together, refused at the upgrade.
  const std::string events = "/api/v1/sessions/" + a.id + "/events";
  const std::string frames = "/api/v1/sessions/" + a.id + "/frames";
  const auto upgrade = [&](const std::string& target) { return c.authorizeWebSocket(makeRequest(verb::get, target)); };
  auto first = upgrade(events);
  ASSERT_TRUE(std::holds_alternative<WebSocketRoute>(first));
  ASSERT_TRUE(c.attach(std::get<WebSocketRoute>(first), std::make_shared<RecordingSink>()));
  auto second = upgrade(frames);
  ASSERT_TRUE(std::holds_alternative<WebSocketRoute>(second));
  // Allowed, and before it attaches another takes the last place: the attach is refused too.
  auto third = upgrade(events);
  ASSERT_TRUE(std::holds_alternative<WebSocketRoute>(third));
  ASSERT_TRUE(c.attach(std::get<WebSocketRoute>(third), std::make_shared<RecordingSink>()));
  EXPECT_FALSE(c.attach(std::get<WebSocketRoute>(second), std::make_shared<RecordingSink>()));
  const auto refused = upgrade(frames);
  ASSERT_TRUE(std::holds_alternative<Response>(refused));
  const Response& refusal = std::get<Response>(refused);
  EXPECT_EQ(refusal.result_int(), 409);
  EXPECT_NE(errorOf(refusal)["message"].get<std::string>().find("--max-observers"), std::string::npos) << refusal.body();
  EXPECT_EQ(metric(c, "membrane_limit_refusals_total{limit=\"observers\"}"), 2);
}

TEST(Limits, BodyLimitsFollowTheRouteAndTheConfiguration) {
  ScratchDir dir;
  Limits limits;
  limits.bodyBytes = 4096;
  limits.geometryBytes = 1 << 20;
  Coordinator c = withLimits(dir, limits);
  EXPECT_EQ(c.bodyLimit("/api/v1/sessions"), 4096u);
  EXPECT_EQ(c.bodyLimitKind("/api/v1/sessions"), Limit::Body);
  EXPECT_EQ(c.bodyLimit("/api/v1/sessions/0123456789abcdef/geometry"), 1u << 20);
  EXPECT_EQ(c.bodyLimitKind("/api/v1/sessions/0123456789abcdef/geometry?x=1"), Limit::Geometry);
  EXPECT_EQ(c.bodyLimit("/no/such/route"), 4096u);
  EXPECT_EQ(c.maxBodyLimit(), 1u << 20);
}

TEST(Limits, LimitsOutOfRangeAreRefusedAtTheStart) {
  ScratchDir dir;
  const auto refusedWith = [&](auto change) {
    Limits limits;
    change(limits);
    try {
      Coordinator c({dir.path(), std::nullopt, limits});
    } catch (const std::invalid_argument& error) {
      return std::string(error.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_NE(refusedWith([](Limits& l) { l.geometryBytes = kMaxGeometryUploadBytes + 1; }).find("geometry"), std::string::npos);
  EXPECT_NE(refusedWith([](Limits& l) { l.level = 12; }).find("level"), std::string::npos);
  EXPECT_NE(refusedWith([](Limits& l) { l.sessions = 0; }).find("sessions"), std::string::npos);
  EXPECT_NE(refusedWith([](Limits& l) { l.bodyBytes = 10; }).find("body"), std::string::npos);
  EXPECT_NE(refusedWith([](Limits& l) { l.sessionIdle = std::chrono::seconds(-1); }).find("idle"), std::string::npos);
}

std::int64_t unixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

TEST(Limits, AnIdleSessionWithoutPeersExpiresAndNothingElseGoes) {
  ScratchDir dir;
  Limits limits;
  limits.sessionIdle = std::chrono::seconds(3600);
  std::string idleId, busyId, freshId;
  {
    Coordinator c = withLimits(dir, limits);
    const Created idle = createSession(c, 3600, 4);
    const Created busy = createSession(c, 3600, 4);
    idleId = idle.id;
    busyId = busy.id;
    ASSERT_EQ(handle(c, makeRequest(verb::put, "/api/v1/sessions/" + idle.id + "/geometry", mgridBytes(4), idle.owner,
                                    "application/octet-stream"))
                  .result_int(),
              204);
    join(c, busy, "actor", 40001);  // a peer: never idle, however old
  }
  // The idle session's last event is 20 ms or more before `now`, the fresh one's after it: an
  // hour less 10 ms after `now` is past the first's hour and short of the second's.
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const std::int64_t now = unixMs();
  {
    // A restart keeps each session's last activity (its last logged event).
    Coordinator c = withLimits(dir, limits);
    auto observer = std::make_shared<RecordingSink>();
    ASSERT_TRUE(c.attach({WebSocketRoute::Kind::Events, idleId}, observer));
    EXPECT_EQ(c.expireIdleSessions(now + 1000 * 1800), 0u);  // half an hour: not yet
    freshId = createSession(c, 3600, 4).id;
    EXPECT_EQ(c.expireIdleSessions(now + 1000 * 3600 - 10), 1u);  // the idle one only
    EXPECT_EQ(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + idleId)).result_int(), 404);
    EXPECT_EQ(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + busyId)).result_int(), 200);
    EXPECT_EQ(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + freshId)).result_int(), 200);
    ASSERT_EQ(observer->ofType("session_expired").size(), 1u);
    EXPECT_TRUE(observer->closed());
    EXPECT_EQ(metric(c, "membrane_sessions_expired_total"), 1);
  }
  {
    // Its geometry went with it (looked at before load(), which would drop it anyway).
    store::Store store(dir.path());
    EXPECT_FALSE(store.hasGeometry(idleId));
  }
  // Zero: never, however long.
  Limits never = limits;
  never.sessionIdle = std::chrono::seconds(0);
  Coordinator c = withLimits(dir, never);
  EXPECT_EQ(c.expireIdleSessions(now + 1000ll * 3600 * 24 * 365), 0u);
  EXPECT_EQ(metric(c, "membrane_sessions"), 2);
}

}  // namespace
}  // namespace membrane::api::test
