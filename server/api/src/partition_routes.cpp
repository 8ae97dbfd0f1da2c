// /api/v1/sessions/{id}/partition: the session's plan, and an actor's request for a new one
// with a new point of interest (the owner may move anyone's).
#include "routes.hpp"

#include <limits>

#include "api_error.hpp"
#include "auth.hpp"
#include "membrane/protocol/json_fields.hpp"
#include "request_fields.hpp"
#include "responses.hpp"
#include "views.hpp"

namespace membrane::api::detail {

namespace jf = protocol::json_fields;

Reply getPartition(State& state, const Call& call) {
  const SessionState& s = state.session(call.param("id"));
  requireViewer(s, bearer(call.request));
  return jsonResponse(call.request, 200, protocol::toJson(s.plan));
}

Reply requestPartition(State& state, const Call& call) {
  SessionState& s = state.session(call.param("id"));
  const Caller caller = authorize(s, bearer(call.request));
  const json body = parseBody(call.request, false);
  PeerId peerId = 0;
  planner::PointOfInterest interest;
  try {
    jf::ObjectReader object(body, "body");
    peerId = PeerId(jf::readInteger(object.required("peer_id"), object.pathOf("peer_id"), 1, std::numeric_limits<PeerId>::max()));
    interest = readInterest(object.required("point_of_interest"), object.pathOf("point_of_interest"));
    object.finish();
  } catch (const jf::FieldError& fault) {
    failField(fault, "body");
  }
  PeerState& p = state.peer(s, std::to_string(peerId));
  if (!caller.owner && caller.peer != peerId) fail(403, "forbidden", "a peer may only move its own point of interest");
  if (p.role != protocol::PeerRole::Actor) {
    fail(409, "conflict", "peer " + std::to_string(peerId) + " is a viewer: viewers own no tiles", "peer_id");
  }
  p.interest = interest;
  p.record.pointOfInterestJson = jsonText(interestJson(interest));
  if (caller.peer == peerId) {
    p.lastSeen = Clock::now();
    p.record.lastSeenAtMs = nowMs();
  }
  state.store.transaction([&] {
    state.store.putPeer(p.record);
    state.replan(s);
  });
  p.unsaved = false;  // the whole record, last_seen_at and stats included, is written
  return jsonResponse(call.request, 200, protocol::toJson(s.plan));
}

}  // namespace membrane::api::detail
