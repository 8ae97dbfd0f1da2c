// /api/v1/sessions/{id}/peers...: peers join (with the owner's token) and get their kit, leave,
// heartbeat over HTTP, and open their control WebSocket (the upgrade's check is here too).
#include "routes.hpp"

#include <limits>

#include <boost/beast/http/field.hpp>

#include "api_error.hpp"
#include "auth.hpp"
#include "membrane/api/tokens.hpp"
#include "membrane/protocol/json_fields.hpp"
#include "request_fields.hpp"
#include "responses.hpp"
#include "views.hpp"

namespace membrane::api::detail {

namespace http = boost::beast::http;
namespace jf = protocol::json_fields;

Reply joinPeer(State& state, const Call& call) {
  SessionState& s = state.session(call.param("id"));
  requireOwner(authorize(s, bearer(call.request)), "joining a session");
  const json body = parseBody(call.request, false);
  PeerState p;
  try {
    jf::ObjectReader object(body, "body");
    p.role = jf::readChoice(object.required("role"), object.pathOf("role"), "role", {"actor", "viewer"}) == 0
                 ? protocol::PeerRole::Actor
                 : protocol::PeerRole::Viewer;
    p.record.endpoint = readEndpoint(object.required("endpoint"), object.pathOf("endpoint"));
    if (const json* poi = object.optional("point_of_interest"); poi && !poi->is_null()) {
      if (p.role != protocol::PeerRole::Actor) {
        jf::fieldError(object.pathOf("point_of_interest"), "only actors have a point of interest");
      }
      p.interest = readInterest(*poi, object.pathOf("point_of_interest"));
    }
    object.finish();
  } catch (const jf::FieldError& fault) {
    failField(fault, "body");
  }
  if (const std::size_t limit = state.options.limits.peersPerSession; s.peers.size() >= limit) {
    state.atLimit(Limit::Peers, 409, "limit_reached",
                  "session " + s.record.id + " has " + std::to_string(limit) + " peers, its limit (--max-peers)");
  }
  for (const auto& [id, other] : s.peers) {
    if (other.record.endpoint == p.record.endpoint) {
      fail(409, "conflict", "peer " + std::to_string(id) + " already uses the endpoint " + p.record.endpoint, "endpoint");
    }
  }
  const std::string token = randomHex32();
  const PeerId id = s.record.nextPeerId++;
  p.record.sessionId = s.record.id;
  p.record.id = id;
  p.record.role = std::string(protocol::toString(p.role));
  p.record.tokenHash = tokenHash(token);
  if (p.interest) p.record.pointOfInterestJson = jsonText(interestJson(p.interest));
  p.record.joinedAtMs = p.record.lastSeenAtMs = nowMs();
  p.lastSeen = Clock::now();
  json others = json::array();
  for (const auto& [oid, other] : s.peers) others.push_back(peerJson(other));
  PeerState& joined = s.peers.emplace(id, std::move(p)).first->second;
  try {
    state.store.transaction([&] {
      state.store.putPeer(joined.record);
      state.store.putSession(s.record);
      state.publish(s, "peer_joined", {{"peer", peerJson(joined)}});
      if (joined.role == protocol::PeerRole::Actor) state.replan(s);
    });
  } catch (...) {
    s.peers.erase(id);
    throw;
  }
  Response response = jsonResponse(call.request, 201,
                                   {{"peer", peerJson(joined)},
                                    {"peer_token", token},
                                    {"session_key", s.record.sessionKey},
                                    {"peers", others},
                                    {"partition", protocol::toJson(s.plan)}});
  response.set(http::field::location, "/api/v1/sessions/" + s.record.id + "/peers/" + std::to_string(id));
  return response;
}

Reply leavePeer(State& state, const Call& call) {
  SessionState& s = state.session(call.param("id"));
  const PeerState& p = state.peer(s, call.param("peer"));
  const Caller caller = authorize(s, bearer(call.request));
  if (!caller.owner && caller.peer != p.record.id) fail(403, "forbidden", "a peer may only remove itself");
  state.dropPeer(s, p.record.id, "peer_left", "left");
  return emptyResponse(call.request, 204);
}

Reply heartbeat(State& state, const Call& call) {
  SessionState& s = state.session(call.param("id"));
  PeerState& p = state.peer(s, call.param("peer"));
  const Caller caller = authorize(s, bearer(call.request));
  if (caller.peer != p.record.id) fail(403, "forbidden", "a heartbeat needs the peer's own token");
  const json body = parseBody(call.request, true);
  std::optional<json> stats;
  try {
    jf::ObjectReader object(body, "body");
    if (const json* v = object.optional("stats"); v && !v->is_null()) stats = readStats(*v, object.pathOf("stats"));
    object.finish();
  } catch (const jf::FieldError& fault) {
    failField(fault, "body");
  }
  state.heard(s, p, stats ? &*stats : nullptr);
  return jsonResponse(call.request, 200,
                      {{"partition_version", s.plan.version}, {"heartbeat_timeout_s", s.record.heartbeatTimeoutSeconds}});
}

Reply controlWithoutUpgrade(State& state, const Call& call) {
  SessionState& s = state.session(call.param("id"));
  state.peer(s, call.param("peer"));
  fail(426, "upgrade_required", "the control route is a WebSocket: send Upgrade: websocket");
}

WebSocketRoute controlUpgrade(State& state, const Call& call) {
  SessionState& s = state.session(call.param("id"));
  const PeerState& p = state.peer(s, call.param("peer"));
  requirePeersOwnToken(s, p.record.id, socketToken(call.request, call.target), "control connection");
  return WebSocketRoute{WebSocketRoute::Kind::Control, s.record.id, p.record.id, 0, false};
}

}  // namespace membrane::api::detail
