#pragma once
// Private to server/api: a request's fault on its way to becoming an error response. Routes
// throw ApiError (through fail()); Coordinator::handle and authorizeWebSocket turn it into the
// API's error JSON, {"error": {"status", "code", "message", "field"?}}.

#include <stdexcept>
#include <string>
#include <string_view>

#include "membrane/protocol/json_fields.hpp"

namespace membrane::api::detail {

struct ApiError : std::runtime_error {
  ApiError(unsigned status, std::string code, const std::string& message, std::string field = {})
      : std::runtime_error(message), status(status), code(std::move(code)), field(std::move(field)) {}
  unsigned status;
  std::string code;
  std::string field;  // the request's field at fault, as the API names it ("role", "scene.levels.physics")
};

[[noreturn]] inline void fail(unsigned status, std::string code, const std::string& message, std::string field = {}) {
  throw ApiError(status, std::move(code), message, std::move(field));
}

/// A field check's fault (json_fields, protocol's scene and poke readers) as a 400 naming the
/// field. `root` is the path the reader was given for the request body itself ("body", "poke"):
/// it is not part of the API's field names, so "body.role" is "role", "poke.barycentric[1]" is
/// "barycentric[1]" and the root alone is "body". Paths with another root ("scene.material.tension",
/// from the scene reader of the body's "scene") are the API's names already.
[[noreturn]] inline void failField(const protocol::json_fields::FieldError& fault, std::string_view root) {
  const std::string& path = fault.path();
  std::string field = path;
  if (path == root) {
    field = "body";
  } else if (path.size() > root.size() && path.compare(0, root.size(), root) == 0) {
    if (path[root.size()] == '.') field = path.substr(root.size() + 1);
    if (path[root.size()] == '[') field = path.substr(root.size());
  }
  fail(400, "invalid_field", field + ": " + fault.problem(), field);
}

}  // namespace membrane::api::detail
