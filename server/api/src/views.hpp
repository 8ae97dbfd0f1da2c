#pragma once
// Private to server/api: the JSON the API shows of sessions, peers, points of interest and
// plans (openapi.yaml's Session, SessionSummary, Peer and PartitionSummary), and its times.

#include <cstdint>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "membrane/planner/partition_planner.hpp"
#include "membrane/protocol/partition.hpp"
#include "state.hpp"

namespace membrane::api::detail {

/// RFC 3339 UTC with milliseconds: "2026-12-13T17:40:00.123Z".
std::string formatTime(std::int64_t ms);

json interestJson(const std::optional<planner::PointOfInterest>& interest);
json peerJson(const PeerState& p);
json summaryJson(const SessionState& s);
/// summaryJson as the session list shows it to anyone: a private session's name is null.
json listedJson(const SessionState& s);
json sessionJson(const SessionState& s);
/// A plan without its owners (events carry this; the partition route gives the whole plan).
json planSummary(const protocol::PartitionPlan& plan);

}  // namespace membrane::api::detail
