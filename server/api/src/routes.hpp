#pragma once
// Private to server/api: the route table and its handlers. route_table.cpp lists every route
// once (method + path pattern -> handler); each resource's handlers live in their own file
// (sessions_routes.cpp, ...). A handler gets the state and the call (request, target, the
// pattern's parameters) and answers, or throws ApiError for the error response.

#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <boost/beast/http/verb.hpp>

#include "membrane/api/coordinator.hpp"
#include "membrane/api/request_target.hpp"
#include "state.hpp"

namespace membrane::api::detail {

/// One request as a route sees it.
struct Call {
  const Request& request;
  const RequestTarget& target;
  /// The values of the pattern's {name} segments: {"id", "0123456789abcdef"}, {"peer", "3"}.
  std::vector<std::pair<std::string_view, std::string_view>> params;

  /// The value of the pattern's {name}; IMPORTANT: only names the route's pattern has.
  std::string param(std::string_view name) const;
};

using Handler = Reply (*)(State&, const Call&);
/// An upgrade request's route: the WebSocket it opens (Coordinator::authorizeWebSocket).
using UpgradeHandler = WebSocketRoute (*)(State&, const Call&);

/// How a handler runs with respect to the state's lock.
enum class Serving {
  Locked,    // under the state's lock, taken by dispatch()
  Unlocked,  // IMPORTANT: reads nothing of the state but `options` (which never changes)
  /// A bulk transfer (a session's geometry, up to 64 MiB): the handler takes the state's lock
  /// itself, only to check the caller and to record the result, and does the rest (decoding,
  /// the store's geometry file) without it; server/http runs it on a thread of its own.
  /// Also for a handler whose slow part must run after the lock is let go (deleting a session
  /// deletes its geometry after).
  OwnLock,
};

struct Method {
  boost::beast::http::verb verb;  // GET answers HEAD as well
  Handler handler;
  Serving serving = Serving::Locked;
  bool bulk = false;  // served on server/http's bulk thread (Coordinator::servedApart)
};

struct Route {
  std::string_view pattern;    // "/api/v1/sessions/{id}/peers/{peer}"; also the route's label in /metrics
  std::vector<Method> methods;  // in the order 405's Allow lists them
  UpgradeHandler upgrade = nullptr;  // the routes that are WebSockets when asked to upgrade
  /// Which of the Limits bounds the body: Limits::bodyBytes (JSON) or Limits::geometryBytes.
  enum class Body { Json, Geometry } body = Body::Json;
  std::vector<std::string_view> segments = {};  // the pattern's, split once when the table is built
};

struct RouteMatch {
  const Route& route;
  std::vector<std::pair<std::string_view, std::string_view>> params;
};

/// The route of a target's path, whatever the method; nullopt when no pattern matches. The
/// params view the target's segments.
std::optional<RouteMatch> matchRoute(const RequestTarget& target);

/// Runs one request through the table: the route's handler (with the state's lock taken on
/// `lock` first when the method is Serving::Locked), methodNotAllowed() for a method the route lacks,
/// staticFile() for a target outside /api that no route has, 404 for the rest. `label` gets the
/// route's label for /metrics ("static" and "other" for the last two). Throws ApiError.
Reply dispatch(State& state, const Request& request, std::string_view& label, std::unique_lock<std::mutex>& lock);

/// A route's handler for a method, or nullptr (then the route answers methodNotAllowed()).
const Method* findMethod(const Route& route, boost::beast::http::verb verb);
/// 405 with Allow: the route's methods in table order.
Response methodNotAllowed(const Request& request, const Route& route);

// --- the handlers, by resource ------------------------------------------------------------------
// sessions_routes.cpp
Reply createSession(State& state, const Call& call);
Reply listSessions(State& state, const Call& call);
Reply getSession(State& state, const Call& call);
Reply deleteSession(State& state, const Call& call);
// geometry_routes.cpp
Reply putGeometry(State& state, const Call& call);
Reply getGeometry(State& state, const Call& call);
// peers_routes.cpp
Reply joinPeer(State& state, const Call& call);
Reply leavePeer(State& state, const Call& call);
Reply heartbeat(State& state, const Call& call);
Reply controlWithoutUpgrade(State& state, const Call& call);
WebSocketRoute controlUpgrade(State& state, const Call& call);
// partition_routes.cpp
Reply getPartition(State& state, const Call& call);
Reply requestPartition(State& state, const Call& call);
// pokes_routes.cpp
Reply poke(State& state, const Call& call);
// events_routes.cpp
Reply eventLog(State& state, const Call& call);
WebSocketRoute eventsUpgrade(State& state, const Call& call);
// frames.cpp
WebSocketRoute framesUpgrade(State& state, const Call& call);
WebSocketRoute frameUploadUpgrade(State& state, const Call& call);
Reply pick(State& state, const Call& call);
Reply upgradeRequired(State& state, const Call& call);
// metrics_routes.cpp
Reply healthz(State& state, const Call& call);
Reply metrics(State& state, const Call& call);
// static_routes.cpp
Reply openApiDocument(State& state, const Call& call);
/// Not in the table: every target outside /api that no route has (GET and HEAD; 405 otherwise).
Reply staticFile(State& state, const Call& call);

}  // namespace membrane::api::detail
