// Frames (issue 12, section 2): observers' frame streams (/sessions/{id}/frames), the rendering
// peer's upload connection (/sessions/{id}/peers/{peer}/frames), and picks (/sessions/{id}/picks).
//
// An observer asks for a view (size, quality, camera, tint); observers asking for equal views
// share one (one rendering, one payload). The renderer hears the set of views whenever it
// changes and draws each; every frame it uploads goes, as the same shared bytes, to each observer
// of its view, whose sink keeps only the newest frame not yet written. When an observer's sink
// has written a frame the renderer is told the view's frame was taken ({"type": "taken"}): it
// keeps at most a couple of frames of a view in flight, so the render rate follows the fastest
// observer of each view and nobody's memory grows.
#include <algorithm>

#include "api_error.hpp"
#include "auth.hpp"
#include "membrane/api/coordinator.hpp"
#include "membrane/protocol/frame.hpp"
#include "membrane/protocol/json_fields.hpp"
#include "request_fields.hpp"
#include "responses.hpp"
#include "routes.hpp"
#include "state.hpp"

namespace membrane::api {

namespace jf = protocol::json_fields;
using detail::fail;
using detail::json;
using detail::SessionState;
using detail::State;

static_assert(kMaxFrameUploadBytes == protocol::kMaxFrameBytes, "the upload's message limit is a frame's");

namespace detail {

namespace {

json rendererJson(const SessionState& s) { return s.frames.upload ? json(s.frames.renderer) : json(nullptr); }

std::string article(protocol::PeerRole role) { return role == protocol::PeerRole::Actor ? "an actor" : "a viewer"; }

}  // namespace

void State::announceViews(SessionState& s) {
  if (!s.frames.upload) return;
  json views = json::array();
  for (const auto& [id, v] : s.frames.views) views.push_back({{"id", id}, {"view", protocol::toJson(v.view)}});
  send(s.frames.upload, std::make_shared<const std::string>(jsonText(json{{"type", "views"}, {"views", views}})));
}

void State::announceRenderer(SessionState& s) {
  const auto message = std::make_shared<const std::string>(jsonText(json{{"type", "renderer"}, {"peer", rendererJson(s)}}));
  for (const auto& observer : s.frames.observers) send(observer, message);
}

void State::unwatch(SessionState& s, const EventSink* observer) {
  const auto watching = s.frames.watching.find(observer);
  if (watching == s.frames.watching.end() || watching->second == 0) return;
  const std::uint64_t id = watching->second;
  watching->second = 0;
  const auto view = s.frames.views.find(id);
  if (view == s.frames.views.end()) return;
  std::erase_if(view->second.observers, [&](const std::shared_ptr<EventSink>& o) { return o.get() == observer; });
  if (view->second.observers.empty()) {
    s.frames.views.erase(view);
    announceViews(s);
  }
}

std::vector<std::shared_ptr<EventSink>> State::sinksOf(const SessionState& s) const {
  std::vector<std::shared_ptr<EventSink>> out = s.observers;
  out.insert(out.end(), s.frames.observers.begin(), s.frames.observers.end());
  if (s.frames.upload) out.push_back(s.frames.upload);
  for (const auto& [pid, p] : s.peers) {
    if (p.control) out.push_back(p.control);
  }
  return out;
}

WebSocketRoute framesUpgrade(State& state, const Call& call) {
  const SessionState& s = state.session(call.param("id"));
  requireViewer(s, socketToken(call.request, call.target));
  state.checkObserverRoom(s);
  return WebSocketRoute{WebSocketRoute::Kind::Frames, s.record.id, 0, 0, false};
}

WebSocketRoute frameUploadUpgrade(State& state, const Call& call) {
  SessionState& s = state.session(call.param("id"));
  const PeerState& p = state.peer(s, call.param("peer"));
  requirePeersOwnToken(s, p.record.id, socketToken(call.request, call.target), "frame upload connection");
  if (!s.scene.observe) fail(409, "conflict", "session " + s.record.id + "'s scene is not observed (scene.observe is false): nobody renders");
  if (p.role != s.scene.peers.renderer) {
    fail(409, "conflict", "peer " + std::to_string(p.record.id) + " is " + article(p.role) + ", and session " + s.record.id +
                              "'s scene has " + article(s.scene.peers.renderer) + " render (scene.peers.renderer)");
  }
  if (s.frames.upload && s.frames.renderer != p.record.id) {
    fail(409, "conflict", "peer " + std::to_string(s.frames.renderer) + " already renders session " + s.record.id);
  }
  return WebSocketRoute{WebSocketRoute::Kind::FrameUpload, s.record.id, p.record.id, 0, false};
}

Reply upgradeRequired(State& state, const Call& call) {
  SessionState& s = state.session(call.param("id"));
  if (call.target.segments.size() > 5) state.peer(s, call.param("peer"));
  fail(426, "upgrade_required", "the frames route is a WebSocket: send Upgrade: websocket");
}

Reply pick(State& state, const Call& call) {
  SessionState& s = state.session(call.param("id"));
  authorize(s, bearer(call.request));
  const json body = parseBody(call.request, false);
  json forward;
  try {
    jf::ObjectReader object(body, "body");
    const protocol::View view = protocol::viewFromJson(object.required("view"), object.pathOf("view"));
    const double x = jf::readNumber(object.required("x"), object.pathOf("x"));
    const double y = jf::readNumber(object.required("y"), object.pathOf("y"));
    if (x < 0 || x >= view.width) jf::fieldError(object.pathOf("x"), "must be a pixel column of the view (0 <= x < " + std::to_string(view.width) + ")");
    if (y < 0 || y >= view.height) jf::fieldError(object.pathOf("y"), "must be a pixel row of the view (0 <= y < " + std::to_string(view.height) + ")");
    const double force = jf::readNumber(object.required("force_n"), object.pathOf("force_n"));
    double radius = 0;
    if (const json* r = object.optional("radius_m")) radius = jf::readPositive(*r, object.pathOf("radius_m"), false);
    const double duration = jf::readPositive(object.required("duration_s"), object.pathOf("duration_s"), true);
    object.finish();
    forward = {{"type", "pick"}, {"view", protocol::toJson(view)}, {"x", x}, {"y", y},
               {"force_n", force}, {"radius_m", radius}, {"duration_s", duration}};
  } catch (const jf::FieldError& fault) {
    failField(fault, "body");
  }
  if (!s.frames.upload) fail(409, "conflict", "nobody renders session " + s.record.id + ": a pick needs the rendering peer");
  const std::uint64_t id = s.frames.nextPick++;
  forward["pick"] = id;
  send(s.frames.upload, std::make_shared<const std::string>(jsonText(forward)));
  return jsonResponse(call.request, 202, {{"pick", id}, {"renderer", s.frames.renderer}});
}

}  // namespace detail

std::optional<std::string> Coordinator::onObserverMessage(const std::shared_ptr<EventSink>& sink, std::string_view text) {
  State& st = *state_;
  std::lock_guard lock(st.mutex);
  const auto found = st.sinks.find(sink.get());
  if (found == st.sinks.end() || found->second.kind != WebSocketRoute::Kind::Frames) return std::nullopt;
  const auto session = st.sessions.find(found->second.sessionId);
  if (session == st.sessions.end()) return std::nullopt;
  SessionState& s = session->second;
  try {
    const json message = json::parse(text);
    jf::ObjectReader object(message, "message");
    const std::size_t type = jf::readChoice(object.required("type"), object.pathOf("type"), "message type", {"view", "pause"});
    if (type == 1) {
      object.finish();
      st.unwatch(s, sink.get());
      return jsonText(json{{"type", "paused"}});
    }
    const protocol::View view = protocol::viewFromJson(object.required("view"), object.pathOf("view"));
    object.finish();
    std::uint64_t& watching = s.frames.watching[sink.get()];
    if (watching != 0) {
      const auto current = s.frames.views.find(watching);
      if (current != s.frames.views.end() && current->second.view == view) {
        return jsonText(json{{"type", "view"}, {"view_id", watching}, {"renderer", detail::rendererJson(s)}});
      }
      st.unwatch(s, sink.get());
    }
    auto same = std::find_if(s.frames.views.begin(), s.frames.views.end(), [&](const auto& v) { return v.second.view == view; });
    if (same == s.frames.views.end()) {
      same = s.frames.views.emplace(s.frames.nextViewId++, detail::ObservedView{view, {}, 0, 0}).first;
      same->second.observers.push_back(sink);
      s.frames.watching[sink.get()] = same->first;
      st.announceViews(s);
    } else {
      same->second.observers.push_back(sink);
      s.frames.watching[sink.get()] = same->first;
    }
    return jsonText(json{{"type", "view"}, {"view_id", same->first}, {"renderer", detail::rendererJson(s)}});
  } catch (const json::exception& error) {  // parse_error, and out_of_range for a number past a double
    return jsonText(json{{"type", "error"}, {"message", std::string("not JSON: ") + error.what()}});
  } catch (const jf::FieldError& fault) {
    return jsonText(json{{"type", "error"}, {"field", fault.path()}, {"message", fault.what()}});
  } catch (const std::exception& error) {
    return jsonText(json{{"type", "error"}, {"message", std::string("the coordinator failed: ") + error.what()}});
  }
}

std::optional<std::string> Coordinator::onFrame(const std::shared_ptr<EventSink>& sink, std::string bytes) {
  State& st = *state_;
  // Decoded outside the lock: the metadata is all the coordinator reads of a frame.
  const protocol::DecodedFrame decoded =
      protocol::decodeFrame(std::span(reinterpret_cast<const std::byte*>(bytes.data()), bytes.size()));
  if (!decoded.meta) return jsonText(json{{"type", "error"}, {"message", decoded.error}});
  const auto payload = std::make_shared<const std::string>(std::move(bytes));
  std::lock_guard lock(st.mutex);
  const auto found = st.sinks.find(sink.get());
  if (found == st.sinks.end() || found->second.kind != WebSocketRoute::Kind::FrameUpload) return std::nullopt;
  const auto session = st.sessions.find(found->second.sessionId);
  if (session == st.sessions.end()) return std::nullopt;
  auto& views = session->second.frames.views;
  const auto view = views.find(decoded.meta->view);
  // A frame of a view nobody watches any more (it changed while the frame was drawn): dropped.
  if (view == views.end()) return std::nullopt;
  view->second.lastFrame = decoded.meta->frame;
  for (const auto& observer : view->second.observers) observer->deliverFrame(payload, decoded.meta->frame);
  return std::nullopt;
}

void Coordinator::frameSent(const std::shared_ptr<EventSink>& sink, std::uint64_t number) {
  State& st = *state_;
  std::lock_guard lock(st.mutex);
  const auto found = st.sinks.find(sink.get());
  if (found == st.sinks.end() || found->second.kind != WebSocketRoute::Kind::Frames) return;
  const auto session = st.sessions.find(found->second.sessionId);
  if (session == st.sessions.end()) return;
  detail::FrameRelay& relay = session->second.frames;
  const auto watching = relay.watching.find(sink.get());
  if (watching == relay.watching.end() || watching->second == 0) return;
  const auto view = relay.views.find(watching->second);
  // The frame written, not the newest relayed: one may wait in the sink's slot still.
  if (view == relay.views.end() || number <= view->second.lastTaken || number > view->second.lastFrame) return;
  view->second.lastTaken = number;
  detail::send(relay.upload, std::make_shared<const std::string>(
                                 jsonText(json{{"type", "taken"}, {"view", view->first}, {"frame", view->second.lastTaken}})));
}

}  // namespace membrane::api
