// The WebSocket side without sockets: control connections (heartbeats, errors, closing drops
// the peer), event streams, upgrade requests authorised before the handshake.
#include <gtest/gtest.h>

#include "api_test_support.hpp"

namespace membrane::api::test {
namespace {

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
  EXPECT_TRUE(bodyOf(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id)))["peers"][0]["connected"]);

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
  EXPECT_EQ(bodyOf(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id)))["peers"].size(), 1u);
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
  ASSERT_EQ(handle(c, makeRequest(verb::delete_, "/api/v1/sessions/" + s.id, {}, s.owner)).result_int(), 204);
  EXPECT_TRUE(events->closed());
  EXPECT_EQ(events->messages().back()["type"], "session_deleted");
}

}  // namespace
}  // namespace membrane::api::test
