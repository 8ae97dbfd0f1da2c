#pragma once
// Private to server/api: the coordinator's state and what every route shares: finding sessions
// and peers, the event bus (publish), re-planning, dropping peers and hearing from them.
// IMPORTANT: every member function, and every field but `options`, is used with `mutex` held;
// the exceptions are `store`'s geometry methods, which are thread-safe and used without it
// (geometry_routes.cpp), and deleteGeometryOfRemoved, which calls one of them.

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>

#include "membrane/api/coordinator.hpp"
#include "membrane/planner/partition_planner.hpp"
#include "membrane/protocol/frame.hpp"
#include "membrane/protocol/partition.hpp"
#include "membrane/protocol/scene.hpp"
#include "membrane/store/store.hpp"

namespace membrane::api::detail {

using json = nlohmann::json;
using protocol::PeerId;

/// Unix time in milliseconds, as the store and the API's times keep it.
std::int64_t nowMs();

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

/// One view some observers watch (protocol/frame.hpp): observers with equal views share it.
struct ObservedView {
  protocol::View view;
  std::vector<std::shared_ptr<EventSink>> observers;
  std::uint64_t lastFrame = 0;  // the renderer's number of the last frame relayed
  std::uint64_t lastTaken = 0;  // the last frame the renderer was told an observer took
};

/// Frames of a session: the renderer's upload connection, the observers and their views.
struct FrameRelay {
  std::shared_ptr<EventSink> upload;  // the rendering peer's connection; null: nobody renders
  PeerId renderer = 0;
  std::map<std::uint64_t, ObservedView> views;  // by id
  std::uint64_t nextViewId = 1;
  std::map<const EventSink*, std::uint64_t> watching;  // each frame observer's view id (0: none, paused)
  std::vector<std::shared_ptr<EventSink>> observers;   // every frame observer, watching or not
  std::uint64_t nextPick = 1;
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
  FrameRelay frames;
  /// When the session last logged an event (Unix ms; its creation before any): with no peer,
  /// it expires Limits::sessionIdle after (Coordinator::expireIdleSessions).
  std::int64_t lastActiveMs = 0;
  /// GET /sessions/{id}'s body, serialised once per change (observers poll it; building the JSON
  /// tree for every request was most of the route's time). Every change of the session or its
  /// peers goes through publish(), heard() or a control connection, which reset it.
  mutable std::shared_ptr<const std::string> body;
};

/// What an attached WebSocket is for.
struct SinkInfo {
  WebSocketRoute::Kind kind;
  std::string sessionId;
  PeerId peerId = 0;
};

struct State {
  explicit State(CoordinatorOptions o) : options(std::move(o)), store(options.dataDir) {}

  const CoordinatorOptions options;  // never changes: the one field read without the lock
  std::mutex mutex;
  store::Store store;
  std::map<std::string, SessionState> sessions;
  std::map<int, std::unique_ptr<planner::PartitionPlanner>> planners;
  std::map<const EventSink*, SinkInfo> sinks;
  bool shuttingDown = false;
  ConnectionMetrics connections;
  /// /metrics' request counts by (route label, method, status).
  std::map<std::tuple<std::string, std::string, unsigned>, std::uint64_t> requests;
  std::uint64_t eventsTotal = 0;
  std::uint64_t sessionsExpired = 0;
  Clock::time_point started = Clock::now();

  /// A limit is reached: counted for /metrics, then the error response (throws ApiError).
  [[noreturn]] void atLimit(Limit limit, unsigned status, std::string code, const std::string& message,
                            std::string field = {});
  /// Whether the session has fewer event and frame streams than Limits::observersPerSession.
  bool hasObserverRoom(const SessionState& s) const;
  /// 409 limit_reached (counted) unless hasObserverRoom.
  void checkObserverRoom(const SessionState& s);

  /// One planner per level, made on first use (its tile graph is the costly part).
  const planner::PartitionPlanner& plannerFor(int level);
  /// 404 for an id that names no session (or is not 16 hex digits).
  SessionState& session(const std::string& id);
  /// 404 for an id that names no peer of the session (or is not a decimal number).
  PeerState& peer(SessionState& s, const std::string& idText);

  /// Records (unless `logged` is false) and streams one event of a session to its observers and peers.
  void publish(SessionState& s, std::string_view type, json fields, bool logged = true);
  /// A new plan for the session's current actors, stored, announced, and sent to every peer.
  void replan(SessionState& s);
  /// Removes a peer, logs `eventType` (with `reason` unless empty), re-plans if it was an actor
  /// and closes its control connection.
  void dropPeer(SessionState& s, PeerId id, std::string_view eventType, std::string_view reason);
  /// Deletes a session from memory and the store's main file, after streaming `eventType`
  /// (session_deleted, session_expired; not logged: the log goes with it) to its observers and
  /// peers. Returns its connections, for the caller to close once it lets go of the lock; the
  /// caller also deletes its geometry then (Store::deleteGeometry). Nothing changes when the
  /// store fails (it throws).
  std::vector<std::shared_ptr<EventSink>> removeSession(SessionState& s, std::string_view eventType);
  /// The geometry of a session removeSession removed, deleted without the lock (the store's
  /// geometry methods are thread-safe). Never throws: a failed delete leaves an orphan, which
  /// the next start drops (Store::load).
  void deleteGeometryOfRemoved(const std::string& id) noexcept;
  /// A peer was heard (a heartbeat, with or without stats): in memory, written by saveHeard().
  void heard(SessionState& s, PeerState& p, const json* stats);
  /// Writes every peer heard since its last write, in one transaction; a failed store is tried
  /// again on the next call.
  std::size_t saveHeard();

  // Frames (frames.cpp).
  /// Tells the renderer the views observers watch now ({"type": "views", ...}).
  void announceViews(SessionState& s);
  /// Tells the frame observers who renders ({"type": "renderer", "peer": id or null}).
  void announceRenderer(SessionState& s);
  /// An observer stops watching its view (the view goes when nobody watches it); announces.
  void unwatch(SessionState& s, const EventSink* observer);
  /// Every sink of the session: event and frame observers, control and upload connections.
  std::vector<std::shared_ptr<EventSink>> sinksOf(const SessionState& s) const;
};

/// Hands one message to a sink, if there is one (a peer without a control connection has none).
void send(const std::shared_ptr<EventSink>& sink, const std::shared_ptr<const std::string>& message);

}  // namespace membrane::api::detail
