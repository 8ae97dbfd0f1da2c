#pragma once
// Private to server/api: the responses every route builds (errorResponse, for errors, is public).

#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "membrane/api/coordinator.hpp"

namespace membrane::api {

/// The text of a JSON message the coordinator sends or stores. Invalid UTF-8 (a client's own
/// bytes echoed in an error: "not JSON: ... last read: '\xff'") comes out as U+FFFD: plain
/// dump() throws type_error 316 there, and thrown from an error path it ended the process
/// (fuzz_coordinator found it on an observer's message in its first 50 inputs).
inline std::string jsonText(const nlohmann::json& j) { return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace); }

}  // namespace membrane::api

namespace membrane::api::detail {

/// A body of a type, with the request's version and keep-alive.
Response bodyResponse(const Request& request, unsigned status, std::string_view contentType, std::string body);
Response jsonResponse(const Request& request, unsigned status, const nlohmann::json& body);
/// No body (204 and the like).
Response emptyResponse(const Request& request, unsigned status);

}  // namespace membrane::api::detail
