#pragma once
// Private to server/api: the responses every route builds (errorResponse, for errors, is public).

#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "membrane/api/coordinator.hpp"

namespace membrane::api::detail {

/// A body of a type, with the request's version and keep-alive.
Response bodyResponse(const Request& request, unsigned status, std::string_view contentType, std::string body);
Response jsonResponse(const Request& request, unsigned status, const nlohmann::json& body);
/// No body (204 and the like).
Response emptyResponse(const Request& request, unsigned status);

}  // namespace membrane::api::detail
