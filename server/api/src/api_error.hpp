#pragma once
// Private to server/api: a request's fault on its way to becoming an error response.

#include <stdexcept>
#include <string>

namespace membrane::api::detail {

struct ApiError : std::runtime_error {
  ApiError(unsigned status, std::string code, const std::string& message, std::string field = {})
      : std::runtime_error(message), status(status), code(std::move(code)), field(std::move(field)) {}
  unsigned status;
  std::string code;
  std::string field;
};

[[noreturn]] inline void fail(unsigned status, std::string code, const std::string& message, std::string field = {}) {
  throw ApiError(status, std::move(code), message, std::move(field));
}

/// A json_fields / protocol validation error ("body.role: must be ...") as a 400 naming the
/// field: the first path segment (`body`, `poke`) is the request body itself and is dropped.
[[noreturn]] inline void failField(const std::invalid_argument& error, bool dropFirstSegment) {
  std::string message = error.what();
  const auto colon = message.find(": ");
  std::string field = colon == std::string::npos ? std::string() : message.substr(0, colon);
  if (dropFirstSegment && !field.empty()) {
    const auto dot = field.find_first_of(".[");
    const std::string rest = dot == std::string::npos ? std::string() : field.substr(field[dot] == '.' ? dot + 1 : dot);
    message = (rest.empty() ? std::string("body") : rest) + message.substr(colon);
    field = rest.empty() ? "body" : rest;
  }
  fail(400, "invalid_field", message, field);
}

}  // namespace membrane::api::detail
