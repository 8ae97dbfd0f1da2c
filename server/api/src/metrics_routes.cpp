// /healthz (is it up, and how much does it hold) and /metrics (Prometheus' text format 0.0.4:
// sessions, peers, WebSocket clients, requests by route, events and what slow clients lost,
// frames relayed and dropped, sessions expired, refusals at each limit).
#include "routes.hpp"

#include <sstream>

#include "responses.hpp"

namespace membrane::api::detail {

namespace {

std::size_t peerCount(const State& state) {
  std::size_t peers = 0;
  for (const auto& [id, s] : state.sessions) peers += s.peers.size();
  return peers;
}

std::size_t viewCount(const State& state) {
  std::size_t views = 0;
  for (const auto& [id, s] : state.sessions) views += s.frames.views.size();
  return views;
}

}  // namespace

Reply healthz(State& state, const Call& call) {
  const double uptime = std::chrono::duration<double>(Clock::now() - state.started).count();
  return jsonResponse(call.request, 200,
                      {{"status", "ok"}, {"sessions", state.sessions.size()}, {"peers", peerCount(state)}, {"uptime_s", uptime}});
}

Reply metrics(State& state, const Call& call) {
  const ConnectionMetrics& connections = state.connections;
  std::ostringstream out;
  out << "# HELP membrane_sessions Sessions the coordinator holds.\n# TYPE membrane_sessions gauge\n"
      << "membrane_sessions " << state.sessions.size() << "\n"
      << "# HELP membrane_peers Peers joined, over all sessions.\n# TYPE membrane_peers gauge\n"
      << "membrane_peers " << peerCount(state) << "\n"
      << "# HELP membrane_websocket_clients Open WebSocket connections (event streams, peer control, frame observers and uploads).\n"
      << "# TYPE membrane_websocket_clients gauge\n"
      << "membrane_websocket_clients " << connections.webSocketClients.load() << "\n"
      << "# HELP membrane_http_requests_total HTTP requests by route, method and status.\n"
      << "# TYPE membrane_http_requests_total counter\n";
  for (const auto& [key, count] : state.requests) {
    out << "membrane_http_requests_total{route=\"" << std::get<0>(key) << "\",method=\"" << std::get<1>(key)
        << "\",status=\"" << std::get<2>(key) << "\"} " << count << "\n";
  }
  out << "# HELP membrane_events_total Session events published.\n# TYPE membrane_events_total counter\n"
      << "membrane_events_total " << state.eventsTotal << "\n"
      << "# HELP membrane_events_dropped_total Messages dropped from slow WebSocket clients' queues.\n"
      << "# TYPE membrane_events_dropped_total counter\n"
      << "membrane_events_dropped_total " << connections.eventsDropped.load() << "\n"
      << "# HELP membrane_relayed_bytes_total Bytes sent to WebSocket clients.\n"
      << "# TYPE membrane_relayed_bytes_total counter\n"
      << "membrane_relayed_bytes_total " << connections.bytesRelayed.load() << "\n"
      << "# HELP membrane_frames_relayed_total Frames written to observers.\n"
      << "# TYPE membrane_frames_relayed_total counter\n"
      << "membrane_frames_relayed_total " << connections.framesRelayed.load() << "\n"
      << "# HELP membrane_frames_dropped_total Frames replaced by a newer one before a slow observer took them.\n"
      << "# TYPE membrane_frames_dropped_total counter\n"
      << "membrane_frames_dropped_total " << connections.framesDropped.load() << "\n"
      << "# HELP membrane_frame_views Distinct views observers watch, over all sessions.\n"
      << "# TYPE membrane_frame_views gauge\n"
      << "membrane_frame_views " << viewCount(state) << "\n"
      << "# HELP membrane_sessions_expired_total Sessions deleted after Limits::sessionIdle without a peer or an event.\n"
      << "# TYPE membrane_sessions_expired_total counter\n"
      << "membrane_sessions_expired_total " << state.sessionsExpired << "\n"
      << "# HELP membrane_limit_refusals_total Requests and messages refused at a limit (membrane-coordinator --help lists them).\n"
      << "# TYPE membrane_limit_refusals_total counter\n";
  for (std::size_t i = 0; i < kLimitCount; ++i) {
    out << "membrane_limit_refusals_total{limit=\"" << limitName(Limit(i)) << "\"} " << connections.refusals[i].load() << "\n";
  }
  return bodyResponse(call.request, 200, "text/plain; version=0.0.4; charset=utf-8", out.str());
}

}  // namespace membrane::api::detail
