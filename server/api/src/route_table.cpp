// The route table: every route of the coordinator, once. A request's path picks the route (its
// pattern's literal segments match exactly, a {name} segment matches any one segment), the
// method picks the handler; a path no route has is the web UI's (outside /api) or a 404, a
// method the route lacks a 405 that lists the route's methods.
#include "routes.hpp"

#include <algorithm>
#include <stdexcept>

#include "api_error.hpp"

namespace membrane::api::detail {

namespace http = boost::beast::http;
using http::verb;

namespace {

/// The pattern's segments: "/a/{b}" -> {"a", "{b}"}.
std::vector<std::string_view> segmentsOf(std::string_view pattern) {
  std::vector<std::string_view> out;
  while (!pattern.empty()) {
    pattern.remove_prefix(1);  // the '/'
    const auto slash = pattern.find('/');
    out.push_back(pattern.substr(0, slash));
    pattern = slash == std::string_view::npos ? std::string_view() : pattern.substr(slash);
  }
  return out;
}

bool isParameter(std::string_view segment) { return segment.size() > 2 && segment.front() == '{' && segment.back() == '}'; }

std::vector<Route> withSegments(std::vector<Route> table) {
  for (Route& route : table) route.segments = segmentsOf(route.pattern);
  return table;
}

// IMPORTANT: the same routes and methods as openapi.yaml's paths (check_coordinator_api.py
// compares the server's answers with the document).
const std::vector<Route>& routes() {
  static const std::vector<Route> table = withSegments({
      {"/healthz", {{verb::get, healthz}}},
      {"/metrics", {{verb::get, metrics}}},
      {"/api/v1/openapi.yaml", {{verb::get, openApiDocument, Serving::Unlocked}}},
      {"/api/v1/sessions", {{verb::get, listSessions}, {verb::post, createSession}}},
      {"/api/v1/sessions/{id}", {{verb::get, getSession}, {verb::delete_, deleteSession, Serving::OwnLock}}},
      {"/api/v1/sessions/{id}/geometry",
       {{verb::get, getGeometry, Serving::OwnLock, true}, {verb::put, putGeometry, Serving::OwnLock, true}}, nullptr,
       Route::Body::Geometry},
      {"/api/v1/sessions/{id}/peers", {{verb::post, joinPeer}}},
      {"/api/v1/sessions/{id}/peers/{peer}", {{verb::delete_, leavePeer}}},
      {"/api/v1/sessions/{id}/peers/{peer}/heartbeat", {{verb::post, heartbeat}}},
      {"/api/v1/sessions/{id}/peers/{peer}/control", {{verb::get, controlWithoutUpgrade}}, controlUpgrade},
      {"/api/v1/sessions/{id}/partition", {{verb::get, getPartition}, {verb::post, requestPartition}}},
      {"/api/v1/sessions/{id}/peers/{peer}/frames", {{verb::get, upgradeRequired}}, frameUploadUpgrade},
      {"/api/v1/sessions/{id}/pokes", {{verb::post, poke}}},
      {"/api/v1/sessions/{id}/picks", {{verb::post, pick}}},
      {"/api/v1/sessions/{id}/frames", {{verb::get, upgradeRequired}}, framesUpgrade},
      {"/api/v1/sessions/{id}/events", {{verb::get, eventLog}}, eventsUpgrade},
  });
  return table;
}

}  // namespace

std::string Call::param(std::string_view name) const {
  for (const auto& [key, value] : params) {
    if (key == name) return std::string(value);
  }
  throw std::logic_error("route parameter {" + std::string(name) + "} is not in the route's pattern");
}

std::optional<RouteMatch> matchRoute(const RequestTarget& target) {
  for (const Route& route : routes()) {
    const std::vector<std::string_view>& pattern = route.segments;
    if (pattern.size() != target.segments.size()) continue;
    RouteMatch match{route, {}};
    bool matches = true;
    for (std::size_t i = 0; i < pattern.size() && matches; ++i) {
      if (isParameter(pattern[i])) {
        match.params.emplace_back(pattern[i].substr(1, pattern[i].size() - 2), target.segments[i]);
      } else {
        matches = pattern[i] == target.segments[i];
      }
    }
    if (matches) return match;
  }
  return std::nullopt;
}

const Method* findMethod(const Route& route, verb method) {
  const verb wanted = method == verb::head ? verb::get : method;
  const auto found = std::find_if(route.methods.begin(), route.methods.end(), [&](const Method& m) { return m.verb == wanted; });
  return found == route.methods.end() ? nullptr : &*found;
}

Response methodNotAllowed(const Request& request, const Route& route) {
  std::string allow;
  for (const Method& method : route.methods) allow += (allow.empty() ? "" : ", ") + std::string(http::to_string(method.verb));
  Response response = errorResponse(405, "method_not_allowed",
                                    std::string(request.method_string()) + " is not allowed here (allowed: " + allow + ")",
                                    {}, request.version(), request.keep_alive());
  response.set(http::field::allow, allow);
  return response;
}

Reply dispatch(State& state, const Request& request, std::string_view& label, std::unique_lock<std::mutex>& lock) {
  const std::optional<RequestTarget> target = parseTarget(request.target());
  if (!target) fail(400, "invalid_target", "the request target is not an absolute path with valid escapes");
  const auto& seg = target->segments;
  if (std::optional<RouteMatch> match = matchRoute(*target)) {
    label = match->route.pattern;
    const Method* method = findMethod(match->route, request.method());
    if (!method) return methodNotAllowed(request, match->route);
    if (method->serving == Serving::Locked) lock.lock();
    return method->handler(state, Call{request, *target, std::move(match->params)});
  }
  if (seg.empty() || seg[0] != "api") {
    label = "static";
    return staticFile(state, Call{request, *target, {}});
  }
  label = "other";
  if (seg.size() < 3 || seg[1] != "v1") fail(404, "not_found", "no route " + target->path + " (the API is under /api/v1)");
  fail(404, "not_found", "no route " + target->path);
}

}  // namespace membrane::api::detail

namespace membrane::api {

static_assert(kMaxGeometryUploadBytes == store::kMaxGeometryBytes, "the upload's limit is the store's");

std::string_view limitName(Limit limit) {
  static constexpr std::string_view names[kLimitCount] = {"header", "body",  "geometry", "message",
                                                          "level",  "sessions", "peers", "observers"};
  return names[static_cast<std::size_t>(limit)];
}

Limit Coordinator::bodyLimitKind(std::string_view target) const {
  const std::optional<RequestTarget> parsed = parseTarget(target);
  const std::optional<detail::RouteMatch> match = parsed ? detail::matchRoute(*parsed) : std::nullopt;
  return match && match->route.body == detail::Route::Body::Geometry ? Limit::Geometry : Limit::Body;
}

std::uint64_t Coordinator::bodyLimit(std::string_view target) const {
  return bodyLimitKind(target) == Limit::Geometry ? limits().geometryBytes : limits().bodyBytes;
}

std::uint64_t Coordinator::maxBodyLimit() const { return std::max(limits().bodyBytes, limits().geometryBytes); }

bool servedApart(const Request& request) {
  const std::optional<RequestTarget> parsed = parseTarget(request.target());
  const std::optional<detail::RouteMatch> match = parsed ? detail::matchRoute(*parsed) : std::nullopt;
  const detail::Method* method = match ? detail::findMethod(match->route, request.method()) : nullptr;
  return method != nullptr && method->bulk;
}

}  // namespace membrane::api
