#include "state.hpp"

#include <chrono>

#include "api_error.hpp"
#include "request_fields.hpp"
#include "views.hpp"
#include "responses.hpp"

namespace membrane::api::detail {

std::int64_t nowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

void send(const std::shared_ptr<EventSink>& sink, const std::shared_ptr<const std::string>& message) {
  if (sink) sink->deliver(message);
}

void State::atLimit(Limit limit, unsigned status, std::string code, const std::string& message, std::string field) {
  connections.refused(limit);
  fail(status, std::move(code), message, std::move(field));
}

bool State::hasObserverRoom(const SessionState& s) const {
  return s.observers.size() + s.frames.observers.size() < options.limits.observersPerSession;
}

void State::checkObserverRoom(const SessionState& s) {
  if (!hasObserverRoom(s)) {
    atLimit(Limit::Observers, 409, "limit_reached",
            "session " + s.record.id + " has " + std::to_string(options.limits.observersPerSession) +
                " observers (event and frame streams), its limit (--max-observers)");
  }
}

const planner::PartitionPlanner& State::plannerFor(int level) {
  auto& slot = planners[level];
  if (!slot) slot = std::make_unique<planner::PartitionPlanner>(level);
  return *slot;
}

SessionState& State::session(const std::string& id) {
  const auto found = isHex(id, 16) ? sessions.find(id) : sessions.end();
  if (found == sessions.end()) fail(404, "not_found", "no session " + id);
  return found->second;
}

PeerState& State::peer(SessionState& s, const std::string& idText) {
  const auto id = parseDecimal<PeerId>(idText);
  const auto found = id ? s.peers.find(*id) : s.peers.end();
  if (found == s.peers.end()) fail(404, "not_found", "no peer " + idText + " in session " + s.record.id);
  return found->second;
}

void State::publish(SessionState& s, std::string_view type, json fields, bool logged) {
  s.body.reset();
  json event = {{"seq", ++s.lastSeq}, {"time", formatTime(nowMs())}, {"type", type}};
  for (auto& [key, value] : fields.items()) event[key] = std::move(value);
  auto text = std::make_shared<const std::string>(event.dump(-1, ' ', false, json::error_handler_t::replace));
  if (logged) {
    const std::int64_t now = nowMs();
    store.appendEvent({s.record.id, s.lastSeq, now, std::string(type), *text});
    s.lastActiveMs = now;
  }
  ++eventsTotal;
  for (const auto& sink : s.observers) send(sink, text);
  for (const auto& [id, p] : s.peers) send(p.control, text);
}

void State::replan(SessionState& s) {
  std::vector<PeerId> actors;
  std::vector<planner::PointOfInterest> interests;
  const int level = s.scene.levels.physics;
  const std::uint64_t faces = 4 * (std::uint64_t(1) << (2 * level));
  for (const auto& [id, p] : s.peers) {
    if (p.role != protocol::PeerRole::Actor) continue;
    actors.push_back(id);
    // An actor that named no point gets one spread over the surface by its id (Knuth's hash).
    interests.push_back(p.interest.value_or(
        planner::PointOfInterest{level, protocol::FaceId((std::uint64_t(id) * 2654435761u) % faces)}));
  }
  protocol::PartitionPlan plan = plannerFor(level).plan(actors, interests);
  plan.version = ++s.record.partitionVersion;
  s.plan = std::move(plan);
  store.putPartition(s.record.id, s.plan.version, jsonText(protocol::toJson(s.plan)));
  store.putSession(s.record);
  publish(s, "partition_changed", {{"partition", planSummary(s.plan)}});
  auto message = std::make_shared<const std::string>(jsonText(json{{"type", "partition"}, {"partition", protocol::toJson(s.plan)}}));
  for (const auto& [id, p] : s.peers) send(p.control, message);
}

void State::dropPeer(SessionState& s, PeerId id, std::string_view eventType, std::string_view reason) {
  const auto found = s.peers.find(id);
  if (found == s.peers.end()) return;
  const bool actor = found->second.role == protocol::PeerRole::Actor;
  std::shared_ptr<EventSink> control = std::move(found->second.control);
  if (control) sinks.erase(control.get());
  std::shared_ptr<EventSink> upload;  // the frames it rendered stop with it
  if (s.frames.upload && s.frames.renderer == id) {
    upload = std::move(s.frames.upload);
    sinks.erase(upload.get());
    s.frames.renderer = 0;
    announceRenderer(s);
  }
  s.peers.erase(found);
  store.transaction([&] {
    store.deletePeer(s.record.id, id);
    json fields = {{"peer_id", id}};
    if (!reason.empty()) fields["reason"] = reason;
    publish(s, eventType, fields);
    if (actor) replan(s);
  });
  if (control) control->close();
  if (upload) upload->close();
}

std::vector<std::shared_ptr<EventSink>> State::removeSession(SessionState& s, std::string_view eventType) {
  const std::string id = s.record.id;
  store.deleteSession(id);  // first: a store that fails leaves the session as it was
  publish(s, eventType, json::object(), false);
  std::vector<std::shared_ptr<EventSink>> closing = sinksOf(s);
  for (const auto& sink : closing) sinks.erase(sink.get());
  sessions.erase(id);
  return closing;
}

void State::deleteGeometryOfRemoved(const std::string& id) noexcept {
  try {
    store.deleteGeometry(id);
  } catch (const std::exception&) {
    // Dropped at the next start (Store::load).
  }
}

void State::heard(SessionState& s, PeerState& p, const json* stats) {
  s.body.reset();
  p.lastSeen = Clock::now();
  p.record.lastSeenAtMs = nowMs();
  if (stats) {
    p.stats = *stats;
    p.record.statsJson = jsonText(*stats);
  }
  p.unsaved = true;  // written by saveHeard(): last_seen_at and stats survive a restart too
  if (stats) publish(s, "stats", {{"peer_id", p.record.id}, {"stats", *stats}}, false);
}

std::size_t State::saveHeard() {
  std::vector<PeerState*> heard;
  for (auto& [id, s] : sessions) {
    for (auto& [pid, p] : s.peers) {
      if (p.unsaved) heard.push_back(&p);
    }
  }
  if (heard.empty()) return 0;
  store.transaction([&] {
    for (const PeerState* p : heard) store.putPeer(p->record);
  });
  for (PeerState* p : heard) p->unsaved = false;
  return heard.size();
}

}  // namespace membrane::api::detail
