#include "responses.hpp"

#include <boost/beast/http/field.hpp>

namespace membrane::api {

namespace http = boost::beast::http;
using json = nlohmann::json;

Response errorResponse(unsigned status, std::string_view code, std::string_view message, std::string_view field,
                       unsigned version, bool keepAlive) {
  json error = {{"status", status}, {"code", code}, {"message", message}};
  if (!field.empty()) error["field"] = field;
  Response response{http::status(status), version};
  response.set(http::field::content_type, "application/json");
  response.keep_alive(keepAlive);
  response.body() = json{{"error", error}}.dump(-1, ' ', false, json::error_handler_t::replace);
  response.prepare_payload();
  return response;
}

namespace detail {

Response bodyResponse(const Request& request, unsigned status, std::string_view contentType, std::string body) {
  Response response{http::status(status), request.version()};
  response.set(http::field::content_type, contentType);
  response.keep_alive(request.keep_alive());
  response.body() = std::move(body);
  response.prepare_payload();
  return response;
}

Response jsonResponse(const Request& request, unsigned status, const json& body) {
  return bodyResponse(request, status, "application/json", body.dump(-1, ' ', false, json::error_handler_t::replace));
}

Response emptyResponse(const Request& request, unsigned status) {
  Response response{http::status(status), request.version()};
  response.keep_alive(request.keep_alive());
  response.prepare_payload();
  return response;
}

}  // namespace detail
}  // namespace membrane::api
