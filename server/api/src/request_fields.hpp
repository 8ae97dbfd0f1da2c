#pragma once
// Private to server/api: reading what a request carries. Bodies, ids and query parameters fail
// as ApiError (api_error.hpp); the field readers below are json_fields readers and fail with a
// json_fields::FieldError that the route turns into its 400 with failField().

#include <charconv>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "membrane/api/coordinator.hpp"
#include "membrane/api/request_target.hpp"
#include "membrane/planner/partition_planner.hpp"

namespace membrane::api::detail {

using json = nlohmann::json;

/// Exactly `length` lowercase hex digits (session ids).
bool isHex(std::string_view text, std::size_t length);

/// A whole text of decimal digits (no sign, no spaces) that fits the type: ids, counts.
template <class Unsigned = std::uint64_t>
std::optional<Unsigned> parseDecimal(std::string_view text) {
  Unsigned value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return value;
}

/// The JSON body of a request; {} when empty and allowed. 400 invalid_json, 415 for a type that is not JSON.
json parseBody(const Request& request, bool allowEmpty);

/// ?after=SEQ of the event routes (the log and the WebSocket's replay): nullopt when absent,
/// 400 naming "after" unless a decimal integer >= 0.
std::optional<std::uint64_t> readAfter(const RequestTarget& target);

/// A peer's endpoint: protocol::parseEndpoint's host:port with a port 1..65535 (where others
/// send to it); the text as given.
std::string readEndpoint(const json& value, const std::string& path);
/// {"level", "face"}: a face of that level.
planner::PointOfInterest readInterest(const json& value, const std::string& path);
/// Stats: an object of at most 32 numbers, names of at most 64 characters.
json readStats(const json& value, const std::string& path);

}  // namespace membrane::api::detail
