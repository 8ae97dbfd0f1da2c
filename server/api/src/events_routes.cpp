// /api/v1/sessions/{id}/events: the session's logged events (?after=SEQ&limit=N), and the
// upgrade's check for the live stream (?after=SEQ replays the log first).
#include "routes.hpp"

#include "api_error.hpp"
#include "auth.hpp"
#include "request_fields.hpp"
#include "responses.hpp"

namespace membrane::api::detail {

Reply eventLog(State& state, const Call& call) {
  const SessionState& s = state.session(call.param("id"));
  requireViewer(s, bearer(call.request));
  const std::uint64_t after = readAfter(call.target).value_or(0);
  std::size_t limit = 1000;
  if (const auto l = call.target.query.find("limit"); l != call.target.query.end()) {
    const auto v = parseDecimal(l->second);
    if (!v || *v < 1 || *v > 10000) fail(400, "invalid_field", "limit: must be an integer from 1 to 10000, got \"" + l->second + "\"", "limit");
    limit = std::size_t(*v);
  }
  json events = json::array();
  for (const store::EventRecord& e : state.store.events(s.record.id, after, limit)) events.push_back(json::parse(e.json));
  return jsonResponse(call.request, 200, {{"events", events}});
}

WebSocketRoute eventsUpgrade(State& state, const Call& call) {
  WebSocketRoute route;
  route.kind = WebSocketRoute::Kind::Events;
  const SessionState& s = state.session(call.param("id"));
  requireViewer(s, socketToken(call.request, call.target));
  state.checkObserverRoom(s);
  route.sessionId = s.record.id;
  if (const std::optional<std::uint64_t> after = readAfter(call.target)) {
    route.replay = true;
    route.replayAfter = *after;
  }
  return route;
}

}  // namespace membrane::api::detail
