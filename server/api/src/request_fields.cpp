#include "request_fields.hpp"

#include <algorithm>

#include <boost/beast/http/field.hpp>

#include "api_error.hpp"
#include "membrane/protocol/endpoint.hpp"
#include "membrane/protocol/json_fields.hpp"
#include "membrane/protocol/tetra_grid.hpp"

namespace membrane::api::detail {

namespace http = boost::beast::http;
namespace jf = protocol::json_fields;

bool isHex(std::string_view text, std::size_t length) {
  return text.size() == length && std::all_of(text.begin(), text.end(), [](char ch) {
           return (ch >= '0' && ch <= '9') || (ch >= 'a' && ch <= 'f');
         });
}

json parseBody(const Request& request, bool allowEmpty) {
  if (request.body().empty()) {
    if (allowEmpty) return json::object();
    fail(400, "invalid_json", "the request needs a JSON body", "body");
  }
  const auto type = request[http::field::content_type];
  if (!type.empty() && type.find("json") == std::string_view::npos) {
    fail(415, "unsupported_media_type", "the body must be application/json, not " + std::string(type));
  }
  try {
    return json::parse(request.body());
  } catch (const json::exception& error) {  // parse_error, and out_of_range for a number past a double (found by fuzz_coordinator)
    fail(400, "invalid_json", std::string("the body is not JSON: ") + error.what(), "body");
  }
}

std::optional<std::uint64_t> readAfter(const RequestTarget& target) {
  const auto after = target.query.find("after");
  if (after == target.query.end()) return std::nullopt;
  const auto value = parseDecimal(after->second);
  if (!value) fail(400, "invalid_field", "after: must be an integer >= 0, got \"" + after->second + "\"", "after");
  return value;
}

std::string readEndpoint(const json& value, const std::string& path) {
  const std::string text = jf::readString(value, path, false);
  const std::optional<protocol::Endpoint> endpoint = protocol::parseEndpoint(text);
  if (!endpoint || endpoint->port == 0) {
    jf::fieldError(path, "must be host:port with an IPv4 address or a bracketed IPv6 one and a port 1..65535, got " +
                             jf::describe(value));
  }
  return text;
}

planner::PointOfInterest readInterest(const json& value, const std::string& path) {
  jf::ObjectReader object(value, path);
  planner::PointOfInterest interest;
  interest.level = int(jf::readInteger(object.required("level"), object.pathOf("level"), protocol::kMinLevel,
                                       protocol::kMaxLevel));
  const std::int64_t faces = 4 * (std::int64_t(1) << (2 * interest.level));
  interest.face = protocol::FaceId(jf::readInteger(object.required("face"), object.pathOf("face"), 0, faces - 1));
  object.finish();
  return interest;
}

json readStats(const json& value, const std::string& path) {
  if (!value.is_object()) jf::fieldError(path, "must be an object of numbers, got " + jf::describe(value));
  if (value.size() > 32) jf::fieldError(path, "has " + std::to_string(value.size()) + " entries, at most 32");
  for (const auto& [key, number] : value.items()) {
    if (key.empty() || key.size() > 64) jf::fieldError(path, "names must have 1 to 64 characters");
    jf::readNumber(number, jf::childPath(path, key));
  }
  return value;
}

}  // namespace membrane::api::detail
