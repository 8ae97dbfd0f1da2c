#pragma once
// membrane::store: the coordinator's persistence (DESIGN.md, "Parts"). Sessions, peers,
// partitions and event logs live in one SQLite file, DATA_DIR/coordinator.sqlite; the sessions'
// geometry lives in another, DATA_DIR/geometry.sqlite. Both are in WAL mode, so that a
// restarted coordinator loses no session and reconnecting peers carry on.
//
// Plain data in, plain data out: the coordinator keeps its own state in memory, writes every
// change through to the Store, and rebuilds its state from load() when it starts. The Store
// knows nothing of HTTP or JSON; JSON values are stored as the text the coordinator gives.
// Uses SQLite's C API only (hidden behind a pimpl); depends on nothing of ours but protocol/.
//
// IMPORTANT: a Store is not thread-safe, except for its geometry. It owns one SQLite connection
// to the main file, opened without SQLite's own mutex; the coordinator calls it under its own
// lock, one thread at a time. The geometry methods (putGeometry, geometry, hasGeometry,
// deleteGeometry) use a connection of their own to the geometry file, under a mutex of their
// own: they may be called from any thread, at any time, without the caller's lock, so that a
// 64 MiB transfer holds up nothing else. They are never part of a transaction().

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

namespace membrane::store {

/// The files inside the data directory.
inline constexpr const char* kFileName = "coordinator.sqlite";
inline constexpr const char* kGeometryFileName = "geometry.sqlite";
/// The schema this build writes, kept in PRAGMA user_version; a newer file is refused. A file of
/// version 1 (the geometry inside it, no viewer tokens) is upgraded when it is opened: its
/// geometry moves out and sessions get viewer_token_hash.
inline constexpr int kSchemaVersion = 2;
/// The event log of a session keeps only its newest events (by seq).
inline constexpr std::size_t kMaxEventsPerSession = 10000;
/// The largest geometry (.mgrid) accepted, as the API's upload limit.
inline constexpr std::size_t kMaxGeometryBytes = std::size_t{64} << 20;

/// Integers that SQLite keeps as signed 64-bit values (uint64 fields, seq) must not exceed
/// INT64_MAX; heartbeatTimeoutSeconds must be finite (SQLite turns NaN into NULL). A record
/// that breaks either gets std::invalid_argument.
struct SessionRecord {
  std::string id;
  std::string name;
  std::string sceneJson;
  std::string ownerTokenHash;
  std::string sessionKey;  // 64 hex
  double heartbeatTimeoutSeconds = 2.0;
  std::int64_t createdAtMs = 0;  // Unix time
  std::uint32_t nextPeerId = 1;
  std::uint64_t partitionVersion = 0;
  std::optional<std::string> viewerTokenHash;  // a private session's: observers need its token
  friend bool operator==(const SessionRecord&, const SessionRecord&) = default;
};

struct PeerRecord {
  std::string sessionId;
  std::uint32_t id = 0;
  std::string role;      // "actor" | "viewer"
  std::string endpoint;  // host:port
  std::string tokenHash;
  std::optional<std::string> pointOfInterestJson;  // null and "" are kept apart
  std::optional<std::string> statsJson;
  std::int64_t joinedAtMs = 0;
  std::int64_t lastSeenAtMs = 0;
  friend bool operator==(const PeerRecord&, const PeerRecord&) = default;
};

struct EventRecord {
  std::string sessionId;
  std::uint64_t seq = 0;  // per session, from 1
  std::int64_t timeMs = 0;
  std::string type;
  std::string json;  // the whole event as the API sends it
  friend bool operator==(const EventRecord&, const EventRecord&) = default;
};

/// Everything but geometry blobs and events. Ordered: sessions by (createdAtMs, id), peers by
/// (sessionId, id).
struct Snapshot {
  std::vector<SessionRecord> sessions;
  std::vector<PeerRecord> peers;
  std::map<std::string, std::string> partitionJson;  // by session, those with a partition
  std::map<std::string, std::uint64_t> lastEventSeq;  // by session, every session (0: no event)
  std::map<std::string, std::int64_t> lastEventTimeMs;  // by session, those with a logged event
  std::set<std::string> sessionsWithGeometry;
  friend bool operator==(const Snapshot&, const Snapshot&) = default;
};

/// Every failure of SQLite or of the file system is a std::runtime_error naming the operation,
/// the file and SQLite's message (for example a peer or event of an unknown session: "FOREIGN
/// KEY constraint failed"). Each write outside transaction() is atomic on its own.
class Store {
 public:
  /// Opens (creating) dataDir/coordinator.sqlite and dataDir/geometry.sqlite, creating dataDir
  /// if missing, and upgrades a version 1 file (moving its geometry out). WAL mode,
  /// synchronous=NORMAL (a commit survives a crash of the process, not necessarily of the
  /// machine), foreign keys on, a 5 s busy timeout. std::runtime_error naming the file when it
  /// is not an SQLite database or its schema version is newer than this build's, or when
  /// another Store (in this process or another) has dataDir open: it holds
  /// dataDir/coordinator.lock while it lives.
  explicit Store(const std::filesystem::path& dataDir);
  /// Checkpoints the WAL into the database (wal_checkpoint(TRUNCATE)) and closes; never throws.
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;
  /// A moved-from Store may only be destroyed or assigned to.
  Store(Store&&) noexcept;
  Store& operator=(Store&&) noexcept;

  const std::filesystem::path& file() const;

  /// Inserts or updates (nextPeerId, partitionVersion and all). Updating keeps the session's
  /// peers, geometry, partition and events.
  void putSession(const SessionRecord& session);
  /// Removes the session and everything of it in the main file (peers, partition, events);
  /// no-op if absent. Its geometry is deleteGeometry's (the other file, the other lock): call it
  /// after, without the caller's lock. What a crash in between leaves, load() drops.
  void deleteSession(const std::string& id);

  /// The geometry file: thread-safe, without the caller's lock (see the top of this file).
  /// Inserts or replaces; std::invalid_argument above kMaxGeometryBytes. The store does not
  /// check that the session exists (it is in the other file); load() drops the geometry of a
  /// session that is gone.
  void putGeometry(const std::string& sessionId, std::span<const std::byte> mgrid);
  std::optional<std::vector<std::byte>> geometry(const std::string& sessionId) const;
  bool hasGeometry(const std::string& sessionId) const;
  /// No-op if absent.
  void deleteGeometry(const std::string& sessionId);

  /// Inserts or updates.
  void putPeer(const PeerRecord& peer);
  /// No-op if absent.
  void deletePeer(const std::string& sessionId, std::uint32_t peerId);

  /// Inserts or replaces the session's plan and sets its SessionRecord::partitionVersion to
  /// version, so the two never disagree.
  void putPartition(const std::string& sessionId, std::uint64_t version, const std::string& planJson);

  /// Appends to the session's log, then drops its oldest events (lowest seq) beyond
  /// kMaxEventsPerSession. A seq already logged is a runtime_error (UNIQUE constraint), and so
  /// is an event of a deleted session: session_deleted is streamed, never logged.
  void appendEvent(const EventRecord& event);
  /// At most limit events with seq > afterSeq, in increasing seq.
  std::vector<EventRecord> events(const std::string& sessionId, std::uint64_t afterSeq,
                                  std::size_t limit) const;

  /// Everything but geometry blobs and events; drops the geometry of sessions that are gone.
  Snapshot load() const;

  /// Runs f in one transaction (BEGIN IMMEDIATE ... COMMIT) and returns what it returns; an
  /// exception from f (or a failed COMMIT) rolls everything back and propagates. Calls nest
  /// (an inner call is a savepoint), so several changes can go in as one: a peer leaves, its
  /// session's new partition and the event.
  template <class F>
  std::invoke_result_t<F&> transaction(F&& f) {
    beginTransaction();
    try {
      if constexpr (std::is_void_v<std::invoke_result_t<F&>>) {
        f();
        commitTransaction();
      } else {
        auto result = f();
        commitTransaction();
        return result;
      }
    } catch (...) {
      rollbackTransaction();
      throw;
    }
  }

  /// Copies each file's WAL into it and truncates the WAL. Not inside transaction().
  void checkpoint();

 private:
  void beginTransaction();
  void commitTransaction();
  void rollbackTransaction() noexcept;

  struct Impl;
  Impl& impl() const;  // std::logic_error on a moved-from Store
  std::unique_ptr<Impl> impl_;
};

}  // namespace membrane::store
