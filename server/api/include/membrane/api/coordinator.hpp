#pragma once
// server/api: the coordinator's state and its request handling, without sockets (STYLE.md,
// "Servers": a pure handle(request) -> response that tests call directly). server/http owns the
// sockets and calls in here; this folder may use protocol/, server/planner and server/store.
//
// Sessions, peers, partitions and the event log live in memory, guarded by one mutex. What a
// route changes is written through to the store (SQLite under --data) before its response
// leaves, so a restart loses nothing a route acknowledged; heartbeats (last_seen_at and stats,
// over HTTP or the control connection) change memory only and are written behind by
// saveHeard(), which server/http calls every expiry interval (100 ms), so a crash loses at most
// one interval of them. A session's geometry (up to 64 MiB) is the exception to the one mutex:
// its routes take it only to check the caller and record the result, and keep the bytes in the
// store's geometry file, which has a connection and a lock of its own (servedApart: server/http
// runs them off its I/O threads). The API contract is server/api/openapi.yaml.
//
// Where things live (src/): state.hpp, the state and what every route shares (lookups, the
// event bus, re-planning, dropping peers); auth.hpp, who is calling; views.hpp, the JSON the
// API shows; request_fields.hpp, reading requests (bodies, fields, ids, ?after=), with
// api_error.hpp the one way a fault becomes an error response; responses.hpp, the responses
// routes build; routes.hpp and route_table.cpp,
// the route table (method + path pattern -> handler, and the 404s and 405s); one file per
// resource for the handlers (sessions_, geometry_, peers_, partition_, pokes_, events_,
// metrics_ and static_routes.cpp); websockets.cpp, the upgrade, attach and control messages;
// coordinator.cpp, this class's methods over the state.
//
// WebSockets: server/http asks authorizeWebSocket() whether an upgrade request may proceed, then
// attach()es the accepted connection as an EventSink. The coordinator pushes each message to the
// sinks of its session as one shared immutable string; a sink queues it without blocking.

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <variant>

#include <boost/beast/http/file_body.hpp>
#include <boost/beast/http/message.hpp>
#include <boost/beast/http/string_body.hpp>

namespace membrane::api {

namespace detail {
struct State;  // src/state.hpp
}

using Request = boost::beast::http::request<boost::beast::http::string_body>;
using Response = boost::beast::http::response<boost::beast::http::string_body>;
/// A static file of the web UI, opened, for server/http to stream (never read into memory).
using FileResponse = boost::beast::http::response<boost::beast::http::file_body>;
/// What handle() answers: a response in memory, or a file to stream.
using Reply = std::variant<Response, FileResponse>;
using Clock = std::chrono::steady_clock;

inline constexpr std::uint32_t kMaxHeaderBytes = 8u << 10;
inline constexpr double kDefaultHeartbeatTimeoutSeconds = 2;
/// The largest WebSocket message a client may send us; the renderer's frames may be larger
/// (protocol::kMaxFrameBytes).
inline constexpr std::size_t kMaxClientMessageBytes = 64 * 1024;
inline constexpr std::size_t kMaxFrameUploadBytes = 4u << 20;
/// The geometry upload's limit can be lowered, never raised past this (the store's).
inline constexpr std::uint64_t kMaxGeometryUploadBytes = std::uint64_t{64} << 20;

/// What one coordinator takes at most (membrane-coordinator's --max-* flags; the defaults suit
/// one machine). Each is reached with an error that names it, and counted in /metrics as
/// membrane_limit_refusals_total{limit="NAME"}, NAME as limitName() gives it.
struct Limits {
  std::uint64_t bodyBytes = 1u << 20;                     // body: a JSON request's body (413)
  std::uint64_t geometryBytes = kMaxGeometryUploadBytes;  // geometry: a .mgrid upload (413)
  int level = 10;                       // level: a scene's geometry and simulation levels (400, naming the field)
  std::size_t sessions = 10000;         // sessions (409 limit_reached)
  std::size_t peersPerSession = 64;     // peers: of one session (409 limit_reached)
  std::size_t observersPerSession = 256;  // observers: event and frame streams of one session (409 at the upgrade)
  /// A session that has had no peer and logged no event for this long is deleted, with the
  /// event session_expired and membrane_sessions_expired_total; zero: never.
  std::chrono::seconds sessionIdle{24 * 3600};
};

/// Every limit, for the counters; server/http counts the first four itself.
enum class Limit { Header, Body, Geometry, Message, Level, Sessions, Peers, Observers };
inline constexpr std::size_t kLimitCount = 8;
/// "header", "body", "geometry", "message" (a WebSocket message over its limit), "level",
/// "sessions", "peers", "observers".
std::string_view limitName(Limit limit);

/// Whether a request is a bulk transfer (a session's geometry, in or out): server/http hands it
/// to Coordinator::handle on a thread of its own, so that the I/O threads go on serving everybody
/// else meanwhile. handle() answers it like any other request, from any thread.
bool servedApart(const Request& request);

/// A JSON error response as every route gives it: {"error": {"status", "code", "message", "field"?}}.
Response errorResponse(unsigned status, std::string_view code, std::string_view message,
                       std::string_view field = {}, unsigned version = 11, bool keepAlive = true);

/// One WebSocket connection as the coordinator sees it.
class EventSink {
 public:
  virtual ~EventSink() = default;
  /// IMPORTANT: called with the coordinator's lock held: must not block nor call back in.
  virtual void deliver(std::shared_ptr<const std::string> message) = 0;
  /// A frame (protocol/frame.hpp's binary message) for an observer: it replaces a frame still
  /// waiting to be written (the newest wins: a slow observer gets fewer frames, never a queue),
  /// and the sink calls Coordinator::frameSent once it is written. Same contract as deliver().
  /// `number`: the renderer's number of the frame (FrameMeta::frame), handed back to frameSent.
  virtual void deliverFrame(std::shared_ptr<const std::string> frame, std::uint64_t number) = 0;
  /// Closes the connection after what is queued (session deleted, peer dropped, shutdown).
  virtual void close() = 0;
};

/// What an accepted upgrade request is for.
struct WebSocketRoute {
  /// Events: a session's event stream. Control: a peer's control connection. Frames: an
  /// observer's frame stream (views asked, frames relayed). FrameUpload: the rendering peer's.
  enum class Kind { Events, Control, Frames, FrameUpload } kind = Kind::Events;
  std::string sessionId;
  std::uint32_t peerId = 0;      // Control only
  std::uint64_t replayAfter = 0; // Events: replay the logged events after this seq (?after=)
  bool replay = false;
};

/// Counters server/http adds to; the coordinator reports them in /metrics.
struct ConnectionMetrics {
  std::atomic<std::uint64_t> webSocketClients{0};
  std::atomic<std::uint64_t> eventsDropped{0};
  std::atomic<std::uint64_t> bytesRelayed{0};
  std::atomic<std::uint64_t> httpConnections{0};
  std::atomic<std::uint64_t> framesRelayed{0};  // frames written to observers
  std::atomic<std::uint64_t> framesDropped{0};  // frames replaced by a newer one before an observer took them
  /// Requests and messages refused at a limit, by Limit.
  std::array<std::atomic<std::uint64_t>, kLimitCount> refusals{};
  void refused(Limit limit) { refusals[static_cast<std::size_t>(limit)]++; }
};

struct CoordinatorOptions {
  std::filesystem::path dataDir;             // the SQLite files live here
  std::optional<std::filesystem::path> webuiDir;  // static files for every target outside the API
  Limits limits = {};
};

class Coordinator {
 public:
  /// Opens the store under dataDir and restores every session, peer, partition and the event
  /// counters; restored peers are disconnected and get one heartbeat timeout to come back.
  /// std::runtime_error when the store cannot be opened.
  explicit Coordinator(CoordinatorOptions options);
  ~Coordinator();
  Coordinator(const Coordinator&) = delete;
  Coordinator& operator=(const Coordinator&) = delete;

  /// Every plain HTTP request (the API, /healthz, /metrics, static files). Thread-safe; never
  /// throws: a fault inside is a 500 with the reason. A static file that exists comes back as a
  /// FileResponse, opened without the state's lock; everything else as a Response.
  Reply handle(const Request& request);

  /// The body limit of a request target: its route's (the JSON limit for a target no route has).
  std::uint64_t bodyLimit(std::string_view target) const;
  /// Which limit that is: Limit::Geometry or Limit::Body.
  Limit bodyLimitKind(std::string_view target) const;
  /// The largest body any route takes: server/http's limit before it knows the target.
  std::uint64_t maxBodyLimit() const;
  const Limits& limits() const;

  /// Whether an upgrade request may become a WebSocket: the route, or the error response to send.
  std::variant<WebSocketRoute, Response> authorizeWebSocket(const Request& request);
  /// Registers an accepted connection and sends it its hello (and the replay); false when what it
  /// was for is gone (session deleted, peer dropped) since authorizeWebSocket.
  bool attach(const WebSocketRoute& route, const std::shared_ptr<EventSink>& sink);
  /// The connection closed. A peer's control connection closing drops the peer at once, except
  /// during shutdown (peers reconnect to the restarted coordinator).
  void detach(const std::shared_ptr<EventSink>& sink);
  /// A text message from a peer's control connection ({"type": "heartbeat", "stats": {...}}).
  /// Returns an error text for the peer when the message is not understood.
  std::optional<std::string> onControlMessage(const std::shared_ptr<EventSink>& sink, std::string_view text);
  /// A text message from an observer's frame stream: {"type": "view", "view": {...}} (watch this
  /// view, protocol/frame.hpp) or {"type": "pause"} (a hidden tab). Returns the reply: the view's
  /// id, or an error naming the field (and nothing changes).
  std::optional<std::string> onObserverMessage(const std::shared_ptr<EventSink>& sink, std::string_view text);
  /// A binary message from the rendering peer's upload connection: a frame, relayed to every
  /// observer of its view. Returns an error text for the peer when the bytes are not a frame.
  std::optional<std::string> onFrame(const std::shared_ptr<EventSink>& sink, std::string bytes);
  /// An observer's sink wrote frame `number` of its view: the renderer may draw the next.
  void frameSent(const std::shared_ptr<EventSink>& sink, std::uint64_t number);

  /// Drops every peer silent for longer than its session's heartbeat timeout; server/http calls
  /// it from a timer. Returns how many were dropped.
  std::size_t expireSilentPeers(Clock::time_point now = Clock::now());
  /// Deletes every session that has had no peer and logged no event for Limits::sessionIdle
  /// (its observers get session_expired, then their streams close); server/http calls it from
  /// the same timer. nowMs: Unix time in ms (0: now). Returns how many were deleted.
  std::size_t expireIdleSessions(std::int64_t nowMs = 0);

  /// From now on closing connections drop nobody; closes every WebSocket sink.
  void beginShutdown();
  /// Writes what heartbeats changed (last_seen_at, stats) for every peer heard since the last
  /// call, in one transaction; server/http calls it from the same timer, so a crash loses at
  /// most one interval of it. Returns how many peers were written.
  std::size_t saveHeard();
  /// saveHeard(), then writes the store's log into its main file (WAL checkpoint).
  void flush();

  ConnectionMetrics& connectionMetrics();

 private:
  std::unique_ptr<detail::State> state_;
};

}  // namespace membrane::api
