#include "membrane/control/coordinator_client.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <limits>
#include <utility>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include "membrane/protocol/json_fields.hpp"
#include "url.hpp"

namespace membrane::control {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace bhttp = beast::http;
namespace jf = protocol::json_fields;
using nlohmann::json;
using tcp = asio::ip::tcp;
using error_code = boost::system::error_code;

std::string CoordinatorAddress::text() const {
  const bool v6 = host.find(':') != std::string::npos;
  return (v6 ? "[" + host + "]" : host) + ":" + std::to_string(port);
}

CoordinatorAddress parseCoordinatorUrl(std::string_view url) {
  const auto refuse = [&](std::string_view why) -> CoordinatorAddress {
    throw std::invalid_argument("--coordinator: " + jf::describe(json(std::string(url))) + ": expected http://HOST:PORT (" +
                                std::string(why) + ")");
  };
  constexpr std::string_view kScheme = "http://";
  if (url.substr(0, kScheme.size()) != kScheme) return refuse("the scheme must be http://");
  std::string_view rest = url.substr(kScheme.size());
  if (!rest.empty() && rest.back() == '/') rest.remove_suffix(1);
  CoordinatorAddress address;
  std::string_view portText;
  if (!rest.empty() && rest.front() == '[') {
    const std::size_t close = rest.find(']');
    if (close == std::string_view::npos) return refuse("an IPv6 address needs its closing ]");
    address.host = std::string(rest.substr(1, close - 1));
    const bool v6 = !address.host.empty() && std::all_of(address.host.begin(), address.host.end(), [](char ch) {
      return std::isxdigit(static_cast<unsigned char>(ch)) || ch == ':' || ch == '.' || ch == '%';
    });
    if (!v6) return refuse("not an IPv6 address inside [ ]");
    rest.remove_prefix(close + 1);
    if (rest.empty() || rest.front() != ':') return refuse("no :PORT");
    portText = rest.substr(1);
  } else {
    const std::size_t colon = rest.rfind(':');
    if (colon == std::string_view::npos) return refuse("no :PORT");
    address.host = std::string(rest.substr(0, colon));
    portText = rest.substr(colon + 1);
    const bool name = !address.host.empty() && std::all_of(address.host.begin(), address.host.end(), [](char ch) {
      return std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '-' || ch == '_';
    });
    if (!name) return refuse("HOST must be a name, an IPv4 address or an IPv6 one in [ ], with no path or user");
  }
  unsigned port = 0;
  const auto parsed = std::from_chars(portText.data(), portText.data() + portText.size(), port);
  const bool digits = !portText.empty() && std::all_of(portText.begin(), portText.end(), [](char ch) { return ch >= '0' && ch <= '9'; });
  if (!digits || parsed.ec != std::errc{} || parsed.ptr != portText.data() + portText.size() || port == 0 || port > 65535) {
    return refuse("PORT must be a number from 1 to 65535, with no path after it");
  }
  address.port = static_cast<std::uint16_t>(port);
  return address;
}

namespace detail {

std::string pathSegment(std::string_view text) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string out;
  for (char ch : text) {
    const auto u = static_cast<unsigned char>(ch);
    if (std::isalnum(u) || ch == '-' || ch == '_' || ch == '.' || ch == '~') {
      out += ch;
    } else {
      out += '%';
      out += kHex[u >> 4];
      out += kHex[u & 15];
    }
  }
  return out;
}

bool isToken(std::string_view text) {
  return text.size() == 64 && std::all_of(text.begin(), text.end(), [](char ch) { return (ch >= '0' && ch <= '9') || (ch >= 'a' && ch <= 'f'); });
}

std::string lowerFirst(std::string text) {
  if (!text.empty()) text[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(text[0])));
  return text;
}

}  // namespace detail

namespace {

using detail::pathSegment;

/// Who a call is about, for messages ("session 0123..., peer 3"), and which token it sends.
struct CallContext {
  std::string subject;    // empty: the coordinator itself
  std::string tokenKind;  // "owner", "peer", "" (either)
};

struct Reply {
  unsigned status = 0;
  std::string body;
};

// ---- reading responses (hostile: every field checked, nothing assumed)

std::string readHex(const json& value, const std::string& path, std::size_t length) {
  std::string text = jf::readString(value, path);
  const bool hex = text.size() == length &&
                   std::all_of(text.begin(), text.end(), [](char ch) { return (ch >= '0' && ch <= '9') || (ch >= 'a' && ch <= 'f'); });
  if (!hex) jf::fieldError(path, "must be " + std::to_string(length) + " lowercase hex characters, got " + jf::describe(value));
  return text;
}

PeerId readPeerId(const json& value, const std::string& path) {
  return static_cast<PeerId>(jf::readInteger(value, path, 1, std::numeric_limits<PeerId>::max()));
}

std::optional<PointOfInterest> readPointOfInterest(const json* value, const std::string& path) {
  if (value == nullptr || value->is_null()) return std::nullopt;
  jf::ObjectReader object(*value, path);
  PointOfInterest poi;
  poi.level = static_cast<int>(jf::readInteger(object.required("level"), object.pathOf("level"), protocol::kMinLevel, protocol::kMaxLevel));
  poi.face = static_cast<protocol::FaceId>(jf::readInteger(object.required("face"), object.pathOf("face"), 0, 16777215));
  return poi;
}

PeerInfo readPeer(const json& value, const std::string& path) {
  jf::ObjectReader object(value, path);
  PeerInfo peer;
  peer.id = readPeerId(object.required("id"), object.pathOf("id"));
  peer.role = jf::readChoice(object.required("role"), object.pathOf("role"), "role", {"actor", "viewer"}) == 0
                  ? protocol::PeerRole::Actor
                  : protocol::PeerRole::Viewer;
  peer.endpointText = jf::readString(object.required("endpoint"), object.pathOf("endpoint"));
  const std::optional<protocol::Endpoint> endpoint = protocol::parseEndpoint(peer.endpointText);
  if (!endpoint) jf::fieldError(object.pathOf("endpoint"), "must be HOST:PORT, got " + jf::describe(json(peer.endpointText)));
  peer.endpoint = *endpoint;
  peer.connected = jf::readBoolean(object.required("connected"), object.pathOf("connected"));
  peer.pointOfInterest = readPointOfInterest(object.optional("point_of_interest"), object.pathOf("point_of_interest"));
  if (const json* stats = object.optional("stats"); stats != nullptr && !stats->is_null()) {
    if (!stats->is_object()) jf::fieldError(object.pathOf("stats"), "must be an object or null, got " + jf::describe(*stats));
    peer.stats = *stats;
  }
  return peer;
}

std::vector<PeerInfo> readPeers(const json& value, const std::string& path) {
  std::vector<PeerInfo> peers;
  const json& array = jf::readArray(value, path);
  for (std::size_t i = 0; i < array.size(); ++i) peers.push_back(readPeer(array[i], jf::indexPath(path, i)));
  return peers;
}

SessionInfo readSession(const json& value, const std::string& path) {
  jf::ObjectReader object(value, path);
  SessionInfo session;
  session.id = readHex(object.required("id"), object.pathOf("id"), 16);
  session.name = jf::readString(object.required("name"), object.pathOf("name"));
  session.heartbeatTimeoutSeconds = jf::readPositive(object.required("heartbeat_timeout_s"), object.pathOf("heartbeat_timeout_s"), true);
  session.sceneJson = object.required("scene");
  session.scene = protocol::parseScene(session.sceneJson);
  session.hasGeometry = jf::readBoolean(object.required("has_geometry"), object.pathOf("has_geometry"));
  session.peers = readPeers(object.required("peers"), object.pathOf("peers"));
  session.partitionVersion = static_cast<std::uint64_t>(
      jf::readInteger(object.required("partition_version"), object.pathOf("partition_version"), 0, std::numeric_limits<std::int64_t>::max()));
  return session;
}

}  // namespace

struct CoordinatorClient::Impl {
  CoordinatorAddress address;
  ClientOptions options;
  std::string readToken;  // useReadToken's

  std::string coordinatorName() const { return "coordinator " + address.text(); }

  CoordinatorError unreachable(const std::string& why) const { return CoordinatorError(coordinatorName() + ": " + why, 0); }

  std::string seconds() const {
    return jf::formatNumber(static_cast<double>(options.timeout.count()) / 1000.0) + " s";
  }

  /// Runs the io_context until the operation started on it completes; the stream's own expiry
  /// (or the timer for the resolver) bounds it.
  static void runAll(asio::io_context& io) {
    io.restart();
    io.run();
  }

  /// One request over a fresh connection. Throws CoordinatorError (status 0) when no response
  /// comes back; returns any response that does.
  Reply exchange(bhttp::verb method, const std::string& target, std::string body, std::string_view contentType,
                 const std::string& token, const CallContext& context) {
    if (!token.empty() && !detail::isToken(token)) {
      throw CoordinatorError((context.subject.empty() ? coordinatorName() : context.subject) + ": the " +
                                 (context.tokenKind.empty() ? std::string() : context.tokenKind + " ") +
                                 "token is not one: a token is 64 lowercase hex characters",
                             0);
    }
    asio::io_context io;
    tcp::resolver resolver(io);
    beast::tcp_stream stream(io);

    // Resolve, under a timer: the resolver has no expiry of its own.
    error_code ec = asio::error::would_block;
    tcp::resolver::results_type endpoints;
    bool resolveTimedOut = false;
    asio::steady_timer timer(io);
    timer.expires_after(options.timeout);
    timer.async_wait([&](error_code e) {
      if (!e) {
        resolveTimedOut = true;
        resolver.cancel();
      }
    });
    resolver.async_resolve(address.host, std::to_string(address.port), [&](error_code e, tcp::resolver::results_type r) {
      ec = e;
      endpoints = std::move(r);
      timer.cancel();
    });
    runAll(io);
    if (resolveTimedOut) throw unreachable("resolving " + address.host + " took longer than " + seconds());
    if (ec) throw unreachable("cannot resolve " + address.host + ": " + detail::lowerFirst(ec.message()));

    ec = asio::error::would_block;
    stream.expires_after(options.timeout);
    stream.async_connect(endpoints, [&](error_code e, const tcp::endpoint&) { ec = e; });
    runAll(io);
    if (ec == beast::error::timeout) throw unreachable("no answer to connecting within " + seconds());
    if (ec) throw unreachable(detail::lowerFirst(ec.message()));

    bhttp::request<bhttp::string_body> request{method, target, 11};
    request.set(bhttp::field::host, address.text());
    request.set(bhttp::field::user_agent, "membrane-peer");
    request.set(bhttp::field::accept, "application/json");
    if (!token.empty()) request.set(bhttp::field::authorization, "Bearer " + token);
    if (!contentType.empty()) request.set(bhttp::field::content_type, std::string(contentType));
    request.body() = std::move(body);
    request.keep_alive(false);
    request.prepare_payload();

    const std::string what = std::string(bhttp::to_string(method)) + " " + target;
    ec = asio::error::would_block;
    stream.expires_after(options.timeout);
    bhttp::async_write(stream, request, [&](error_code e, std::size_t) { ec = e; });
    runAll(io);
    if (ec == beast::error::timeout) throw unreachable(what + ": sending took longer than " + seconds());
    if (ec) throw unreachable(what + ": sending failed: " + detail::lowerFirst(ec.message()));

    beast::flat_buffer buffer;
    bhttp::response_parser<bhttp::string_body> parser;
    parser.body_limit(std::uint64_t(80) << 20);  // the largest geometry (64 MiB) and some
    ec = asio::error::would_block;
    stream.expires_after(options.timeout);
    bhttp::async_read(stream, buffer, parser, [&](error_code e, std::size_t) { ec = e; });
    runAll(io);
    if (ec == beast::error::timeout) throw unreachable(what + ": no response within " + seconds());
    if (ec) throw unreachable(what + ": no valid response: " + detail::lowerFirst(ec.message()));

    error_code ignored;
    stream.socket().shutdown(tcp::socket::shutdown_both, ignored);
    Reply reply;
    reply.status = parser.get().result_int();
    reply.body = std::move(parser.get().body());
    return reply;
  }

  /// The error of a response that is not the expected status, as one actionable line.
  [[noreturn]] void failWith(const Reply& reply, const CallContext& context) const {
    const std::string subject = context.subject.empty() ? coordinatorName() : context.subject;
    const json parsed = json::parse(reply.body, nullptr, false);
    std::string code;
    std::string message;
    std::string field;
    const bool apiError = parsed.is_object() && parsed.contains("error") && parsed["error"].is_object() &&
                          parsed["error"].contains("code") && parsed["error"]["code"].is_string() &&
                          parsed["error"].contains("message") && parsed["error"]["message"].is_string();
    if (!apiError) {
      std::string body = reply.body.substr(0, 80);
      std::replace_if(body.begin(), body.end(), [](char ch) { return ch == '\n' || ch == '\r'; }, ' ');
      throw CoordinatorError(coordinatorName() + ": HTTP " + std::to_string(reply.status) +
                                 " with a body that is not the API's error (is this a membrane-coordinator?): " + body,
                             reply.status);
    }
    const json& error = parsed["error"];
    code = error["code"].get<std::string>();
    message = error["message"].get<std::string>();
    if (error.contains("field") && error["field"].is_string()) field = error["field"].get<std::string>();
    std::replace_if(message.begin(), message.end(), [](char ch) { return ch == '\n' || ch == '\r'; }, ' ');

    std::string line;
    switch (reply.status) {
      case 400:
        // The coordinator's field messages start with the field ("scene.levels.physics: ...").
        line = field.empty() ? subject + ": " + message : message;
        break;
      case 401:
        line = subject + ": no token sent (" + message + ")";
        break;
      case 403:
        line = subject + ": " + (context.tokenKind.empty() ? std::string() : context.tokenKind + " ") + "token rejected (" + message + ")";
        break;
      case 404:
        line = subject + ": not found (" + message + ")";
        break;
      default:
        line = subject + ": " + message + " (HTTP " + std::to_string(reply.status) + " " + code + ")";
        break;
    }
    throw CoordinatorError(line, reply.status, std::move(code), std::move(field));
  }

  Reply call(bhttp::verb method, const std::string& target, unsigned expected, const CallContext& context,
             std::string body = {}, std::string_view contentType = {}, const std::string& token = {}) {
    Reply reply = exchange(method, target, std::move(body), contentType, token, context);
    if (reply.status != expected) failWith(reply, context);
    return reply;
  }

  /// Parses a successful response's JSON with `read`; any fault is a malformed response.
  template <class Read>
  auto parse(const Reply& reply, const std::string& what, Read read) const {
    try {
      const json body = json::parse(reply.body);
      return read(body);
    } catch (const std::exception& error) {
      throw CoordinatorError(coordinatorName() + ": malformed response to " + what + ": " + error.what(), reply.status);
    }
  }
};

CoordinatorClient::CoordinatorClient(std::string_view url, ClientOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->address = parseCoordinatorUrl(url);
  impl_->options = options;
}

CoordinatorClient::~CoordinatorClient() = default;
CoordinatorClient::CoordinatorClient(CoordinatorClient&&) noexcept = default;
CoordinatorClient& CoordinatorClient::operator=(CoordinatorClient&&) noexcept = default;

const CoordinatorAddress& CoordinatorClient::address() const { return impl_->address; }

void CoordinatorClient::useReadToken(std::string token) { impl_->readToken = std::move(token); }

namespace {

std::string sessionTarget(const std::string& sessionId) {
  // An empty id would name the list of sessions, another route.
  if (sessionId.empty()) throw CoordinatorError("no session id given (16 lowercase hex characters)", 0);
  return "/api/v1/sessions/" + pathSegment(sessionId);
}
std::string sessionSubject(const std::string& sessionId) { return "session " + sessionId; }

}  // namespace

CreatedSession CoordinatorClient::createSession(const json& scene, std::optional<double> heartbeatTimeoutSeconds, bool isPrivate) {
  json body = {{"scene", scene}};
  if (heartbeatTimeoutSeconds) body["heartbeat_timeout_s"] = *heartbeatTimeoutSeconds;
  if (isPrivate) body["private"] = true;
  const Reply reply = impl_->call(bhttp::verb::post, "/api/v1/sessions", 201, {}, body.dump(), "application/json");
  return impl_->parse(reply, "POST /api/v1/sessions", [](const json& j) {
    jf::ObjectReader object(j, "response");
    CreatedSession created;
    created.session = readSession(object.required("session"), object.pathOf("session"));
    created.ownerToken = readHex(object.required("owner_token"), object.pathOf("owner_token"), 64);
    if (const json* viewer = object.optional("viewer_token")) created.viewerToken = readHex(*viewer, object.pathOf("viewer_token"), 64);
    return created;
  });
}

void CoordinatorClient::uploadGeometry(const std::string& sessionId, const std::string& ownerToken, std::span<const std::byte> mgrid) {
  std::string body(reinterpret_cast<const char*>(mgrid.data()), mgrid.size());
  impl_->call(bhttp::verb::put, sessionTarget(sessionId) + "/geometry", 204, {sessionSubject(sessionId), "owner"}, std::move(body),
              "application/octet-stream", ownerToken);
}

std::vector<std::byte> CoordinatorClient::downloadGeometry(const std::string& sessionId) {
  const Reply reply =
      impl_->call(bhttp::verb::get, sessionTarget(sessionId) + "/geometry", 200, {sessionSubject(sessionId), ""}, {}, {}, impl_->readToken);
  std::vector<std::byte> bytes(reply.body.size());
  std::transform(reply.body.begin(), reply.body.end(), bytes.begin(), [](char ch) { return static_cast<std::byte>(ch); });
  return bytes;
}

SessionInfo CoordinatorClient::getSession(const std::string& sessionId) {
  const std::string target = sessionTarget(sessionId);
  const Reply reply = impl_->call(bhttp::verb::get, target, 200, {sessionSubject(sessionId), ""}, {}, {}, impl_->readToken);
  return impl_->parse(reply, "GET " + target, [](const json& j) { return readSession(j, "response"); });
}

JoinKit CoordinatorClient::join(const std::string& sessionId, const std::string& ownerToken, const JoinRequest& request) {
  json body = {{"role", std::string(protocol::toString(request.role))}, {"endpoint", request.endpoint}};
  if (request.pointOfInterest) body["point_of_interest"] = {{"level", request.pointOfInterest->level}, {"face", request.pointOfInterest->face}};
  const std::string target = sessionTarget(sessionId) + "/peers";
  const Reply reply = impl_->call(bhttp::verb::post, target, 201, {sessionSubject(sessionId), "owner"}, body.dump(), "application/json", ownerToken);
  return impl_->parse(reply, "POST " + target, [](const json& j) {
    jf::ObjectReader object(j, "response");
    JoinKit kit;
    kit.self = readPeer(object.required("peer"), object.pathOf("peer"));
    kit.peerToken = readHex(object.required("peer_token"), object.pathOf("peer_token"), 64);
    kit.sessionKey = readHex(object.required("session_key"), object.pathOf("session_key"), 64);
    kit.peers = readPeers(object.required("peers"), object.pathOf("peers"));
    kit.partition = protocol::partitionPlanFromJson(object.required("partition"), object.pathOf("partition"));
    return kit;
  });
}

std::vector<PeerInfo> CoordinatorClient::listPeers(const std::string& sessionId) { return getSession(sessionId).peers; }

protocol::PartitionPlan CoordinatorClient::getPartition(const std::string& sessionId) {
  const std::string target = sessionTarget(sessionId) + "/partition";
  const Reply reply = impl_->call(bhttp::verb::get, target, 200, {sessionSubject(sessionId), ""}, {}, {}, impl_->readToken);
  return impl_->parse(reply, "GET " + target, [](const json& j) { return protocol::partitionPlanFromJson(j, "response"); });
}

void CoordinatorClient::leave(const std::string& sessionId, PeerId peer, const std::string& token) {
  impl_->call(bhttp::verb::delete_, sessionTarget(sessionId) + "/peers/" + std::to_string(peer), 204,
              {sessionSubject(sessionId) + ", peer " + std::to_string(peer), "peer or owner"}, {}, {}, token);
}

PokeRouted CoordinatorClient::postPoke(const std::string& sessionId, const std::string& token, const protocol::Poke& poke) {
  const std::string target = sessionTarget(sessionId) + "/pokes";
  const Reply reply = impl_->call(bhttp::verb::post, target, 202, {sessionSubject(sessionId), ""}, protocol::toJson(poke).dump(),
                                  "application/json", token);
  return impl_->parse(reply, "POST " + target, [](const json& j) {
    jf::ObjectReader object(j, "response");
    PokeRouted routed;
    routed.routedTo = readPeerId(object.required("routed_to"), object.pathOf("routed_to"));
    routed.node = static_cast<protocol::DistinctId>(
        jf::readInteger(object.required("node"), object.pathOf("node"), 0, std::numeric_limits<protocol::DistinctId>::max()));
    routed.tile = static_cast<std::uint32_t>(
        jf::readInteger(object.required("tile"), object.pathOf("tile"), 0, std::numeric_limits<std::uint32_t>::max()));
    routed.delivered = jf::readBoolean(object.required("delivered"), object.pathOf("delivered"));
    const json& to = object.required("delivered_to");
    if (!to.is_array()) jf::fieldError(object.pathOf("delivered_to"), "must be an array of peer ids");
    for (std::size_t i = 0; i < to.size(); ++i) {
      routed.deliveredTo.push_back(readPeerId(to[i], object.pathOf("delivered_to") + "[" + std::to_string(i) + "]"));
    }
    return routed;
  });
}

}  // namespace membrane::control
