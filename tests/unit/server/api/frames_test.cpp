// Frames (server/api/src/frames.cpp): observers' views shared and announced to the renderer,
// frames relayed as one payload to a view's observers, the renderer told when one was taken,
// picks forwarded to the renderer, and every bad message refused with the field named.
#include <gtest/gtest.h>

#include <cstring>

#include "api_test_support.hpp"
#include "membrane/protocol/frame.hpp"

namespace membrane::api::test {
namespace {

std::string frameBytes(std::uint64_t view, std::uint64_t frame) {
  protocol::FrameMeta meta;
  meta.view = view;
  meta.frame = frame;
  std::vector<std::byte> jpeg(32, std::byte{0});
  jpeg[0] = std::byte{0xff};
  jpeg[1] = std::byte{0xd8};
  const auto bytes = protocol::encodeFrame(meta, jpeg);
  return std::string(reinterpret_cast<const char*>(bytes.data()), bytes.size());
}

json viewMessage(int width, double azimuth) {
  return {{"type", "view"}, {"view", {{"width", width}, {"height", 240}, {"camera", {{"azimuth", azimuth}}}}}};
}

// What the renderer was last told of the views.
json lastViews(const RecordingSink& upload) {
  const auto views = upload.ofType("views");
  return views.empty() ? json(nullptr) : views.back()["views"];
}

struct FramesFixture {
  ScratchDir dir;
  Coordinator c{{dir.path(), std::nullopt}};
  Created s = createSession(c, 2, 6, /*observe=*/true);
  Joined viewer = join(c, s, "viewer", 40002);
  std::shared_ptr<RecordingSink> upload = std::make_shared<RecordingSink>();
};

// Invalid UTF-8 in a message (here in the type: {"type": "pa\xf3e"}) is echoed in the error
// as U+FFFD. Found by fuzz_coordinator: nlohmann's dump() threw on the echo, from inside the
// error path, and ended the process.
TEST(Frames, AMessageOfInvalidUtf8GetsAnErrorAndTheCoordinatorGoesOn) {
  FramesFixture f;
  auto observer = std::make_shared<RecordingSink>();
  ASSERT_TRUE(f.c.attach({WebSocketRoute::Kind::Frames, f.s.id}, observer));
  ASSERT_TRUE(f.c.attach({WebSocketRoute::Kind::Control, f.s.id, f.viewer.id}, f.upload));
  for (const std::string& text : {std::string("{\"type\": \"pa\xf3""e\"}"), std::string("\xff\xfe{"), std::string("{\"type\": \"view\", \"view\": \"\xc3\"}"),
                                  std::string("{\"type\": 1e999999999}")}) {
    std::optional<std::string> reply;
    ASSERT_NO_THROW(reply = f.c.onObserverMessage(observer, text));
    ASSERT_TRUE(reply);
    const json answer = json::parse(*reply);  // valid UTF-8 again
    EXPECT_EQ(answer["type"], "error") << *reply;
    ASSERT_NO_THROW(reply = f.c.onControlMessage(f.upload, text));
    ASSERT_TRUE(reply);
    EXPECT_EQ(json::parse(*reply)["type"], "error") << *reply;
  }
  const json fine = json::parse(*f.c.onObserverMessage(observer, viewMessage(320, 0.5).dump()));
  EXPECT_EQ(fine["type"], "view");
}

TEST(Frames, ObserversOfEqualViewsShareOneAndTheRendererHearsEveryChange) {
  FramesFixture f;
  auto one = std::make_shared<RecordingSink>(), two = std::make_shared<RecordingSink>(), three = std::make_shared<RecordingSink>();
  for (const auto& o : {one, two, three}) ASSERT_TRUE(f.c.attach({WebSocketRoute::Kind::Frames, f.s.id}, o));
  EXPECT_EQ(one->ofType("hello").at(0)["renderer"], nullptr);
  ASSERT_TRUE(f.c.attach({WebSocketRoute::Kind::FrameUpload, f.s.id, f.viewer.id}, f.upload));
  EXPECT_EQ(lastViews(*f.upload), json::array());
  EXPECT_EQ(one->ofType("renderer").at(0)["peer"], f.viewer.id);

  const json a = json::parse(*f.c.onObserverMessage(one, viewMessage(320, 0.5).dump()));
  const json b = json::parse(*f.c.onObserverMessage(two, viewMessage(320, 0.5).dump()));
  const json c = json::parse(*f.c.onObserverMessage(three, viewMessage(320, 1.5).dump()));
  EXPECT_EQ(a["view_id"], b["view_id"]);
  EXPECT_NE(a["view_id"], c["view_id"]);
  EXPECT_EQ(a["renderer"], f.viewer.id);
  ASSERT_EQ(lastViews(*f.upload).size(), 2u);
  EXPECT_EQ(f.upload->ofType("views").size(), 3u) << "told once per new view (and at attach), not per observer";

  // A bad view names its field and changes nothing.
  const std::size_t told = f.upload->ofType("views").size();
  json bad = viewMessage(320, 0.5);
  bad["view"]["camera"]["distance"] = 0.2;
  const json error = json::parse(*f.c.onObserverMessage(three, bad.dump()));
  EXPECT_EQ(error["type"], "error");
  EXPECT_EQ(error["field"], "message.view.camera.distance");
  EXPECT_EQ(json::parse(*f.c.onObserverMessage(three, R"({"type": "zoom"})"))["field"], "message.type");
  EXPECT_EQ(json::parse(*f.c.onObserverMessage(three, "{"))["type"], "error");
  EXPECT_EQ(f.upload->ofType("views").size(), told);

  // A hidden tab pauses: its view goes when nobody else watches it.
  EXPECT_EQ(json::parse(*f.c.onObserverMessage(three, R"({"type": "pause"})"))["type"], "paused");
  ASSERT_EQ(lastViews(*f.upload).size(), 1u);
  EXPECT_EQ(lastViews(*f.upload)[0]["id"], a["view_id"]);
  f.c.detach(one);
  EXPECT_EQ(lastViews(*f.upload).size(), 1u) << "two still watches it";
  f.c.detach(two);
  EXPECT_EQ(lastViews(*f.upload), json::array()) << "no observer, no view: the renderer may let its context go";
}

TEST(Frames, AFrameGoesAsOnePayloadToItsViewsObserversAndItsTakingIsAcknowledged) {
  FramesFixture f;
  auto one = std::make_shared<RecordingSink>(), two = std::make_shared<RecordingSink>(), other = std::make_shared<RecordingSink>();
  for (const auto& o : {one, two, other}) ASSERT_TRUE(f.c.attach({WebSocketRoute::Kind::Frames, f.s.id}, o));
  ASSERT_TRUE(f.c.attach({WebSocketRoute::Kind::FrameUpload, f.s.id, f.viewer.id}, f.upload));
  const std::uint64_t view = json::parse(*f.c.onObserverMessage(one, viewMessage(320, 0.5).dump()))["view_id"];
  f.c.onObserverMessage(two, viewMessage(320, 0.5).dump());
  const std::uint64_t otherView = json::parse(*f.c.onObserverMessage(other, viewMessage(640, 0.5).dump()))["view_id"];
  ASSERT_NE(view, otherView);

  EXPECT_FALSE(f.c.onFrame(f.upload, frameBytes(view, 1)));
  ASSERT_EQ(one->frames().size(), 1u);
  ASSERT_EQ(two->frames().size(), 1u);
  EXPECT_EQ(one->frames()[0].get(), two->frames()[0].get()) << "one shared payload";
  EXPECT_EQ(*one->frames()[0], frameBytes(view, 1)) << "relayed as uploaded";
  EXPECT_TRUE(other->frames().empty());

  // Taken once, by whichever observer wrote it first.
  EXPECT_TRUE(f.upload->ofType("taken").empty());
  f.c.frameSent(two, 1);
  f.c.frameSent(one, 1);
  ASSERT_EQ(f.upload->ofType("taken").size(), 1u);
  EXPECT_EQ(f.upload->ofType("taken")[0]["view"], view);
  EXPECT_EQ(f.upload->ofType("taken")[0]["frame"], 1);

  // Frame 3 relayed while 2 waits in a slot: an observer writing 2 says 2 was taken, not 3.
  f.c.onFrame(f.upload, frameBytes(view, 2));
  f.c.onFrame(f.upload, frameBytes(view, 3));
  f.c.frameSent(one, 2);
  ASSERT_EQ(f.upload->ofType("taken").size(), 2u);
  EXPECT_EQ(f.upload->ofType("taken")[1]["frame"], 2);
  // A new renderer counts from 1 again and hears its frames taken.
  auto again = std::make_shared<RecordingSink>();
  ASSERT_TRUE(f.c.attach({WebSocketRoute::Kind::FrameUpload, f.s.id, f.viewer.id}, again));
  f.c.onFrame(again, frameBytes(view, 1));
  f.c.frameSent(one, 1);
  ASSERT_EQ(again->ofType("taken").size(), 1u);
  EXPECT_EQ(again->ofType("taken")[0]["frame"], 1);
  f.upload = again;

  // Not a frame: an error for the renderer, nothing relayed. A view nobody watches: dropped.
  const json error = json::parse(*f.c.onFrame(f.upload, "JPEG?"));
  EXPECT_NE(error["message"].get<std::string>().find("not a frame"), std::string::npos);
  const std::size_t relayed = one->frames().size();
  EXPECT_FALSE(f.c.onFrame(f.upload, frameBytes(999, 2)));
  EXPECT_EQ(one->frames().size(), relayed);
  // A frame observer's sink cannot upload.
  EXPECT_FALSE(f.c.onFrame(one, frameBytes(view, 3)));
  EXPECT_EQ(two->frames().size(), relayed);
}

TEST(Frames, OnePeerRendersAndItsDepartureIsAnnounced) {
  FramesFixture f;
  const Joined other = join(f.c, f.s, "viewer", 40003);
  const std::string target = "/api/v1/sessions/" + f.s.id + "/peers/" + std::to_string(f.viewer.id) + "/frames";
  EXPECT_TRUE(std::holds_alternative<WebSocketRoute>(f.c.authorizeWebSocket(makeRequest(verb::get, target, {}, f.viewer.token))));
  const auto wrongToken = f.c.authorizeWebSocket(makeRequest(verb::get, target, {}, other.token));
  ASSERT_TRUE(std::holds_alternative<Response>(wrongToken));
  EXPECT_EQ(std::get<Response>(wrongToken).result_int(), 403);
  ASSERT_TRUE(f.c.attach({WebSocketRoute::Kind::FrameUpload, f.s.id, f.viewer.id}, f.upload));
  const std::string otherTarget = "/api/v1/sessions/" + f.s.id + "/peers/" + std::to_string(other.id) + "/frames";
  const auto second = f.c.authorizeWebSocket(makeRequest(verb::get, otherTarget, {}, other.token));
  ASSERT_TRUE(std::holds_alternative<Response>(second));
  EXPECT_EQ(std::get<Response>(second).result_int(), 409);
  EXPECT_EQ(handle(f.c, makeRequest(verb::get, "/api/v1/sessions/" + f.s.id + "/frames")).result_int(), 426);

  auto observer = std::make_shared<RecordingSink>();
  ASSERT_TRUE(f.c.attach({WebSocketRoute::Kind::Frames, f.s.id}, observer));
  EXPECT_EQ(observer->ofType("hello").at(0)["renderer"], f.viewer.id);
  const Response left = handle(f.c, makeRequest(verb::delete_, "/api/v1/sessions/" + f.s.id + "/peers/" + std::to_string(f.viewer.id), {},
                                                f.viewer.token));
  EXPECT_EQ(left.result_int(), 204) << left.body();
  EXPECT_TRUE(f.upload->closed());
  EXPECT_EQ(observer->ofType("renderer").back()["peer"], nullptr);
  // Now the other viewer may render.
  EXPECT_TRUE(std::holds_alternative<WebSocketRoute>(f.c.authorizeWebSocket(makeRequest(verb::get, otherTarget, {}, other.token))));
}

// The scene names who renders: a peer of another role, or any peer of a scene nobody observes,
// is refused with what the scene says; a scene may have an actor render.
TEST(Frames, OnlyAPeerOfTheRoleTheSceneNamesRenders) {
  FramesFixture f;
  const Joined actor = join(f.c, f.s, "actor", 40003);
  const auto upgrade = [&](const Created& s, const Joined& p) {
    return f.c.authorizeWebSocket(makeRequest(verb::get, "/api/v1/sessions/" + s.id + "/peers/" + std::to_string(p.id) + "/frames", {}, p.token));
  };
  const auto refusal = [](const std::variant<WebSocketRoute, Response>& answer) {
    if (!std::holds_alternative<Response>(answer)) return std::string("accepted");
    const Response& r = std::get<Response>(answer);
    return std::to_string(r.result_int()) + " " + errorOf(r)["message"].get<std::string>();
  };
  EXPECT_EQ(refusal(upgrade(f.s, actor)),
            "409 peer " + std::to_string(actor.id) + " is an actor, and session " + f.s.id + "'s scene has a viewer render (scene.peers.renderer)");
  EXPECT_EQ(refusal(upgrade(f.s, f.viewer)), "accepted");

  const Created unobserved = createSession(f.c);
  const Joined viewer = join(f.c, unobserved, "viewer", 40004);
  EXPECT_EQ(refusal(upgrade(unobserved, viewer)),
            "409 session " + unobserved.id + "'s scene is not observed (scene.observe is false): nobody renders");

  json body = json::parse(sessionBody(2, 6, true));
  body["scene"]["peers"] = {{"expected", 2}, {"roles", {"actor", "actor"}}};  // no viewer: an actor renders by default
  const Response created = handle(f.c, makeRequest(verb::post, "/api/v1/sessions", body.dump()));
  ASSERT_EQ(created.result_int(), 201) << created.body();
  const Created actors{bodyOf(created)["session"]["id"], bodyOf(created)["owner_token"]};
  EXPECT_EQ(bodyOf(created)["session"]["scene"]["peers"]["renderer"], "actor");
  const Joined first = join(f.c, actors, "actor", 40005);
  EXPECT_EQ(refusal(upgrade(actors, first)), "accepted");
}

TEST(Frames, APickGoesToTheRendererAndBadOnesNameTheirField) {
  FramesFixture f;
  const std::string picks = "/api/v1/sessions/" + f.s.id + "/picks";
  const json pick = {{"view", {{"width", 320}, {"height", 240}}}, {"x", 160}, {"y", 120}, {"force_n", 2}, {"radius_m", 0.1}, {"duration_s", 0.5}};
  EXPECT_EQ(handle(f.c, makeRequest(verb::post, picks, pick.dump(), f.s.owner)).result_int(), 409) << "nobody renders";
  ASSERT_TRUE(f.c.attach({WebSocketRoute::Kind::FrameUpload, f.s.id, f.viewer.id}, f.upload));
  const Response r = handle(f.c, makeRequest(verb::post, picks, pick.dump(), f.s.owner));
  ASSERT_EQ(r.result_int(), 202) << r.body();
  EXPECT_EQ(bodyOf(r)["renderer"], f.viewer.id);
  const auto forwarded = f.upload->ofType("pick");
  ASSERT_EQ(forwarded.size(), 1u);
  EXPECT_EQ(forwarded[0]["pick"], bodyOf(r)["pick"]);
  EXPECT_EQ(forwarded[0]["x"], 160);
  EXPECT_EQ(forwarded[0]["view"]["width"], 320);
  for (const auto& [field, value] : std::vector<std::pair<std::string, json>>{
           {"x", 320}, {"y", -1}, {"force_n", "hard"}, {"duration_s", 0}, {"radius_m", -1}}) {
    json bad = pick;
    bad[field] = value;
    EXPECT_EQ(errorOf(handle(f.c, makeRequest(verb::post, picks, bad.dump(), f.s.owner)))["field"], field) << field;
  }
  json bad = pick;
  bad["view"]["camera"] = {{"fov_deg", 500}};
  EXPECT_EQ(errorOf(handle(f.c, makeRequest(verb::post, picks, bad.dump(), f.s.owner)))["field"], "view.camera.fov_deg");
  EXPECT_EQ(handle(f.c, makeRequest(verb::post, picks, pick.dump())).result_int(), 401);
  EXPECT_EQ(f.upload->ofType("pick").size(), 1u) << "refused picks go nowhere";
}

}  // namespace
}  // namespace membrane::api::test
