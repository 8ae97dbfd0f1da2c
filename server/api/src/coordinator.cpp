#include "membrane/api/coordinator.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <ctime>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <tuple>

#include <boost/asio/ip/address.hpp>
#include <boost/beast/http/field.hpp>
#include <boost/beast/http/verb.hpp>
#include <nlohmann/json.hpp>

#include "api_error.hpp"
#include "membrane/api/request_target.hpp"
#include "membrane/api/static_files.hpp"
#include "membrane/api/tokens.hpp"
#include "membrane/planner/nearest_node.hpp"
#include "membrane/planner/partition_planner.hpp"
#include "membrane/protocol/json_fields.hpp"
#include "membrane/protocol/mgrid.hpp"
#include "membrane/protocol/partition.hpp"
#include "membrane/protocol/poke.hpp"
#include "membrane/protocol/scene.hpp"
#include "membrane/protocol/tetra_grid.hpp"
#include "membrane/protocol/tiles.hpp"
#include "membrane/store/store.hpp"

extern const char* const kMembraneOpenApiYaml;  // generated from server/api/openapi.yaml

namespace membrane::api {

namespace http = boost::beast::http;
namespace jf = protocol::json_fields;
using detail::ApiError;
using detail::fail;
using json = nlohmann::json;
using protocol::PeerId;

namespace {

std::int64_t nowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

/// RFC 3339 UTC with milliseconds: "2026-12-13T17:40:00.123Z".
std::string formatTime(std::int64_t ms) {
  const std::time_t seconds = std::time_t(ms / 1000);
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char text[40];
  const std::size_t n = std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%S", &utc);
  char millis[8];
  std::snprintf(millis, sizeof millis, ".%03dZ", int(ms % 1000));
  return std::string(text, n) + millis;
}

protocol::PeerRole roleFromString(const std::string& role) {
  return role == "viewer" ? protocol::PeerRole::Viewer : protocol::PeerRole::Actor;
}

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

bool isHex(std::string_view text, std::size_t length) {
  return text.size() == length && std::all_of(text.begin(), text.end(), [](char ch) {
           return (ch >= '0' && ch <= '9') || (ch >= 'a' && ch <= 'f');
         });
}

/// A whole text of decimal digits (no sign, no spaces) that fits the type.
template <class Unsigned = std::uint64_t>
std::optional<Unsigned> parseDecimal(std::string_view text) {
  Unsigned value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return value;
}

/// The JSON body of a request; {} when empty and allowed.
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
  } catch (const json::parse_error& error) {
    fail(400, "invalid_json", std::string("the body is not JSON: ") + error.what(), "body");
  }
}

/// host:port with an IPv4 address or a bracketed IPv6 one, port 1..65535.
std::string readEndpoint(const json& value, const std::string& path) {
  const std::string text = jf::readString(value, path, false);
  const auto colon = text.rfind(':');
  std::string host = colon == std::string::npos ? std::string() : text.substr(0, colon);
  const std::string port = colon == std::string::npos ? std::string() : text.substr(colon + 1);
  const bool bracketed = host.size() >= 2 && host.front() == '[' && host.back() == ']';
  if (bracketed) host = host.substr(1, host.size() - 2);
  boost::system::error_code ec;
  const auto address = boost::asio::ip::make_address(host, ec);
  const auto portNumber = parseDecimal(port);
  if (ec || (address.is_v6() != bracketed) || !portNumber || *portNumber < 1 || *portNumber > 65535) {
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

json interestJson(const std::optional<planner::PointOfInterest>& interest) {
  if (!interest) return nullptr;
  return {{"level", interest->level}, {"face", interest->face}};
}

struct PeerState {
  store::PeerRecord record;
  protocol::PeerRole role = protocol::PeerRole::Actor;
  std::optional<planner::PointOfInterest> interest;
  json stats;  // null or an object of numbers
  Clock::time_point lastSeen;
  /// Heard since its record was last written: heartbeats are kept in memory and written by
  /// saveHeard() from the server's timer, so a peer that heartbeats fast costs no commit each.
  bool unsaved = false;
  std::shared_ptr<EventSink> control;
};

struct SessionState {
  store::SessionRecord record;
  protocol::Scene scene;
  json sceneJson;
  std::map<PeerId, PeerState> peers;
  protocol::PartitionPlan plan;
  std::uint64_t lastSeq = 0;
  bool hasGeometry = false;
  std::vector<std::shared_ptr<EventSink>> observers;
  /// GET /sessions/{id}'s body, serialised once per change (observers poll it; building the JSON
  /// tree for every request was most of the route's time). Every change of the session or its
  /// peers goes through publish(), heard() or a control connection, which reset it.
  mutable std::shared_ptr<const std::string> body;
};

struct SinkInfo {
  WebSocketRoute::Kind kind;
  std::string sessionId;
  PeerId peerId = 0;
};

/// Who is calling: the session's owner or one of its peers.
struct Caller {
  bool owner = false;
  PeerId peer = 0;
};

}  // namespace

struct Coordinator::State {
  explicit State(CoordinatorOptions o) : options(std::move(o)), store(options.dataDir) {}

  CoordinatorOptions options;
  std::mutex mutex;
  store::Store store;
  std::map<std::string, SessionState> sessions;
  std::map<int, std::unique_ptr<planner::PartitionPlanner>> planners;
  std::map<const EventSink*, SinkInfo> sinks;
  bool shuttingDown = false;
  ConnectionMetrics connections;
  std::map<std::tuple<std::string, std::string, unsigned>, std::uint64_t> requests;
  std::uint64_t eventsTotal = 0;
  Clock::time_point started = Clock::now();

  // --- helpers, all called with the mutex held -------------------------------------------------

  const planner::PartitionPlanner& plannerFor(int level) {
    auto& slot = planners[level];
    if (!slot) slot = std::make_unique<planner::PartitionPlanner>(level);
    return *slot;
  }

  SessionState& session(const std::string& id) {
    const auto found = isHex(id, 16) ? sessions.find(id) : sessions.end();
    if (found == sessions.end()) fail(404, "not_found", "no session " + id);
    return found->second;
  }

  PeerState& peer(SessionState& s, const std::string& idText) {
    const auto id = parseDecimal<PeerId>(idText);
    const auto found = id ? s.peers.find(*id) : s.peers.end();
    if (found == s.peers.end()) fail(404, "not_found", "no peer " + idText + " in session " + s.record.id);
    return found->second;
  }

  static std::optional<std::string> bearer(const Request& request) {
    const auto header = request[http::field::authorization];
    constexpr std::string_view kScheme = "Bearer ";
    if (header.size() > kScheme.size() && header.substr(0, kScheme.size()) == kScheme) {
      return std::string(header.substr(kScheme.size()));
    }
    return std::nullopt;
  }

  /// The caller behind a token: 401 without one, 403 with one that is neither the owner's nor a peer's.
  static Caller authorize(const SessionState& s, const std::optional<std::string>& token) {
    if (!token || token->empty()) {
      fail(401, "unauthorized", "this call needs the session owner's or a peer's token (Authorization: Bearer ...)");
    }
    const std::string hash = tokenHash(*token);
    if (sameSecret(hash, s.record.ownerTokenHash)) return {true, 0};
    for (const auto& [id, p] : s.peers) {
      if (sameSecret(hash, p.record.tokenHash)) return {false, id};
    }
    fail(403, "forbidden", "the token is not valid for session " + s.record.id);
  }

  static void requireOwner(const Caller& caller, std::string_view what) {
    if (!caller.owner) fail(403, "forbidden", std::string(what) + " needs the session owner's token");
  }

  json peerJson(const PeerState& p) const {
    return {{"id", p.record.id},
            {"role", p.record.role},
            {"endpoint", p.record.endpoint},
            {"joined_at", formatTime(p.record.joinedAtMs)},
            {"last_seen_at", formatTime(p.record.lastSeenAtMs)},
            {"connected", p.control != nullptr},
            {"point_of_interest", interestJson(p.interest)},
            {"stats", p.stats}};
  }

  json summaryJson(const SessionState& s) const {
    return {{"id", s.record.id},
            {"name", s.record.name},
            {"created_at", formatTime(s.record.createdAtMs)},
            {"peer_count", s.peers.size()},
            {"has_geometry", s.hasGeometry}};
  }

  json sessionJson(const SessionState& s) const {
    json peers = json::array();
    for (const auto& [id, p] : s.peers) peers.push_back(peerJson(p));
    return {{"id", s.record.id},
            {"name", s.record.name},
            {"created_at", formatTime(s.record.createdAtMs)},
            {"heartbeat_timeout_s", s.record.heartbeatTimeoutSeconds},
            {"scene", s.sceneJson},
            {"has_geometry", s.hasGeometry},
            {"peers", peers},
            {"partition_version", s.plan.version}};
  }

  static json planSummary(const protocol::PartitionPlan& plan) {
    json summary = protocol::toJson(plan);
    summary.erase("owners");
    return summary;
  }

  static void send(const std::shared_ptr<EventSink>& sink, const std::shared_ptr<const std::string>& message) {
    if (sink) sink->deliver(message);
  }

  /// Records (unless `logged` is false) and streams one event of a session to its observers and peers.
  void publish(SessionState& s, std::string_view type, json fields, bool logged = true) {
    s.body.reset();
    json event = {{"seq", ++s.lastSeq}, {"time", formatTime(nowMs())}, {"type", type}};
    for (auto& [key, value] : fields.items()) event[key] = std::move(value);
    auto text = std::make_shared<const std::string>(event.dump(-1, ' ', false, json::error_handler_t::replace));
    if (logged) store.appendEvent({s.record.id, s.lastSeq, nowMs(), std::string(type), *text});
    ++eventsTotal;
    for (const auto& sink : s.observers) send(sink, text);
    for (const auto& [id, p] : s.peers) send(p.control, text);
  }

  /// A new plan for the session's current actors, stored, announced, and sent to every peer.
  void replan(SessionState& s) {
    std::vector<PeerId> actors;
    std::vector<planner::PointOfInterest> interests;
    const int level = s.scene.levels.physics;
    const std::uint64_t faces = 4 * (std::uint64_t(1) << (2 * level));
    for (const auto& [id, p] : s.peers) {
      if (p.role != protocol::PeerRole::Actor) continue;
      actors.push_back(id);
      // An actor that named no point gets one spread over the surface by its id (Knuth's hash).
      interests.push_back(p.interest.value_or(
          planner::PointOfInterest{level, protocol::FaceId((std::uint64_t(id) * 2654435761u) % faces)}));
    }
    protocol::PartitionPlan plan = plannerFor(level).plan(actors, interests);
    plan.version = ++s.record.partitionVersion;
    s.plan = std::move(plan);
    store.putPartition(s.record.id, s.plan.version, protocol::toJson(s.plan).dump());
    store.putSession(s.record);
    publish(s, "partition_changed", {{"partition", planSummary(s.plan)}});
    auto message = std::make_shared<const std::string>(json{{"type", "partition"}, {"partition", protocol::toJson(s.plan)}}.dump());
    for (const auto& [id, p] : s.peers) send(p.control, message);
  }

  void dropPeer(SessionState& s, PeerId id, std::string_view eventType, std::string_view reason) {
    const auto found = s.peers.find(id);
    if (found == s.peers.end()) return;
    const bool actor = found->second.role == protocol::PeerRole::Actor;
    std::shared_ptr<EventSink> control = std::move(found->second.control);
    if (control) sinks.erase(control.get());
    s.peers.erase(found);
    store.transaction([&] {
      store.deletePeer(s.record.id, id);
      json fields = {{"peer_id", id}};
      if (!reason.empty()) fields["reason"] = reason;
      publish(s, eventType, fields);
      if (actor) replan(s);
    });
    if (control) control->close();
  }

  // --- routes --------------------------------------------------------------------------------

  Response createSession(const Request& request) {
    const json body = parseBody(request, false);
    protocol::Scene scene;
    double timeout = kDefaultHeartbeatTimeoutSeconds;
    try {
      jf::ObjectReader object(body, "body");
      const json& sceneJson = object.required("scene");
      if (const json* t = object.optional("heartbeat_timeout_s")) {
        timeout = jf::readNumber(*t, object.pathOf("heartbeat_timeout_s"));
        if (!(timeout >= 0.1 && timeout <= 3600)) {
          jf::fieldError(object.pathOf("heartbeat_timeout_s"), "must be from 0.1 to 3600 s, got " + jf::describe(*t));
        }
      }
      object.finish();
      scene = protocol::parseScene(sceneJson);
    } catch (const std::invalid_argument& error) {
      detail::failField(error, std::string_view(error.what()).substr(0, 5) == "body.");
    }
    if (sessions.size() >= kMaxSessions) {
      fail(409, "conflict", "the coordinator holds " + std::to_string(kMaxSessions) + " sessions, its limit");
    }
    SessionState s;
    s.scene = scene;
    s.sceneJson = protocol::toJson(scene);
    const std::string ownerToken = randomHex32();
    do {
      s.record.id = randomHex8();
    } while (sessions.count(s.record.id) != 0);
    s.record.name = scene.name;
    s.record.sceneJson = s.sceneJson.dump();
    s.record.ownerTokenHash = tokenHash(ownerToken);
    s.record.sessionKey = randomHex32();
    s.record.heartbeatTimeoutSeconds = timeout;
    s.record.createdAtMs = nowMs();
    s.record.nextPeerId = 1;
    s.record.partitionVersion = 0;
    auto& stored = sessions.emplace(s.record.id, std::move(s)).first->second;
    try {
      store.transaction([&] {
        store.putSession(stored.record);
        publish(stored, "session_created", {{"session", summaryJson(stored)}});
        replan(stored);
      });
    } catch (...) {
      sessions.erase(stored.record.id);
      throw;
    }
    Response response = jsonResponse(request, 201, {{"session", sessionJson(stored)}, {"owner_token", ownerToken}});
    response.set(http::field::location, "/api/v1/sessions/" + stored.record.id);
    return response;
  }

  Response getSession(const Request& request, const SessionState& s) const {
    if (!s.body) s.body = std::make_shared<const std::string>(sessionJson(s).dump(-1, ' ', false, json::error_handler_t::replace));
    return bodyResponse(request, 200, "application/json", *s.body);
  }

  Response listSessions(const Request& request) const {
    json list = json::array();
    for (const auto& [id, s] : sessions) list.push_back(summaryJson(s));
    return jsonResponse(request, 200, {{"sessions", list}});
  }

  Response deleteSession(const Request& request, SessionState& s) {
    requireOwner(authorize(s, bearer(request)), "deleting a session");
    const std::string id = s.record.id;
    publish(s, "session_deleted", json::object(), false);
    std::vector<std::shared_ptr<EventSink>> closing = s.observers;
    for (auto& [pid, p] : s.peers) {
      if (p.control) closing.push_back(p.control);
    }
    for (const auto& sink : closing) sinks.erase(sink.get());
    store.deleteSession(id);
    sessions.erase(id);
    for (const auto& sink : closing) sink->close();
    return emptyResponse(request, 204);
  }

  Response putGeometry(const Request& request, SessionState& s) {
    requireOwner(authorize(s, bearer(request)), "uploading geometry");
    const auto type = request[http::field::content_type];
    if (type != "application/octet-stream") {
      fail(415, "unsupported_media_type",
           "geometry is a .mgrid file sent as application/octet-stream, not " + (type.empty() ? std::string("no type") : std::string(type)));
    }
    const auto* bytes = reinterpret_cast<const std::byte*>(request.body().data());
    const protocol::MgridDecodeResult decoded = protocol::decodeMgrid({bytes, request.body().size()});
    if (!decoded) fail(400, "invalid_field", "the body is not a valid .mgrid file: " + decoded.error, "body");
    if (decoded.grid->level != s.scene.geometry.level) {
      fail(400, "invalid_field",
           "the .mgrid file is of level " + std::to_string(decoded.grid->level) + ", the scene's geometry.level is " +
               std::to_string(s.scene.geometry.level),
           "body");
    }
    store.transaction([&] {
      store.putGeometry(s.record.id, {bytes, request.body().size()});
      s.hasGeometry = true;
      publish(s, "geometry_uploaded", {{"level", decoded.grid->level}});
    });
    return emptyResponse(request, 204);
  }

  Response getGeometry(const Request& request, const SessionState& s) const {
    std::optional<std::vector<std::byte>> bytes = s.hasGeometry ? store.geometry(s.record.id) : std::nullopt;
    if (!bytes) fail(404, "not_found", "session " + s.record.id + " has no geometry yet");
    return bodyResponse(request, 200, "application/octet-stream",
                        std::string(reinterpret_cast<const char*>(bytes->data()), bytes->size()));
  }

  Response joinPeer(const Request& request, SessionState& s) {
    requireOwner(authorize(s, bearer(request)), "joining a session");
    const json body = parseBody(request, false);
    PeerState p;
    try {
      jf::ObjectReader object(body, "body");
      p.role = jf::readChoice(object.required("role"), object.pathOf("role"), "role", {"actor", "viewer"}) == 0
                   ? protocol::PeerRole::Actor
                   : protocol::PeerRole::Viewer;
      p.record.endpoint = readEndpoint(object.required("endpoint"), object.pathOf("endpoint"));
      if (const json* poi = object.optional("point_of_interest"); poi && !poi->is_null()) {
        if (p.role != protocol::PeerRole::Actor) {
          jf::fieldError(object.pathOf("point_of_interest"), "only actors have a point of interest");
        }
        p.interest = readInterest(*poi, object.pathOf("point_of_interest"));
      }
      object.finish();
    } catch (const std::invalid_argument& error) {
      detail::failField(error, true);
    }
    if (s.peers.size() >= kMaxPeersPerSession) {
      fail(409, "conflict", "session " + s.record.id + " has " + std::to_string(kMaxPeersPerSession) + " peers, its limit");
    }
    for (const auto& [id, other] : s.peers) {
      if (other.record.endpoint == p.record.endpoint) {
        fail(409, "conflict", "peer " + std::to_string(id) + " already uses the endpoint " + p.record.endpoint, "endpoint");
      }
    }
    const std::string token = randomHex32();
    const PeerId id = s.record.nextPeerId++;
    p.record.sessionId = s.record.id;
    p.record.id = id;
    p.record.role = std::string(protocol::toString(p.role));
    p.record.tokenHash = tokenHash(token);
    if (p.interest) p.record.pointOfInterestJson = interestJson(p.interest).dump();
    p.record.joinedAtMs = p.record.lastSeenAtMs = nowMs();
    p.lastSeen = Clock::now();
    json others = json::array();
    for (const auto& [oid, other] : s.peers) others.push_back(peerJson(other));
    PeerState& joined = s.peers.emplace(id, std::move(p)).first->second;
    try {
      store.transaction([&] {
        store.putPeer(joined.record);
        store.putSession(s.record);
        publish(s, "peer_joined", {{"peer", peerJson(joined)}});
        if (joined.role == protocol::PeerRole::Actor) replan(s);
      });
    } catch (...) {
      s.peers.erase(id);
      throw;
    }
    Response response = jsonResponse(request, 201,
                                     {{"peer", peerJson(joined)},
                                      {"peer_token", token},
                                      {"session_key", s.record.sessionKey},
                                      {"peers", others},
                                      {"partition", protocol::toJson(s.plan)}});
    response.set(http::field::location, "/api/v1/sessions/" + s.record.id + "/peers/" + std::to_string(id));
    return response;
  }

  Response leavePeer(const Request& request, SessionState& s, PeerState& p) {
    const Caller caller = authorize(s, bearer(request));
    if (!caller.owner && caller.peer != p.record.id) fail(403, "forbidden", "a peer may only remove itself");
    dropPeer(s, p.record.id, "peer_left", "left");
    return emptyResponse(request, 204);
  }

  /// Stats: an object of at most 32 numbers, names of at most 64 characters.
  static json readStats(const json& value, const std::string& path) {
    if (!value.is_object()) jf::fieldError(path, "must be an object of numbers, got " + jf::describe(value));
    if (value.size() > 32) jf::fieldError(path, "has " + std::to_string(value.size()) + " entries, at most 32");
    for (const auto& [key, number] : value.items()) {
      if (key.empty() || key.size() > 64) jf::fieldError(path, "names must have 1 to 64 characters");
      jf::readNumber(number, jf::childPath(path, key));
    }
    return value;
  }

  void heard(SessionState& s, PeerState& p, const json* stats) {
    s.body.reset();
    p.lastSeen = Clock::now();
    p.record.lastSeenAtMs = nowMs();
    if (stats) {
      p.stats = *stats;
      p.record.statsJson = stats->dump();
    }
    p.unsaved = true;  // written by saveHeard(): last_seen_at and stats survive a restart too
    if (stats) publish(s, "stats", {{"peer_id", p.record.id}, {"stats", *stats}}, false);
  }

  /// Writes every peer heard since its last write, in one transaction; a failed store is tried
  /// again on the next call.
  std::size_t saveHeard() {
    std::vector<PeerState*> heard;
    for (auto& [id, s] : sessions) {
      for (auto& [pid, p] : s.peers) {
        if (p.unsaved) heard.push_back(&p);
      }
    }
    if (heard.empty()) return 0;
    store.transaction([&] {
      for (const PeerState* p : heard) store.putPeer(p->record);
    });
    for (PeerState* p : heard) p->unsaved = false;
    return heard.size();
  }

  Response heartbeat(const Request& request, SessionState& s, PeerState& p) {
    const Caller caller = authorize(s, bearer(request));
    if (caller.peer != p.record.id) fail(403, "forbidden", "a heartbeat needs the peer's own token");
    const json body = parseBody(request, true);
    std::optional<json> stats;
    try {
      jf::ObjectReader object(body, "body");
      if (const json* v = object.optional("stats"); v && !v->is_null()) stats = readStats(*v, object.pathOf("stats"));
      object.finish();
    } catch (const std::invalid_argument& error) {
      detail::failField(error, true);
    }
    heard(s, p, stats ? &*stats : nullptr);
    return jsonResponse(request, 200,
                        {{"partition_version", s.plan.version}, {"heartbeat_timeout_s", s.record.heartbeatTimeoutSeconds}});
  }

  Response requestPartition(const Request& request, SessionState& s) {
    const Caller caller = authorize(s, bearer(request));
    const json body = parseBody(request, false);
    PeerId peerId = 0;
    planner::PointOfInterest interest;
    try {
      jf::ObjectReader object(body, "body");
      peerId = PeerId(jf::readInteger(object.required("peer_id"), object.pathOf("peer_id"), 1, std::numeric_limits<PeerId>::max()));
      interest = readInterest(object.required("point_of_interest"), object.pathOf("point_of_interest"));
      object.finish();
    } catch (const std::invalid_argument& error) {
      detail::failField(error, true);
    }
    PeerState& p = peer(s, std::to_string(peerId));
    if (!caller.owner && caller.peer != peerId) fail(403, "forbidden", "a peer may only move its own point of interest");
    if (p.role != protocol::PeerRole::Actor) {
      fail(409, "conflict", "peer " + std::to_string(peerId) + " is a viewer: viewers own no tiles", "peer_id");
    }
    p.interest = interest;
    p.record.pointOfInterestJson = interestJson(interest).dump();
    if (caller.peer == peerId) {
      p.lastSeen = Clock::now();
      p.record.lastSeenAtMs = nowMs();
    }
    store.transaction([&] {
      store.putPeer(p.record);
      replan(s);
    });
    p.unsaved = false;  // the whole record, last_seen_at and stats included, is written
    return jsonResponse(request, 200, protocol::toJson(s.plan));
  }

  Response poke(const Request& request, SessionState& s) {
    authorize(s, bearer(request));
    const json body = parseBody(request, false);
    protocol::Poke poke;
    try {
      poke = protocol::pokeFromJson(body, "poke");
    } catch (const std::invalid_argument& error) {
      detail::failField(error, true);
    }
    if (s.plan.actors.empty()) fail(409, "conflict", "session " + s.record.id + " has no actor to route the poke to");
    const protocol::TetraGrid grid(s.plan.level);
    const protocol::DistinctId node = planner::nearestNode(grid, poke.level, poke.face, poke.barycentric);
    const protocol::TileId tile = protocol::TileTree(grid).ownerAt(s.plan.tileDepth, node);
    const PeerId owner = s.plan.owners.at(plannerFor(s.plan.level).graph().indexOf(tile));
    PeerState& target = s.peers.at(owner);
    const bool delivered = target.control != nullptr;
    const json pokeJson = protocol::toJson(poke);
    send(target.control, std::make_shared<const std::string>(json{{"type", "poke"}, {"poke", pokeJson}}.dump()));
    publish(s, "poke", {{"poke", pokeJson}, {"routed_to", owner}});
    return jsonResponse(request, 202, {{"routed_to", owner}, {"node", node}, {"tile", tile.code()}, {"delivered", delivered}});
  }

  Response eventLog(const Request& request, const RequestTarget& target, const SessionState& s) const {
    std::uint64_t after = 0;
    std::size_t limit = 1000;
    if (const auto a = target.query.find("after"); a != target.query.end()) {
      const auto v = parseDecimal(a->second);
      if (!v) fail(400, "invalid_field", "after: must be an integer >= 0, got \"" + a->second + "\"", "after");
      after = *v;
    }
    if (const auto l = target.query.find("limit"); l != target.query.end()) {
      const auto v = parseDecimal(l->second);
      if (!v || *v < 1 || *v > 10000) fail(400, "invalid_field", "limit: must be an integer from 1 to 10000, got \"" + l->second + "\"", "limit");
      limit = std::size_t(*v);
    }
    json events = json::array();
    for (const store::EventRecord& e : store.events(s.record.id, after, limit)) events.push_back(json::parse(e.json));
    return jsonResponse(request, 200, {{"events", events}});
  }

  Response healthz(const Request& request) const {
    std::size_t peers = 0;
    for (const auto& [id, s] : sessions) peers += s.peers.size();
    const double uptime = std::chrono::duration<double>(Clock::now() - started).count();
    return jsonResponse(request, 200, {{"status", "ok"}, {"sessions", sessions.size()}, {"peers", peers}, {"uptime_s", uptime}});
  }

  Response metrics(const Request& request) const {
    std::size_t peers = 0;
    for (const auto& [id, s] : sessions) peers += s.peers.size();
    std::ostringstream out;
    out << "# HELP membrane_sessions Sessions the coordinator holds.\n# TYPE membrane_sessions gauge\n"
        << "membrane_sessions " << sessions.size() << "\n"
        << "# HELP membrane_peers Peers joined, over all sessions.\n# TYPE membrane_peers gauge\n"
        << "membrane_peers " << peers << "\n"
        << "# HELP membrane_websocket_clients Open WebSocket connections (event streams and peer control).\n"
        << "# TYPE membrane_websocket_clients gauge\n"
        << "membrane_websocket_clients " << connections.webSocketClients.load() << "\n"
        << "# HELP membrane_http_requests_total HTTP requests by route, method and status.\n"
        << "# TYPE membrane_http_requests_total counter\n";
    for (const auto& [key, count] : requests) {
      out << "membrane_http_requests_total{route=\"" << std::get<0>(key) << "\",method=\"" << std::get<1>(key)
          << "\",status=\"" << std::get<2>(key) << "\"} " << count << "\n";
    }
    out << "# HELP membrane_events_total Session events published.\n# TYPE membrane_events_total counter\n"
        << "membrane_events_total " << eventsTotal << "\n"
        << "# HELP membrane_events_dropped_total Messages dropped from slow WebSocket clients' queues.\n"
        << "# TYPE membrane_events_dropped_total counter\n"
        << "membrane_events_dropped_total " << connections.eventsDropped.load() << "\n"
        << "# HELP membrane_relayed_bytes_total Bytes sent to WebSocket clients.\n"
        << "# TYPE membrane_relayed_bytes_total counter\n"
        << "membrane_relayed_bytes_total " << connections.bytesRelayed.load() << "\n";
    return bodyResponse(request, 200, "text/plain; version=0.0.4; charset=utf-8", out.str());
  }

  // --- dispatch ------------------------------------------------------------------------------

  static Response methodNotAllowed(const Request& request, std::string_view allow) {
    Response response = errorResponse(405, "method_not_allowed",
                                      std::string(request.method_string()) + " is not allowed here (allowed: " + std::string(allow) + ")",
                                      {}, request.version(), request.keep_alive());
    response.set(http::field::allow, allow);
    return response;
  }

  /// Routes one request; `route` gets the route's template for the metrics.
  Response dispatch(const Request& request, const RequestTarget& target, std::string& route) {
    const auto& seg = target.segments;
    const http::verb method = request.method();
    const bool get = method == http::verb::get || method == http::verb::head;
    if (seg.size() == 1 && seg[0] == "healthz") {
      route = "/healthz";
      return get ? healthz(request) : methodNotAllowed(request, "GET");
    }
    if (seg.size() == 1 && seg[0] == "metrics") {
      route = "/metrics";
      return get ? metrics(request) : methodNotAllowed(request, "GET");
    }
    if (seg.empty() || seg[0] != "api") {
      route = "static";
      if (options.webuiDir) return serveStatic(*options.webuiDir, target, request);
      fail(404, "not_found", "no route " + target.path);
    }
    route = "other";
    if (seg.size() < 3 || seg[1] != "v1") fail(404, "not_found", "no route " + target.path + " (the API is under /api/v1)");
    if (seg.size() == 3 && seg[2] == "openapi.yaml") {
      route = "/api/v1/openapi.yaml";
      if (!get) return methodNotAllowed(request, "GET");
      return bodyResponse(request, 200, "application/yaml", kMembraneOpenApiYaml);
    }
    if (seg[2] != "sessions") fail(404, "not_found", "no route " + target.path);
    if (seg.size() == 3) {
      route = "/api/v1/sessions";
      if (method == http::verb::post) return createSession(request);
      if (get) return listSessions(request);
      return methodNotAllowed(request, "GET, POST");
    }
    if (seg.size() == 4) {
      route = "/api/v1/sessions/{id}";
      if (get) return getSession(request, session(seg[3]));
      if (method == http::verb::delete_) return deleteSession(request, session(seg[3]));
      return methodNotAllowed(request, "GET, DELETE");
    }
    const std::string& what = seg[4];
    if (seg.size() == 5 && what == "geometry") {
      route = "/api/v1/sessions/{id}/geometry";
      if (method == http::verb::put) return putGeometry(request, session(seg[3]));
      if (get) return getGeometry(request, session(seg[3]));
      return methodNotAllowed(request, "GET, PUT");
    }
    if (seg.size() == 5 && what == "peers") {
      route = "/api/v1/sessions/{id}/peers";
      if (method == http::verb::post) return joinPeer(request, session(seg[3]));
      return methodNotAllowed(request, "POST");
    }
    if (seg.size() == 6 && what == "peers") {
      route = "/api/v1/sessions/{id}/peers/{peer}";
      if (method != http::verb::delete_) return methodNotAllowed(request, "DELETE");
      SessionState& s = session(seg[3]);
      return leavePeer(request, s, peer(s, seg[5]));
    }
    if (seg.size() == 7 && what == "peers" && seg[6] == "heartbeat") {
      route = "/api/v1/sessions/{id}/peers/{peer}/heartbeat";
      if (method != http::verb::post) return methodNotAllowed(request, "POST");
      SessionState& s = session(seg[3]);
      return heartbeat(request, s, peer(s, seg[5]));
    }
    if (seg.size() == 7 && what == "peers" && seg[6] == "control") {
      route = "/api/v1/sessions/{id}/peers/{peer}/control";
      if (!get) return methodNotAllowed(request, "GET");
      SessionState& s = session(seg[3]);
      peer(s, seg[5]);
      fail(426, "upgrade_required", "the control route is a WebSocket: send Upgrade: websocket");
    }
    if (seg.size() == 5 && what == "partition") {
      route = "/api/v1/sessions/{id}/partition";
      if (get) return jsonResponse(request, 200, protocol::toJson(session(seg[3]).plan));
      if (method == http::verb::post) return requestPartition(request, session(seg[3]));
      return methodNotAllowed(request, "GET, POST");
    }
    if (seg.size() == 5 && what == "pokes") {
      route = "/api/v1/sessions/{id}/pokes";
      if (method == http::verb::post) return poke(request, session(seg[3]));
      return methodNotAllowed(request, "POST");
    }
    if (seg.size() == 5 && what == "events") {
      route = "/api/v1/sessions/{id}/events";
      if (get) return eventLog(request, target, session(seg[3]));
      return methodNotAllowed(request, "GET");
    }
    fail(404, "not_found", "no route " + target.path);
  }
};

std::uint64_t bodyLimit(std::string_view target) {
  const auto query = target.find('?');
  const std::string_view path = target.substr(0, query);
  constexpr std::string_view kGeometry = "/geometry";
  const bool geometry = path.size() > kGeometry.size() && path.substr(path.size() - kGeometry.size()) == kGeometry;
  return geometry ? kMaxGeometryBytes : kMaxJsonBodyBytes;
}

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

Coordinator::Coordinator(CoordinatorOptions options) : state_(std::make_unique<State>(std::move(options))) {
  State& st = *state_;
  const store::Snapshot snapshot = st.store.load();
  const Clock::time_point now = Clock::now();
  for (const store::SessionRecord& record : snapshot.sessions) {
    SessionState s;
    s.record = record;
    s.sceneJson = json::parse(record.sceneJson);
    s.scene = protocol::parseScene(s.sceneJson);
    s.hasGeometry = snapshot.sessionsWithGeometry.count(record.id) != 0;
    if (const auto seq = snapshot.lastEventSeq.find(record.id); seq != snapshot.lastEventSeq.end()) s.lastSeq = seq->second;
    if (const auto plan = snapshot.partitionJson.find(record.id); plan != snapshot.partitionJson.end()) {
      s.plan = protocol::partitionPlanFromJson(json::parse(plan->second));
    }
    st.sessions.emplace(record.id, std::move(s));
  }
  for (const store::PeerRecord& record : snapshot.peers) {
    const auto found = st.sessions.find(record.sessionId);
    if (found == st.sessions.end()) continue;
    PeerState p;
    p.record = record;
    p.role = roleFromString(record.role);
    if (record.pointOfInterestJson) p.interest = readInterest(json::parse(*record.pointOfInterestJson), "point_of_interest");
    if (record.statsJson) p.stats = json::parse(*record.statsJson);
    p.lastSeen = now;  // a restored peer gets one heartbeat timeout to come back
    found->second.peers.emplace(record.id, std::move(p));
  }
}

Coordinator::~Coordinator() = default;

ConnectionMetrics& Coordinator::connectionMetrics() { return state_->connections; }

Response Coordinator::handle(const Request& request) {
  State& st = *state_;
  std::string route = "invalid";
  Response response;
  std::lock_guard lock(st.mutex);  // one lock for the route and its count in /metrics
  try {
    const std::optional<RequestTarget> target = parseTarget(request.target());
    if (!target) fail(400, "invalid_target", "the request target is not an absolute path with valid escapes");
    response = st.dispatch(request, *target, route);
  } catch (const ApiError& error) {
    response = errorResponse(error.status, error.code, error.what(), error.field, request.version(), request.keep_alive());
  } catch (const std::exception& error) {
    response = errorResponse(500, "internal", std::string("the coordinator failed: ") + error.what(), {},
                             request.version(), request.keep_alive());
  }
  ++st.requests[{route, std::string(request.method_string()), response.result_int()}];
  return response;
}

std::variant<WebSocketRoute, Response> Coordinator::authorizeWebSocket(const Request& request) {
  State& st = *state_;
  try {
    const std::optional<RequestTarget> target = parseTarget(request.target());
    if (!target) fail(400, "invalid_target", "the request target is not an absolute path with valid escapes");
    const auto& seg = target->segments;
    const bool api = seg.size() >= 5 && seg[0] == "api" && seg[1] == "v1" && seg[2] == "sessions";
    std::lock_guard lock(st.mutex);
    if (api && seg.size() == 5 && seg[4] == "events") {
      WebSocketRoute route;
      route.kind = WebSocketRoute::Kind::Events;
      route.sessionId = st.session(seg[3]).record.id;
      if (const auto a = target->query.find("after"); a != target->query.end()) {
        const auto v = parseDecimal(a->second);
        if (!v) fail(400, "invalid_field", "after: must be an integer >= 0, got \"" + a->second + "\"", "after");
        route.replay = true;
        route.replayAfter = *v;
      }
      return route;
    }
    if (api && seg.size() == 7 && seg[4] == "peers" && seg[6] == "control") {
      SessionState& s = st.session(seg[3]);
      PeerState& p = st.peer(s, seg[5]);
      std::optional<std::string> token = State::bearer(request);
      if (!token) {
        if (const auto t = target->query.find("token"); t != target->query.end()) token = t->second;
      }
      const Caller caller = State::authorize(s, token);
      if (caller.peer != p.record.id) fail(403, "forbidden", "a control connection needs the peer's own token");
      return WebSocketRoute{WebSocketRoute::Kind::Control, s.record.id, p.record.id, 0, false};
    }
    fail(404, "not_found", "no WebSocket route " + target->path);
  } catch (const ApiError& error) {
    return errorResponse(error.status, error.code, error.what(), error.field, request.version(), false);
  } catch (const std::exception& error) {
    return errorResponse(500, "internal", std::string("the coordinator failed: ") + error.what(), {}, request.version(), false);
  }
}

bool Coordinator::attach(const WebSocketRoute& route, const std::shared_ptr<EventSink>& sink) {
  State& st = *state_;
  std::lock_guard lock(st.mutex);
  if (st.shuttingDown) return false;
  const auto found = st.sessions.find(route.sessionId);
  if (found == st.sessions.end()) return false;
  SessionState& s = found->second;
  if (route.kind == WebSocketRoute::Kind::Events) {
    st.sinks[sink.get()] = {route.kind, s.record.id, 0};
    s.observers.push_back(sink);
    sink->deliver(std::make_shared<const std::string>(
        json{{"type", "hello"}, {"session", s.record.id}, {"last_seq", s.lastSeq}}.dump()));
    if (route.replay) {
      for (const store::EventRecord& e : st.store.events(s.record.id, route.replayAfter, 1000)) {
        sink->deliver(std::make_shared<const std::string>(e.json));
      }
    }
    return true;
  }
  const auto peer = s.peers.find(route.peerId);
  if (peer == s.peers.end()) return false;
  PeerState& p = peer->second;
  std::shared_ptr<EventSink> previous = std::move(p.control);
  if (previous) st.sinks.erase(previous.get());
  p.control = sink;
  s.body.reset();
  p.lastSeen = Clock::now();
  p.record.lastSeenAtMs = nowMs();
  p.unsaved = true;
  st.sinks[sink.get()] = {route.kind, s.record.id, p.record.id};
  sink->deliver(std::make_shared<const std::string>(
      json{{"type", "hello"}, {"peer_id", p.record.id}, {"partition", protocol::toJson(s.plan)}}.dump()));
  if (previous) previous->close();
  return true;
}

void Coordinator::detach(const std::shared_ptr<EventSink>& sink) {
  State& st = *state_;
  std::lock_guard lock(st.mutex);
  const auto found = st.sinks.find(sink.get());
  if (found == st.sinks.end()) return;
  const SinkInfo info = found->second;
  st.sinks.erase(found);
  const auto s = st.sessions.find(info.sessionId);
  if (s == st.sessions.end()) return;
  if (info.kind == WebSocketRoute::Kind::Events) {
    std::erase(s->second.observers, sink);
    return;
  }
  const auto p = s->second.peers.find(info.peerId);
  if (p == s->second.peers.end() || p->second.control != sink) return;
  if (st.shuttingDown) {
    p->second.control.reset();
    s->second.body.reset();
    return;
  }
  try {
    st.dropPeer(s->second, info.peerId, "peer_left", "disconnected");
  } catch (const std::exception&) {
    // The store failed; the peer is gone from memory and will be restored on restart, then time out.
  }
}

std::optional<std::string> Coordinator::onControlMessage(const std::shared_ptr<EventSink>& sink, std::string_view text) {
  State& st = *state_;
  std::lock_guard lock(st.mutex);
  const auto found = st.sinks.find(sink.get());
  if (found == st.sinks.end() || found->second.kind != WebSocketRoute::Kind::Control) return std::nullopt;
  const auto s = st.sessions.find(found->second.sessionId);
  if (s == st.sessions.end()) return std::nullopt;
  const auto p = s->second.peers.find(found->second.peerId);
  if (p == s->second.peers.end()) return std::nullopt;
  try {
    const json message = json::parse(text);
    jf::ObjectReader object(message, "message");
    const std::size_t type = jf::readChoice(object.required("type"), object.pathOf("type"), "message type", {"heartbeat"});
    (void)type;
    std::optional<json> stats;
    if (const json* v = object.optional("stats"); v && !v->is_null()) stats = State::readStats(*v, object.pathOf("stats"));
    object.finish();
    st.heard(s->second, p->second, stats ? &*stats : nullptr);
    return std::nullopt;
  } catch (const json::parse_error& error) {
    return json{{"type", "error"}, {"message", std::string("not JSON: ") + error.what()}}.dump();
  } catch (const std::invalid_argument& error) {
    return json{{"type", "error"}, {"message", error.what()}}.dump();
  } catch (const std::exception& error) {
    return json{{"type", "error"}, {"message", std::string("the coordinator failed: ") + error.what()}}.dump();
  }
}

std::size_t Coordinator::expireSilentPeers(Clock::time_point now) {
  State& st = *state_;
  std::lock_guard lock(st.mutex);
  std::size_t dropped = 0;
  for (auto& [id, s] : st.sessions) {
    const auto timeout = std::chrono::duration<double>(s.record.heartbeatTimeoutSeconds);
    std::vector<PeerId> silent;
    for (const auto& [pid, p] : s.peers) {
      if (now - p.lastSeen > timeout) silent.push_back(pid);
    }
    for (PeerId pid : silent) {
      try {
        st.dropPeer(s, pid, "peer_timed_out", {});
        ++dropped;
      } catch (const std::exception&) {
        // The store failed: keep going with the other peers; this one is retried on the next tick.
      }
    }
  }
  return dropped;
}

void Coordinator::beginShutdown() {
  State& st = *state_;
  std::vector<std::shared_ptr<EventSink>> closing;
  {
    std::lock_guard lock(st.mutex);
    st.shuttingDown = true;
    for (auto& [id, s] : st.sessions) {
      for (const auto& sink : s.observers) closing.push_back(sink);
      for (auto& [pid, p] : s.peers) {
        if (p.control) closing.push_back(p.control);
      }
    }
  }
  for (const auto& sink : closing) sink->close();
}

std::size_t Coordinator::saveHeard() {
  std::lock_guard lock(state_->mutex);
  try {
    return state_->saveHeard();
  } catch (const std::exception&) {
    return 0;  // the store failed; the peers stay unsaved and the next call tries again
  }
}

void Coordinator::flush() {
  std::lock_guard lock(state_->mutex);
  state_->saveHeard();
  state_->store.checkpoint();
}

}  // namespace membrane::api
