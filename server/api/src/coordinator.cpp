// The Coordinator's own methods: restoring the state from the store, handle() over the route
// table, and what server/http's timer and stop call. The WebSocket methods are websockets.cpp's.
#include "membrane/api/coordinator.hpp"

#include <algorithm>
#include <stdexcept>

#include "api_error.hpp"
#include "request_fields.hpp"
#include "routes.hpp"
#include "state.hpp"

namespace membrane::api {

using detail::ApiError;
using detail::json;
using detail::PeerId;
using detail::PeerState;
using detail::SessionState;
using detail::State;

namespace {

CoordinatorOptions checked(CoordinatorOptions options) {
  const Limits& l = options.limits;
  const auto refuse = [](const std::string& what) { throw std::invalid_argument("coordinator limits: " + what); };
  if (l.bodyBytes < 1024) refuse("the JSON body limit must be at least 1024 bytes, got " + std::to_string(l.bodyBytes));
  if (l.geometryBytes < 1024 || l.geometryBytes > kMaxGeometryUploadBytes) {
    refuse("the geometry limit must be from 1024 to " + std::to_string(kMaxGeometryUploadBytes) + " bytes, got " +
           std::to_string(l.geometryBytes));
  }
  if (l.level < protocol::kMinLevel || l.level > protocol::kMaxLevel) {
    refuse("the level limit must be from " + std::to_string(protocol::kMinLevel) + " to " +
           std::to_string(protocol::kMaxLevel) + ", got " + std::to_string(l.level));
  }
  if (l.sessions < 1 || l.peersPerSession < 1 || l.observersPerSession < 1) {
    refuse("the sessions, peers and observers limits must be at least 1");
  }
  if (l.sessionIdle.count() < 0) refuse("the idle session expiry must not be negative");
  return options;
}

}  // namespace

Coordinator::Coordinator(CoordinatorOptions options) : state_(std::make_unique<State>(checked(std::move(options)))) {
  State& st = *state_;
  const store::Snapshot snapshot = st.store.load();
  const Clock::time_point now = Clock::now();
  for (const store::SessionRecord& record : snapshot.sessions) {
    SessionState s;
    s.record = record;
    s.sceneJson = json::parse(record.sceneJson);
    s.scene = protocol::parseScene(s.sceneJson);
    s.hasGeometry = snapshot.sessionsWithGeometry.count(record.id) != 0;
    if (const auto seq = snapshot.lastEventSeq.find(record.id); seq != snapshot.lastEventSeq.end()) s.lastSeq = seq->second;
    s.lastActiveMs = record.createdAtMs;
    if (const auto t = snapshot.lastEventTimeMs.find(record.id); t != snapshot.lastEventTimeMs.end()) {
      s.lastActiveMs = std::max(s.lastActiveMs, t->second);
    }
    if (const auto plan = snapshot.partitionJson.find(record.id); plan != snapshot.partitionJson.end()) {
      s.plan = protocol::partitionPlanFromJson(json::parse(plan->second));
    }
    st.sessions.emplace(record.id, std::move(s));
  }
  for (const store::PeerRecord& record : snapshot.peers) {
    const auto found = st.sessions.find(record.sessionId);
    if (found == st.sessions.end()) continue;
    PeerState p;
    p.record = record;
    p.role = record.role == "viewer" ? protocol::PeerRole::Viewer : protocol::PeerRole::Actor;
    if (record.pointOfInterestJson) p.interest = detail::readInterest(json::parse(*record.pointOfInterestJson), "point_of_interest");
    if (record.statsJson) p.stats = json::parse(*record.statsJson);
    p.lastSeen = now;  // a restored peer gets one heartbeat timeout to come back
    found->second.peers.emplace(record.id, std::move(p));
  }
}

Coordinator::~Coordinator() = default;

ConnectionMetrics& Coordinator::connectionMetrics() { return state_->connections; }

const Limits& Coordinator::limits() const { return state_->options.limits; }

Reply Coordinator::handle(const Request& request) {
  State& st = *state_;
  std::unique_lock lock(st.mutex, std::defer_lock);
  std::string_view label = "invalid";
  Reply reply;
  try {
    reply = detail::dispatch(st, request, label, lock);
  } catch (const ApiError& error) {
    reply = errorResponse(error.status, error.code, error.what(), error.field, request.version(), request.keep_alive());
  } catch (const std::exception& error) {
    reply = errorResponse(500, "internal", std::string("the coordinator failed: ") + error.what(), {},
                          request.version(), request.keep_alive());
  }
  const unsigned status = std::visit([](const auto& response) { return response.result_int(); }, reply);
  // One lock for a locked route and its count in /metrics; the others take it for the count only.
  if (!lock.owns_lock()) lock.lock();
  ++st.requests[{std::string(label), std::string(request.method_string()), status}];
  return reply;
}

std::size_t Coordinator::expireSilentPeers(Clock::time_point now) {
  State& st = *state_;
  std::lock_guard lock(st.mutex);
  std::size_t dropped = 0;
  for (auto& [id, s] : st.sessions) {
    const auto timeout = std::chrono::duration<double>(s.record.heartbeatTimeoutSeconds);
    std::vector<PeerId> silent;
    for (const auto& [pid, p] : s.peers) {
      if (now - p.lastSeen > timeout) silent.push_back(pid);
    }
    for (PeerId pid : silent) {
      try {
        st.dropPeer(s, pid, "peer_timed_out", {});
        ++dropped;
      } catch (const std::exception&) {
        // The store failed: keep going with the other peers; this one is retried on the next tick.
      }
    }
  }
  return dropped;
}

std::size_t Coordinator::expireIdleSessions(std::int64_t now) {
  State& st = *state_;
  const std::int64_t idleMs = std::int64_t(st.options.limits.sessionIdle.count()) * 1000;
  if (idleMs == 0) return 0;
  if (now == 0) now = detail::nowMs();
  std::vector<std::string> expired;
  std::vector<std::shared_ptr<EventSink>> closing;
  {
    std::lock_guard lock(st.mutex);
    std::vector<std::string> idle;
    for (const auto& [id, s] : st.sessions) {
      if (s.peers.empty() && now - s.lastActiveMs >= idleMs) idle.push_back(id);
    }
    for (const std::string& id : idle) {
      try {
        const auto sinks = st.removeSession(st.sessions.at(id), "session_expired");
        closing.insert(closing.end(), sinks.begin(), sinks.end());
        expired.push_back(id);
        ++st.sessionsExpired;
      } catch (const std::exception&) {
        // The store failed: the session stays, and the next tick tries again.
      }
    }
  }
  for (const auto& sink : closing) sink->close();
  for (const std::string& id : expired) st.deleteGeometryOfRemoved(id);
  return expired.size();
}

void Coordinator::beginShutdown() {
  State& st = *state_;
  std::vector<std::shared_ptr<EventSink>> closing;
  {
    std::lock_guard lock(st.mutex);
    st.shuttingDown = true;
    for (auto& [id, s] : st.sessions) {
      const auto sinks = st.sinksOf(s);
      closing.insert(closing.end(), sinks.begin(), sinks.end());
    }
  }
  for (const auto& sink : closing) sink->close();
}

std::size_t Coordinator::saveHeard() {
  std::lock_guard lock(state_->mutex);
  try {
    return state_->saveHeard();
  } catch (const std::exception&) {
    return 0;  // the store failed; the peers stay unsaved and the next call tries again
  }
}

void Coordinator::flush() {
  std::lock_guard lock(state_->mutex);
  state_->saveHeard();
  state_->store.checkpoint();
}

}  // namespace membrane::api
