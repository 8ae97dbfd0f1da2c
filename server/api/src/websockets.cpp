// The coordinator's WebSockets: which upgrade requests may proceed (the route table's upgrade
// handlers), attaching and detaching connections, and what peers send on their control
// connection.
#include "membrane/api/coordinator.hpp"

#include "api_error.hpp"
#include "membrane/api/request_target.hpp"
#include "membrane/protocol/json_fields.hpp"
#include "request_fields.hpp"
#include "routes.hpp"
#include "state.hpp"
#include "responses.hpp"

namespace membrane::api {

namespace jf = protocol::json_fields;
using detail::ApiError;
using detail::fail;
using detail::json;
using detail::PeerState;
using detail::SessionState;
using detail::State;

std::variant<WebSocketRoute, Response> Coordinator::authorizeWebSocket(const Request& request) {
  State& st = *state_;
  try {
    const std::optional<RequestTarget> target = parseTarget(request.target());
    if (!target) fail(400, "invalid_target", "the request target is not an absolute path with valid escapes");
    std::optional<detail::RouteMatch> match = detail::matchRoute(*target);
    if (!match || !match->route.upgrade) fail(404, "not_found", "no WebSocket route " + target->path);
    std::lock_guard lock(st.mutex);
    return match->route.upgrade(st, detail::Call{request, *target, std::move(match->params)});
  } catch (const ApiError& error) {
    return errorResponse(error.status, error.code, error.what(), error.field, request.version(), false);
  } catch (const std::exception& error) {
    return errorResponse(500, "internal", std::string("the coordinator failed: ") + error.what(), {}, request.version(), false);
  }
}

bool Coordinator::attach(const WebSocketRoute& route, const std::shared_ptr<EventSink>& sink) {
  State& st = *state_;
  std::lock_guard lock(st.mutex);
  if (st.shuttingDown) return false;
  const auto found = st.sessions.find(route.sessionId);
  if (found == st.sessions.end()) return false;
  SessionState& s = found->second;
  const bool observer = route.kind == WebSocketRoute::Kind::Events || route.kind == WebSocketRoute::Kind::Frames;
  if (observer && !st.hasObserverRoom(s)) {
    st.connections.refused(Limit::Observers);  // others took the room since its upgrade was allowed
    return false;
  }
  if (route.kind == WebSocketRoute::Kind::Events) {
    st.sinks[sink.get()] = {route.kind, s.record.id, 0};
    s.observers.push_back(sink);
    sink->deliver(std::make_shared<const std::string>(
        jsonText(json{{"type", "hello"}, {"session", s.record.id}, {"last_seq", s.lastSeq}})));
    if (route.replay) {
      for (const store::EventRecord& e : st.store.events(s.record.id, route.replayAfter, 1000)) {
        sink->deliver(std::make_shared<const std::string>(e.json));
      }
    }
    return true;
  }
  if (route.kind == WebSocketRoute::Kind::Frames) {
    st.sinks[sink.get()] = {route.kind, s.record.id, 0};
    s.frames.observers.push_back(sink);
    s.frames.watching[sink.get()] = 0;
    sink->deliver(std::make_shared<const std::string>(
        jsonText(json{{"type", "hello"}, {"session", s.record.id}, {"renderer", s.frames.upload ? json(s.frames.renderer) : json(nullptr)}})));
    return true;
  }
  const auto peer = s.peers.find(route.peerId);
  if (peer == s.peers.end()) return false;
  if (route.kind == WebSocketRoute::Kind::FrameUpload) {
    if (s.frames.upload && s.frames.renderer != route.peerId) return false;  // another peer renders
    std::shared_ptr<EventSink> previous = std::move(s.frames.upload);
    if (previous) st.sinks.erase(previous.get());
    s.frames.upload = sink;
    s.frames.renderer = route.peerId;
    // A renderer counts its frames from 1: what the last one drew says nothing of its frames.
    for (auto& [id, view] : s.frames.views) view.lastFrame = view.lastTaken = 0;
    st.sinks[sink.get()] = {route.kind, s.record.id, route.peerId};
    st.announceViews(s);  // the views watched now, possibly none
    if (!previous) st.announceRenderer(s);
    if (previous) previous->close();
    return true;
  }
  PeerState& p = peer->second;
  std::shared_ptr<EventSink> previous = std::move(p.control);
  if (previous) st.sinks.erase(previous.get());
  p.control = sink;
  s.body.reset();
  p.lastSeen = Clock::now();
  p.record.lastSeenAtMs = detail::nowMs();
  p.unsaved = true;
  st.sinks[sink.get()] = {route.kind, s.record.id, p.record.id};
  sink->deliver(std::make_shared<const std::string>(
      jsonText(json{{"type", "hello"}, {"peer_id", p.record.id}, {"partition", protocol::toJson(s.plan)}})));
  if (previous) previous->close();
  return true;
}

void Coordinator::detach(const std::shared_ptr<EventSink>& sink) {
  State& st = *state_;
  std::lock_guard lock(st.mutex);
  const auto found = st.sinks.find(sink.get());
  if (found == st.sinks.end()) return;
  const detail::SinkInfo info = found->second;
  st.sinks.erase(found);
  const auto s = st.sessions.find(info.sessionId);
  if (s == st.sessions.end()) return;
  if (info.kind == WebSocketRoute::Kind::Events) {
    std::erase(s->second.observers, sink);
    return;
  }
  if (info.kind == WebSocketRoute::Kind::Frames) {
    st.unwatch(s->second, sink.get());
    s->second.frames.watching.erase(sink.get());
    std::erase(s->second.frames.observers, sink);
    return;
  }
  if (info.kind == WebSocketRoute::Kind::FrameUpload) {
    if (s->second.frames.upload != sink) return;
    s->second.frames.upload.reset();
    s->second.frames.renderer = 0;
    st.announceRenderer(s->second);
    return;
  }
  const auto p = s->second.peers.find(info.peerId);
  if (p == s->second.peers.end() || p->second.control != sink) return;
  if (st.shuttingDown) {
    p->second.control.reset();
    s->second.body.reset();
    return;
  }
  try {
    st.dropPeer(s->second, info.peerId, "peer_left", "disconnected");
  } catch (const std::exception&) {
    // The store failed; the peer is gone from memory and will be restored on restart, then time out.
  }
}

std::optional<std::string> Coordinator::onControlMessage(const std::shared_ptr<EventSink>& sink, std::string_view text) {
  State& st = *state_;
  std::lock_guard lock(st.mutex);
  const auto found = st.sinks.find(sink.get());
  if (found == st.sinks.end() || found->second.kind != WebSocketRoute::Kind::Control) return std::nullopt;
  const auto s = st.sessions.find(found->second.sessionId);
  if (s == st.sessions.end()) return std::nullopt;
  const auto p = s->second.peers.find(found->second.peerId);
  if (p == s->second.peers.end()) return std::nullopt;
  try {
    const json message = json::parse(text);
    jf::ObjectReader object(message, "message");
    jf::readChoice(object.required("type"), object.pathOf("type"), "message type", {"heartbeat"});
    std::optional<json> stats;
    if (const json* v = object.optional("stats"); v && !v->is_null()) stats = detail::readStats(*v, object.pathOf("stats"));
    object.finish();
    st.heard(s->second, p->second, stats ? &*stats : nullptr);
    return std::nullopt;
  } catch (const json::exception& error) {  // parse_error, and out_of_range for a number past a double
    return jsonText(json{{"type", "error"}, {"message", std::string("not JSON: ") + error.what()}});
  } catch (const jf::FieldError& fault) {
    return jsonText(json{{"type", "error"}, {"message", fault.what()}});
  } catch (const std::exception& error) {
    return jsonText(json{{"type", "error"}, {"message", std::string("the coordinator failed: ") + error.what()}});
  }
}

}  // namespace membrane::api
