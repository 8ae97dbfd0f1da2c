#pragma once
// peer/control: the peer's side of the coordinator (server/api/openapi.yaml). This header: the
// REST calls, synchronous, one HTTP/1.1 connection per call, every step (resolve, connect,
// write, read) under a deadline. control_channel.hpp: the control WebSocket on its own thread.
// Uses protocol/ and Beast (behind the source files) only; never anything of server/.
//
// Every failure of a call is a CoordinatorError: one line a user can act on, and as data the
// HTTP status (0 when no response came back), the API's error code and the field at fault.
// Responses are hostile input: a body that is not what the API documents is a CoordinatorError
// too ("malformed response"), never undefined behaviour.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "membrane/protocol/endpoint.hpp"
#include "membrane/protocol/partition.hpp"
#include "membrane/protocol/poke.hpp"
#include "membrane/protocol/scene.hpp"

namespace membrane::control {

using protocol::PeerId;

/// Where the coordinator listens, from `http://HOST:PORT` (HOST a name, an IPv4 address or a
/// bracketed IPv6 one; one trailing "/" allowed).
struct CoordinatorAddress {
  std::string host;  // as written, without brackets
  std::uint16_t port = 0;
  /// "HOST:PORT" (IPv6 in brackets), as messages name the coordinator.
  std::string text() const;
};

/// std::invalid_argument `--coordinator: "<url>": expected http://HOST:PORT (...)` for anything
/// else (another scheme, a path, a missing port, port 0 or above 65535).
CoordinatorAddress parseCoordinatorUrl(std::string_view url);

/// A failed call. what() is one line: "coordinator 127.0.0.1:1: connection refused",
/// "session 0123abcd01234567: not found (no session 0123abcd01234567)", "session ...: owner
/// token rejected (...)", "scene.levels.physics: must be an integer from 1 to 11, got 14".
class CoordinatorError : public std::runtime_error {
 public:
  CoordinatorError(const std::string& message, unsigned status, std::string code = {}, std::string field = {})
      : std::runtime_error(message), status_(status), code_(std::move(code)), field_(std::move(field)) {}
  /// The HTTP status; 0 when no response came back (unreachable, timed out, connection reset).
  unsigned status() const noexcept { return status_; }
  /// The API's error code ("not_found", "invalid_field", ...); empty when the coordinator sent
  /// none (no response, or a response that is not the API's).
  const std::string& code() const noexcept { return code_; }
  /// The request field at fault as the API names it ("scene.levels.physics", "endpoint", "body");
  /// empty when none.
  const std::string& field() const noexcept { return field_; }

 private:
  unsigned status_;
  std::string code_;
  std::string field_;
};

struct PointOfInterest {
  int level = 0;
  protocol::FaceId face = 0;
  friend bool operator==(const PointOfInterest&, const PointOfInterest&) = default;
};

/// A peer of a session as the coordinator lists it.
struct PeerInfo {
  PeerId id = 0;
  protocol::PeerRole role = protocol::PeerRole::Actor;
  protocol::Endpoint endpoint;  // its UDP address: where the other peers send tiles
  std::string endpointText;     // the same as the API wrote it, "127.0.0.1:41000"
  bool connected = false;       // whether its control WebSocket is open
  std::optional<PointOfInterest> pointOfInterest;
  nlohmann::json stats;         // its last heartbeat's figures by name; null before any
};

struct SessionInfo {
  std::string id;  // 16 lowercase hex characters
  std::string name;
  double heartbeatTimeoutSeconds = 0;
  protocol::Scene scene;    // validated, defaults filled in
  nlohmann::json sceneJson; // as the coordinator returned it
  bool hasGeometry = false;
  std::vector<PeerInfo> peers;
  std::uint64_t partitionVersion = 0;
};

struct CreatedSession {
  SessionInfo session;
  std::string ownerToken;  // 64 lowercase hex characters: the only way to upload, join or delete
  std::optional<std::string> viewerToken;  // a private session's: what its observers read it with
};

struct JoinRequest {
  protocol::PeerRole role = protocol::PeerRole::Actor;
  std::string endpoint;  // this peer's UDP endpoint, "HOST:PORT" (protocol/endpoint.hpp)
  std::optional<PointOfInterest> pointOfInterest;  // actors only
};

/// What a joined peer needs to take part: who it is, how to authenticate, whom to send to, and
/// which tiles it simulates.
struct JoinKit {
  PeerInfo self;
  std::string peerToken;   // for leave, heartbeats and the control WebSocket
  std::string sessionKey;  // hex of 32 bytes: the key of the UDP packets' MACs
  std::vector<PeerInfo> peers;  // the session's other peers
  protocol::PartitionPlan partition;
};

/// The answer to a poke: the actor that applies it and whether its control WebSocket took it.
struct PokeRouted {
  PeerId routedTo = 0;
  protocol::DistinctId node = 0;  // the physics grid's node nearest the poke
  std::uint32_t tile = 0;         // protocol::TileId::code of the tile owning it
  bool delivered = false;               // to routedTo's control WebSocket
  std::vector<PeerId> deliveredTo;      // every actor whose control WebSocket took it
};

struct ClientOptions {
  /// The limit of each step of a call (resolve, connect, send, receive), not of the call as a
  /// whole; a geometry upload of 64 MiB on a slow link needs more.
  std::chrono::milliseconds timeout{5000};
};

class CoordinatorClient {
 public:
  /// std::invalid_argument as parseCoordinatorUrl; connects to nothing yet.
  explicit CoordinatorClient(std::string_view url, ClientOptions options = {});
  ~CoordinatorClient();
  CoordinatorClient(CoordinatorClient&&) noexcept;
  CoordinatorClient& operator=(CoordinatorClient&&) noexcept;

  const CoordinatorAddress& address() const;
  /// The bearer token sent with every read (GET session, geometry, partition): a private
  /// session's reads need its viewer token, the owner's or a peer's. None by default.
  void useReadToken(std::string token);

  /// POST /sessions. `scene` is a scene file's JSON; the coordinator checks it as membrane-peer
  /// does (a fault is status 400 with the scene's field path, "scene.levels.physics").
  /// isPrivate: observers need the viewer token it returns (CreatedSession::viewerToken).
  CreatedSession createSession(const nlohmann::json& scene, std::optional<double> heartbeatTimeoutSeconds = {},
                               bool isPrivate = false);
  /// PUT /sessions/{id}/geometry: a .mgrid file of the scene's geometry.level (owner token).
  void uploadGeometry(const std::string& sessionId, const std::string& ownerToken, std::span<const std::byte> mgrid);
  /// GET /sessions/{id}/geometry, byte for byte (404 before an upload).
  std::vector<std::byte> downloadGeometry(const std::string& sessionId);
  /// GET /sessions/{id}.
  SessionInfo getSession(const std::string& sessionId);
  /// POST /sessions/{id}/peers (owner token).
  JoinKit join(const std::string& sessionId, const std::string& ownerToken, const JoinRequest& request);
  /// The session's peers with their UDP endpoints (the API has no route of its own for them:
  /// GET /sessions/{id}).
  std::vector<PeerInfo> listPeers(const std::string& sessionId);
  /// GET /sessions/{id}/partition.
  protocol::PartitionPlan getPartition(const std::string& sessionId);
  /// DELETE /sessions/{id}/peers/{peer} (the peer's own token, or the owner's).
  void leave(const std::string& sessionId, PeerId peer, const std::string& token);
  /// POST /sessions/{id}/pokes (the owner's or any peer's token).
  PokeRouted postPoke(const std::string& sessionId, const std::string& token, const protocol::Poke& poke);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace membrane::control
