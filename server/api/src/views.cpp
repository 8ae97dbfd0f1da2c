#include "views.hpp"

#include <cstdio>
#include <ctime>

namespace membrane::api::detail {

std::string formatTime(std::int64_t ms) {
  const std::time_t seconds = std::time_t(ms / 1000);
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char text[40];
  const std::size_t n = std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%S", &utc);
  char millis[8];
  std::snprintf(millis, sizeof millis, ".%03dZ", int(ms % 1000));
  return std::string(text, n) + millis;
}

json interestJson(const std::optional<planner::PointOfInterest>& interest) {
  if (!interest) return nullptr;
  return {{"level", interest->level}, {"face", interest->face}};
}

json peerJson(const PeerState& p) {
  return {{"id", p.record.id},
          {"role", p.record.role},
          {"endpoint", p.record.endpoint},
          {"joined_at", formatTime(p.record.joinedAtMs)},
          {"last_seen_at", formatTime(p.record.lastSeenAtMs)},
          {"connected", p.control != nullptr},
          {"point_of_interest", interestJson(p.interest)},
          {"stats", p.stats}};
}

json summaryJson(const SessionState& s) {
  return {{"id", s.record.id},
          {"name", s.record.name},
          {"created_at", formatTime(s.record.createdAtMs)},
          {"peer_count", s.peers.size()},
          {"has_geometry", s.hasGeometry},
          {"private", s.record.viewerTokenHash.has_value()}};
}

json listedJson(const SessionState& s) {
  json out = summaryJson(s);
  // The list answers anyone: a private session shows that it exists, not what it is.
  if (s.record.viewerTokenHash) out["name"] = nullptr;
  return out;
}

json sessionJson(const SessionState& s) {
  json peers = json::array();
  for (const auto& [id, p] : s.peers) peers.push_back(peerJson(p));
  return {{"id", s.record.id},
          {"name", s.record.name},
          {"created_at", formatTime(s.record.createdAtMs)},
          {"heartbeat_timeout_s", s.record.heartbeatTimeoutSeconds},
          {"private", s.record.viewerTokenHash.has_value()},
          {"scene", s.sceneJson},
          {"has_geometry", s.hasGeometry},
          {"peers", peers},
          {"partition_version", s.plan.version}};
}

json planSummary(const protocol::PartitionPlan& plan) {
  json summary = protocol::toJson(plan);
  summary.erase("owners");
  return summary;
}

}  // namespace membrane::api::detail
