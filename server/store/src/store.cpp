// The Store over SQLite's C API: one small RAII wrapper (Connection, with its prepared
// statements cached, and Statement, one use of a cached statement), the schema, and the Store's
// operations, every one of them SQL with bound parameters.
#include "membrane/store/store.hpp"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <span>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <utility>

namespace membrane::store {
namespace {

constexpr int kBusyTimeoutMs = 5000;
constexpr auto kInt64Max = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());

// Schema version 2 (kSchemaVersion). STRICT tables reject values of the wrong type; the CHECKs
// keep the unsigned fields in range, so reading them back needs no test. Children of a session
// name it by foreign key: a peer, partition or event of an unknown session is refused.
// sessions.event_count is the length of the session's log, so that trimming it to
// kMaxEventsPerSession costs an index probe rather than a count of 10000 rows per append.
// Version 1 kept the geometry in this file too (the table `geometry`) and had no
// sessions.viewer_token_hash; opening such a file moves the geometry into kGeometryFileName and
// adds the column (Impl::upgradeFromVersion1).
constexpr const char* kSchema[] = {
    R"sql(CREATE TABLE sessions (
  id                  TEXT NOT NULL PRIMARY KEY,
  name                TEXT NOT NULL,
  scene_json          TEXT NOT NULL,
  owner_token_hash    TEXT NOT NULL,
  session_key         TEXT NOT NULL,
  heartbeat_timeout_s REAL NOT NULL,
  created_at_ms       INTEGER NOT NULL,
  next_peer_id        INTEGER NOT NULL CHECK (next_peer_id BETWEEN 0 AND 4294967295),
  partition_version   INTEGER NOT NULL CHECK (partition_version >= 0),
  event_count         INTEGER NOT NULL DEFAULT 0 CHECK (event_count >= 0),
  viewer_token_hash   TEXT
) STRICT)sql",
    R"sql(CREATE TABLE peers (
  session_id             TEXT NOT NULL REFERENCES sessions (id) ON DELETE CASCADE,
  id                     INTEGER NOT NULL CHECK (id BETWEEN 0 AND 4294967295),
  role                   TEXT NOT NULL,
  endpoint               TEXT NOT NULL,
  token_hash             TEXT NOT NULL,
  point_of_interest_json TEXT,
  stats_json             TEXT,
  joined_at_ms           INTEGER NOT NULL,
  last_seen_at_ms        INTEGER NOT NULL,
  PRIMARY KEY (session_id, id)
) STRICT, WITHOUT ROWID)sql",
    R"sql(CREATE TABLE partitions (
  session_id TEXT NOT NULL PRIMARY KEY REFERENCES sessions (id) ON DELETE CASCADE,
  version    INTEGER NOT NULL CHECK (version >= 0),
  plan_json  TEXT NOT NULL
) STRICT)sql",
    R"sql(CREATE TABLE events (
  session_id TEXT NOT NULL REFERENCES sessions (id) ON DELETE CASCADE,
  seq        INTEGER NOT NULL CHECK (seq >= 0),
  time_ms    INTEGER NOT NULL,
  type       TEXT NOT NULL,
  json       TEXT NOT NULL,
  PRIMARY KEY (session_id, seq)
) STRICT, WITHOUT ROWID)sql",
    // PRAGMA takes no bound parameter; the literal must follow kSchemaVersion.
    "PRAGMA user_version = 2",
};
static_assert(kSchemaVersion == 2, "kSchema writes user_version 2");

// The geometry file's schema (its own user_version 1). No foreign key: the sessions are in the
// other file. The coordinator deletes a session's row after the session (deleteGeometry), and
// load() drops any row whose session is gone (a crash between the two deletes).
constexpr const char* kGeometrySchema[] = {
    R"sql(CREATE TABLE geometry (
  session_id TEXT NOT NULL PRIMARY KEY,
  mgrid      BLOB NOT NULL
) STRICT)sql",
    "PRAGMA user_version = 1",
};
constexpr int kGeometrySchemaVersion = 1;

class Connection;

// One use of a cached prepared statement: bind, step, read. It is reset (bindings cleared)
// when it goes out of scope, so an exception half-way leaves the statement ready for the next
// use and holds no read lock.
class Statement {
 public:
  Statement(Connection& db, sqlite3_stmt* stmt, bool& inUse, std::string_view what,
            std::string_view sessionId)
      : db_(db), stmt_(stmt), inUse_(inUse), what_(what), sessionId_(sessionId) {
    inUse_ = true;
  }
  ~Statement() {
    sqlite3_reset(stmt_);  // repeats the last step's error, already reported
    sqlite3_clear_bindings(stmt_);
    inUse_ = false;
  }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int index, std::string_view text) {
    // An empty string_view may have no data; a null pointer would bind NULL, not "".
    check(sqlite3_bind_text64(stmt_, index, text.data() != nullptr ? text.data() : "", text.size(),
                              SQLITE_TRANSIENT, SQLITE_UTF8));
    return *this;
  }
  Statement& bind(int index, const std::string& text) { return bind(index, std::string_view(text)); }
  Statement& bind(int index, const std::optional<std::string>& text) {
    if (!text) {
      check(sqlite3_bind_null(stmt_, index));
      return *this;
    }
    return bind(index, std::string_view(*text));
  }
  Statement& bind(int index, std::int64_t value) {
    check(sqlite3_bind_int64(stmt_, index, value));
    return *this;
  }
  Statement& bind(int index, std::uint64_t value) {
    // Callers check the range first (checkInt64); this is the one conversion.
    return bind(index, static_cast<std::int64_t>(value));
  }
  Statement& bind(int index, std::uint32_t value) { return bind(index, std::int64_t{value}); }
  Statement& bind(int index, double value) {
    check(sqlite3_bind_double(stmt_, index, value));
    return *this;
  }
  // IMPORTANT: not copied (64 MiB geometry): bytes must outlive this Statement.
  Statement& bindBlob(int index, std::span<const std::byte> bytes) {
    const void* data = bytes.data() != nullptr ? static_cast<const void*>(bytes.data()) : "";
    check(sqlite3_bind_blob64(stmt_, index, data, bytes.size(), SQLITE_STATIC));
    return *this;
  }

  /// True when a row is ready.
  bool step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    fail(rc);
  }
  /// Runs a statement that returns no row.
  void run() {
    while (step()) {
    }
  }

  std::int64_t integer(int column) const { return sqlite3_column_int64(stmt_, column); }
  double real(int column) const { return sqlite3_column_double(stmt_, column); }
  bool isNull(int column) const { return sqlite3_column_type(stmt_, column) == SQLITE_NULL; }
  std::string text(int column) const {
    // text before bytes (SQLite's rule); bytes counts embedded NULs too.
    const auto* data = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, column));
    const auto size = static_cast<std::size_t>(sqlite3_column_bytes(stmt_, column));
    return data != nullptr ? std::string(data, size) : std::string();
  }
  std::optional<std::string> optionalText(int column) const {
    if (isNull(column)) return std::nullopt;
    return text(column);
  }
  std::vector<std::byte> blob(int column) const {
    const auto* data = static_cast<const std::byte*>(sqlite3_column_blob(stmt_, column));
    const auto size = static_cast<std::size_t>(sqlite3_column_bytes(stmt_, column));
    return data != nullptr ? std::vector<std::byte>(data, data + size) : std::vector<std::byte>();
  }

 private:
  void check(int rc) {
    if (rc != SQLITE_OK) fail(rc);
  }
  [[noreturn]] void fail(int rc);

  Connection& db_;
  sqlite3_stmt* stmt_;
  bool& inUse_;
  std::string_view what_;
  std::string_view sessionId_;
};

// The one connection, and its prepared statements, prepared on first use and kept until close.
class Connection {
 public:
  explicit Connection(std::filesystem::path file) : file_(std::move(file)) {
    // NOMUTEX: each connection is used by one thread at a time (the main file's under the
    // coordinator's lock, the geometry file's under Store::Impl::geometryMutex).
    const int rc = sqlite3_open_v2(file_.c_str(), &db_,
                                   SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX,
                                   nullptr);
    if (rc != SQLITE_OK) {
      const std::string message = db_ != nullptr ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
      sqlite3_close(db_);
      db_ = nullptr;
      throw std::runtime_error(describe("open", {}, rc, message));
    }
    sqlite3_extended_result_codes(db_, 1);
    if (const int timeout = sqlite3_busy_timeout(db_, kBusyTimeoutMs); timeout != SQLITE_OK) {
      const std::string message = describe("open (busy timeout)", {}, timeout, sqlite3_errmsg(db_));
      sqlite3_close(db_);
      throw std::runtime_error(message);
    }
  }
  ~Connection() {
    for (auto& [sql, cached] : cache_) sqlite3_finalize(cached.stmt);
    sqlite3_close(db_);
  }
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  /// sql must be a constant: values go in through Statement::bind.
  Statement prepare(std::string_view what, std::string_view sessionId, std::string_view sql) {
    auto it = cache_.find(sql);
    if (it == cache_.end()) {
      sqlite3_stmt* stmt = nullptr;
      const int rc = sqlite3_prepare_v3(db_, sql.data(), static_cast<int>(sql.size()),
                                        SQLITE_PREPARE_PERSISTENT, &stmt, nullptr);
      if (rc != SQLITE_OK) fail(what, sessionId, rc);
      it = cache_.emplace(std::string(sql), Cached{stmt, false}).first;
    }
    // A statement is stepped by one Statement at a time; nesting the same SQL is our bug.
    if (it->second.inUse)
      throw std::logic_error("membrane::store: " + std::string(what) + ": statement already in use");
    return Statement(*this, it->second.stmt, it->second.inUse, what, sessionId);
  }

  /// For statements run once (the schema) or on the error path: not cached.
  void exec(std::string_view what, const char* sql) {
    check(what, sqlite3_exec(db_, sql, nullptr, nullptr, nullptr));
  }

  void check(std::string_view what, int rc) const {
    if (rc != SQLITE_OK) fail(what, {}, rc);
  }
  [[noreturn]] void fail(std::string_view what, std::string_view sessionId, int rc) const {
    throw std::runtime_error(describe(what, sessionId, rc, sqlite3_errmsg(db_)));
  }

  sqlite3* handle() const { return db_; }
  const std::filesystem::path& file() const { return file_; }

 private:
  std::string describe(std::string_view what, std::string_view sessionId, int rc,
                       const std::string& message) const {
    std::string text = "membrane::store: " + std::string(what);
    if (!sessionId.empty()) text += " (session '" + std::string(sessionId) + "')";
    text += " failed on '" + file_.string() + "': " + message;
    if ((rc & 0xff) == SQLITE_NOTADB)
      text += " (not an SQLite database: move it away or choose another --data directory)";
    return text;
  }

  struct Cached {
    sqlite3_stmt* stmt;
    bool inUse;
  };
  std::filesystem::path file_;
  sqlite3* db_ = nullptr;
  std::map<std::string, Cached, std::less<>> cache_;  // std::map: Statement keeps &inUse
};

void Statement::fail(int rc) { db_.fail(what_, sessionId_, rc); }

void checkInt64(std::uint64_t value, const char* field) {
  if (value > kInt64Max)
    throw std::invalid_argument("membrane::store: " + std::string(field) + " " +
                                std::to_string(value) + " exceeds 2^63 - 1 (SQLite integers are signed)");
}

/// dataDir/coordinator.lock, held (flock, exclusive) while a Store has the directory open: two
/// coordinators on one directory would each keep their own state in memory and overwrite each
/// other's rows. The kernel drops the lock when the process ends, however it ends; the file
/// stays and holds the pid of the last holder, for the message.
class DirectoryLock {
 public:
  explicit DirectoryLock(const std::filesystem::path& dataDir) : path_(dataDir / "coordinator.lock") {
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw error("cannot open", errno);
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      const int code = errno;
      std::string holder = readHolder();
      ::close(fd_);
      if (code == EWOULDBLOCK) {
        throw std::runtime_error("membrane::store: '" + dataDir.string() + "' is in use by another coordinator" +
                                 (holder.empty() ? "" : " (pid " + holder + ")") +
                                 "; stop it or give this one another data directory");
      }
      throw error("cannot lock", code);
    }
    const std::string pid = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
      const int code = errno;
      ::close(fd_);
      throw error("cannot write", code);
    }
  }
  ~DirectoryLock() { ::close(fd_); }
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;

 private:
  std::runtime_error error(const char* what, int code) const {
    return std::runtime_error("membrane::store: " + std::string(what) + " '" + path_.string() + "': " + std::strerror(code));
  }
  std::string readHolder() const {
    char text[32] = {};
    const ssize_t n = ::pread(fd_, text, sizeof text - 1, 0);
    std::string pid(text, n > 0 ? static_cast<std::size_t>(n) : 0);
    while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
    return pid.find_first_not_of("0123456789") == std::string::npos ? pid : std::string();
  }

  std::filesystem::path path_;
  int fd_ = -1;
};

/// One SQLite file of the store: its connection, its schema and its transactions.
struct File {
  Connection db;
  int depth = 0;  // nesting of transaction(): 0 none, 1 BEGIN, > 1 savepoints inside it

  /// Opens (creating) the file with the schema `schema` (ending in its PRAGMA user_version =
  /// `version`). A file of a version from `oldest` up to `version` is opened as it is (the
  /// caller upgrades it); a newer one, another program's database and a file that is not SQLite
  /// are refused as they were found. WAL mode, synchronous=NORMAL.
  File(std::filesystem::path file, std::span<const char* const> schema, std::int64_t version)
      : db(std::move(file)), schema_(schema), version_(version) {
    db.prepare("open (foreign_keys)", {}, "PRAGMA foreign_keys = ON").run();
    // Read before anything writes: a file that is not ours is refused as it was found. This is
    // the first read of the file, where one that is not SQLite fails.
    found = schemaVersion();
    if (found > version_)
      throw std::runtime_error("membrane::store: '" + db.file().string() + "' has schema version " +
                               std::to_string(found) + ", newer than this coordinator's " +
                               std::to_string(version_) + "; run a newer membrane-coordinator");
    if (found == 0 && schemaObjects() != 0) refuseForeign();
    {
      auto mode = db.prepare("open (journal_mode)", {}, "PRAGMA journal_mode = WAL");
      const std::string got = mode.step() ? mode.text(0) : std::string();
      if (got != "wal")
        throw std::runtime_error("membrane::store: cannot switch '" + db.file().string() +
                                 "' to WAL mode (journal_mode is '" + got + "')");
    }
    db.prepare("open (synchronous)", {}, "PRAGMA synchronous = NORMAL").run();
    // Debian builds SQLite with SECURE_DELETE, which zeroes every freed page: deleting a 64 MiB
    // geometry would write 64 MiB more. FAST zeroes only what costs no extra I/O.
    db.prepare("open (secure_delete)", {}, "PRAGMA secure_delete = FAST").run();
    // A 64 MiB geometry upload grows the WAL to 64 MiB; give the space back after checkpoints.
    db.prepare("open (journal_size_limit)", {}, "PRAGMA journal_size_limit = 8388608").run();
    if (found == 0) createSchema();
  }

  ~File() {
    // Best effort: closing the last connection checkpoints too; TRUNCATE also empties the WAL.
    sqlite3_wal_checkpoint_v2(db.handle(), nullptr, SQLITE_CHECKPOINT_TRUNCATE, nullptr, nullptr);
  }
  File(const File&) = delete;
  File& operator=(const File&) = delete;

  /// The schema version the file had when it was opened (0: it was new).
  std::int64_t found = 0;

  std::int64_t schemaVersion() {
    auto query = db.prepare("open (user_version)", {}, "PRAGMA user_version");
    return query.step() ? query.integer(0) : 0;
  }
  std::int64_t schemaObjects() {
    auto query = db.prepare("open (schema)", {}, "SELECT count(*) FROM sqlite_schema");
    return query.step() ? query.integer(0) : 0;
  }
  [[noreturn]] void refuseForeign() const {
    // user_version 0 with tables: another program's database; do not add ours to it.
    throw std::runtime_error("membrane::store: '" + db.file().string() +
                             "' holds tables but no membrane schema version; not a coordinator "
                             "database");
  }

  void createSchema() {
    transaction([&] {
      // Under the write lock: another process may have created it since we looked.
      if (schemaVersion() == version_) return;
      if (schemaObjects() != 0) refuseForeign();
      for (const char* sql : schema_) db.exec("open (create schema)", sql);
    });
  }

  void begin() {
    if (depth == 0) {
      // IMMEDIATE: take the write lock now, so no statement inside fails with SQLITE_BUSY.
      db.prepare("begin transaction", {}, "BEGIN IMMEDIATE").run();
    } else {
      db.prepare("begin transaction", {}, "SAVEPOINT nested").run();
    }
    ++depth;
  }
  void commit() {
    if (depth == 1) {
      db.prepare("commit", {}, "COMMIT").run();
    } else {
      db.prepare("commit", {}, "RELEASE nested").run();
    }
    --depth;
  }
  void rollback() noexcept {
    if (depth == 0) return;
    // Not through the cache (it may allocate); errors are ignored: the exception that brought
    // us here is the one to report. SQLite may already have rolled back (SQLITE_FULL, ...).
    if (depth == 1) {
      if (sqlite3_get_autocommit(db.handle()) == 0)
        sqlite3_exec(db.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
    } else {
      sqlite3_exec(db.handle(), "ROLLBACK TO nested; RELEASE nested", nullptr, nullptr, nullptr);
    }
    --depth;
  }
  template <class F>
  void transaction(F&& f) {
    begin();
    try {
      f();
      commit();
    } catch (...) {
      rollback();
      throw;
    }
  }

 private:
  std::span<const char* const> schema_;
  std::int64_t version_;
};

}  // namespace

struct Store::Impl {
  DirectoryLock lock;  // first in, last out: the databases are closed before the lock goes
  File main;           // sessions, peers, partitions, events: used under the caller's lock
  // The geometry: its own file and connection, used under geometryMutex only, so that a 64 MiB
  // transfer holds neither the caller's lock nor the main file's write lock.
  std::mutex geometryMutex;
  File geometry;

  explicit Impl(const std::filesystem::path& dataDir)
      : lock(dataDir),
        main(dataDir / kFileName, kSchema, kSchemaVersion),
        geometry(dataDir / kGeometryFileName, kGeometrySchema, kGeometrySchemaVersion) {
    if (main.found == 1) upgradeFromVersion1();
  }

  /// Schema version 1 kept the geometry in the main file: copies each row into the geometry
  /// file (committed there first), then drops the table, adds sessions.viewer_token_hash and
  /// marks the main file version 2, in one transaction. A crash half-way leaves a version 1
  /// file, and the next open copies again.
  void upgradeFromVersion1() {
    main.transaction([&] {
      if (main.schemaVersion() != 1) return;  // another process did it since we looked
      {
        auto rows = main.db.prepare("open (upgrade: move geometry out)", {}, "SELECT session_id, mgrid FROM geometry");
        while (rows.step()) {
          const std::string id = rows.text(0);
          putGeometry(id, rows.blob(1));
        }
      }
      main.db.exec("open (upgrade: move geometry out)", "DROP TABLE geometry");
      main.db.exec("open (upgrade: viewer tokens)", "ALTER TABLE sessions ADD COLUMN viewer_token_hash TEXT");
      main.db.exec("open (upgrade)", "PRAGMA user_version = 2");
    });
  }

  void putGeometry(const std::string& sessionId, std::span<const std::byte> mgrid) {
    geometry.db
        .prepare("putGeometry", sessionId,
                 "INSERT INTO geometry (session_id, mgrid) VALUES (?1, ?2) "
                 "ON CONFLICT (session_id) DO UPDATE SET mgrid = excluded.mgrid")
        .bind(1, sessionId)
        .bindBlob(2, mgrid)
        .run();
  }
};

Store::Store(const std::filesystem::path& dataDir) {
  std::error_code ec;
  std::filesystem::create_directories(dataDir, ec);
  if (ec)
    throw std::runtime_error("membrane::store: cannot create data directory '" + dataDir.string() +
                             "': " + ec.message());
  impl_ = std::make_unique<Impl>(dataDir);
}

Store::~Store() = default;
Store::Store(Store&&) noexcept = default;
Store& Store::operator=(Store&&) noexcept = default;

Store::Impl& Store::impl() const {
  if (!impl_) throw std::logic_error("membrane::store: use of a moved-from Store");
  return *impl_;
}

const std::filesystem::path& Store::file() const { return impl().main.db.file(); }

void Store::putSession(const SessionRecord& s) {
  if (!std::isfinite(s.heartbeatTimeoutSeconds))
    throw std::invalid_argument("membrane::store: session '" + s.id +
                                "': heartbeatTimeoutSeconds is not finite");
  checkInt64(s.partitionVersion, "partitionVersion");
  impl()
      .main.db
      .prepare("putSession", s.id,
               "INSERT INTO sessions (id, name, scene_json, owner_token_hash, session_key, "
               "heartbeat_timeout_s, created_at_ms, next_peer_id, partition_version, viewer_token_hash) "
               "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10) "
               // An upsert, not INSERT OR REPLACE: REPLACE deletes the row first, and the
               // cascade would take the session's peers, geometry and events with it.
               "ON CONFLICT (id) DO UPDATE SET name = excluded.name, "
               "scene_json = excluded.scene_json, owner_token_hash = excluded.owner_token_hash, "
               "session_key = excluded.session_key, "
               "heartbeat_timeout_s = excluded.heartbeat_timeout_s, "
               "created_at_ms = excluded.created_at_ms, next_peer_id = excluded.next_peer_id, "
               "partition_version = excluded.partition_version, viewer_token_hash = excluded.viewer_token_hash")
      .bind(1, s.id)
      .bind(2, s.name)
      .bind(3, s.sceneJson)
      .bind(4, s.ownerTokenHash)
      .bind(5, s.sessionKey)
      .bind(6, s.heartbeatTimeoutSeconds)
      .bind(7, s.createdAtMs)
      .bind(8, s.nextPeerId)
      .bind(9, s.partitionVersion)
      .bind(10, s.viewerTokenHash)
      .run();
}

void Store::deleteSession(const std::string& id) {
  Impl& impl = this->impl();
  // Explicit deletes rather than relying on the cascade alone: the children go even if a
  // future schema loses a REFERENCES clause.
  impl.main.transaction([&] {
    impl.main.db.prepare("deleteSession", id, "DELETE FROM events WHERE session_id = ?1").bind(1, id).run();
    impl.main.db.prepare("deleteSession", id, "DELETE FROM peers WHERE session_id = ?1").bind(1, id).run();
    impl.main.db.prepare("deleteSession", id, "DELETE FROM partitions WHERE session_id = ?1").bind(1, id).run();
    impl.main.db.prepare("deleteSession", id, "DELETE FROM sessions WHERE id = ?1").bind(1, id).run();
  });
}

void Store::putGeometry(const std::string& sessionId, std::span<const std::byte> mgrid) {
  if (mgrid.size() > kMaxGeometryBytes)
    throw std::invalid_argument("membrane::store: geometry of session '" + sessionId + "' has " +
                                std::to_string(mgrid.size()) + " bytes, more than " +
                                std::to_string(kMaxGeometryBytes));
  Impl& impl = this->impl();
  std::lock_guard lock(impl.geometryMutex);
  impl.putGeometry(sessionId, mgrid);
}

std::optional<std::vector<std::byte>> Store::geometry(const std::string& sessionId) const {
  Impl& impl = this->impl();
  std::lock_guard lock(impl.geometryMutex);
  auto query = impl.geometry.db.prepare("geometry", sessionId, "SELECT mgrid FROM geometry WHERE session_id = ?1");
  query.bind(1, sessionId);
  if (!query.step()) return std::nullopt;
  return query.blob(0);
}

bool Store::hasGeometry(const std::string& sessionId) const {
  Impl& impl = this->impl();
  std::lock_guard lock(impl.geometryMutex);
  auto query = impl.geometry.db.prepare("hasGeometry", sessionId, "SELECT 1 FROM geometry WHERE session_id = ?1");
  query.bind(1, sessionId);
  return query.step();
}

void Store::deleteGeometry(const std::string& sessionId) {
  Impl& impl = this->impl();
  std::lock_guard lock(impl.geometryMutex);
  impl.geometry.db.prepare("deleteGeometry", sessionId, "DELETE FROM geometry WHERE session_id = ?1")
      .bind(1, sessionId)
      .run();
}

void Store::putPeer(const PeerRecord& p) {
  impl()
      .main.db
      .prepare("putPeer", p.sessionId,
               "INSERT INTO peers (session_id, id, role, endpoint, token_hash, "
               "point_of_interest_json, stats_json, joined_at_ms, last_seen_at_ms) "
               "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9) "
               "ON CONFLICT (session_id, id) DO UPDATE SET role = excluded.role, "
               "endpoint = excluded.endpoint, token_hash = excluded.token_hash, "
               "point_of_interest_json = excluded.point_of_interest_json, "
               "stats_json = excluded.stats_json, joined_at_ms = excluded.joined_at_ms, "
               "last_seen_at_ms = excluded.last_seen_at_ms")
      .bind(1, p.sessionId)
      .bind(2, p.id)
      .bind(3, p.role)
      .bind(4, p.endpoint)
      .bind(5, p.tokenHash)
      .bind(6, p.pointOfInterestJson)
      .bind(7, p.statsJson)
      .bind(8, p.joinedAtMs)
      .bind(9, p.lastSeenAtMs)
      .run();
}

void Store::deletePeer(const std::string& sessionId, std::uint32_t peerId) {
  impl()
      .main.db.prepare("deletePeer", sessionId, "DELETE FROM peers WHERE session_id = ?1 AND id = ?2")
      .bind(1, sessionId)
      .bind(2, peerId)
      .run();
}

void Store::putPartition(const std::string& sessionId, std::uint64_t version,
                         const std::string& planJson) {
  checkInt64(version, "partition version");
  Impl& impl = this->impl();
  impl.main.transaction([&] {
    impl.main.db
        .prepare("putPartition", sessionId,
                 "INSERT INTO partitions (session_id, version, plan_json) VALUES (?1, ?2, ?3) "
                 "ON CONFLICT (session_id) DO UPDATE SET version = excluded.version, "
                 "plan_json = excluded.plan_json")
        .bind(1, sessionId)
        .bind(2, version)
        .bind(3, planJson)
        .run();
    impl.main.db
        .prepare("putPartition", sessionId,
                 "UPDATE sessions SET partition_version = ?2 WHERE id = ?1")
        .bind(1, sessionId)
        .bind(2, version)
        .run();
  });
}

void Store::appendEvent(const EventRecord& e) {
  checkInt64(e.seq, "event seq");
  Impl& impl = this->impl();
  impl.main.transaction([&] {
    impl.main.db
        .prepare("appendEvent", e.sessionId,
                 "INSERT INTO events (session_id, seq, time_ms, type, json) "
                 "VALUES (?1, ?2, ?3, ?4, ?5)")
        .bind(1, e.sessionId)
        .bind(2, e.seq)
        .bind(3, e.timeMs)
        .bind(4, e.type)
        .bind(5, e.json)
        .run();
    std::int64_t count = 0;
    {
      auto query = impl.main.db.prepare(
          "appendEvent", e.sessionId,
          "UPDATE sessions SET event_count = event_count + 1 WHERE id = ?1 RETURNING event_count");
      query.bind(1, e.sessionId);
      if (query.step()) count = query.integer(0);
      query.run();  // RETURNING: step to the end before the next statement
    }
    const auto excess = count - static_cast<std::int64_t>(kMaxEventsPerSession);
    if (excess <= 0) return;
    // Deletes the excess oldest: every seq up to the excess-th lowest. (The same as
    // "seq IN (SELECT ... LIMIT excess)", which with foreign keys on costs 40 times more.)
    impl.main.db
        .prepare("appendEvent (trim)", e.sessionId,
                 "DELETE FROM events WHERE session_id = ?1 AND seq <= "
                 "(SELECT seq FROM events WHERE session_id = ?1 ORDER BY seq LIMIT 1 OFFSET ?2)")
        .bind(1, e.sessionId)
        .bind(2, excess - 1)
        .run();
    impl.main.db
        .prepare("appendEvent (trim)", e.sessionId,
                 "UPDATE sessions SET event_count = event_count - ?2 WHERE id = ?1")
        .bind(1, e.sessionId)
        .bind(2, excess)
        .run();
  });
}

std::vector<EventRecord> Store::events(const std::string& sessionId, std::uint64_t afterSeq,
                                       std::size_t limit) const {
  std::vector<EventRecord> result;
  if (afterSeq >= kInt64Max || limit == 0) return result;  // no seq can follow
  auto query = impl().main.db.prepare("events", sessionId,
                                 "SELECT seq, time_ms, type, json FROM events "
                                 "WHERE session_id = ?1 AND seq > ?2 ORDER BY seq LIMIT ?3");
  query.bind(1, sessionId)
      .bind(2, afterSeq)
      .bind(3, std::min<std::uint64_t>(limit, kInt64Max));
  while (query.step()) {
    result.push_back(EventRecord{sessionId, static_cast<std::uint64_t>(query.integer(0)),
                                 query.integer(1), query.text(2), query.text(3)});
  }
  return result;
}

Snapshot Store::load() const {
  Impl& impl = this->impl();
  Snapshot snapshot;
  // One transaction: the reads of the main file see one state of it.
  impl.main.transaction([&] {
    {
      auto query = impl.main.db.prepare(
          "load (sessions)", {},
          "SELECT id, name, scene_json, owner_token_hash, session_key, heartbeat_timeout_s, "
          "created_at_ms, next_peer_id, partition_version, viewer_token_hash, "
          "(SELECT max(seq) FROM events WHERE events.session_id = sessions.id), "
          "(SELECT max(time_ms) FROM events WHERE events.session_id = sessions.id) "
          "FROM sessions ORDER BY created_at_ms, id");
      while (query.step()) {
        SessionRecord& s = snapshot.sessions.emplace_back();
        s.id = query.text(0);
        s.name = query.text(1);
        s.sceneJson = query.text(2);
        s.ownerTokenHash = query.text(3);
        s.sessionKey = query.text(4);
        s.heartbeatTimeoutSeconds = query.real(5);
        s.createdAtMs = query.integer(6);
        s.nextPeerId = static_cast<std::uint32_t>(query.integer(7));
        s.partitionVersion = static_cast<std::uint64_t>(query.integer(8));
        s.viewerTokenHash = query.optionalText(9);
        snapshot.lastEventSeq[s.id] = static_cast<std::uint64_t>(query.integer(10));  // NULL -> 0
        if (!query.isNull(11)) snapshot.lastEventTimeMs[s.id] = query.integer(11);
      }
    }
    {
      auto query = impl.main.db.prepare(
          "load (peers)", {},
          "SELECT session_id, id, role, endpoint, token_hash, point_of_interest_json, stats_json, "
          "joined_at_ms, last_seen_at_ms FROM peers ORDER BY session_id, id");
      while (query.step()) {
        snapshot.peers.push_back(PeerRecord{query.text(0),
                                            static_cast<std::uint32_t>(query.integer(1)),
                                            query.text(2), query.text(3), query.text(4),
                                            query.optionalText(5), query.optionalText(6),
                                            query.integer(7), query.integer(8)});
      }
    }
    {
      auto query = impl.main.db.prepare("load (partitions)", {},
                                   "SELECT session_id, plan_json FROM partitions");
      while (query.step()) snapshot.partitionJson.emplace(query.text(0), query.text(1));
    }
  });
  // The geometry file: the sessions that have some; a row of a session that is gone (a crash
  // between deleteSession and deleteGeometry) is dropped here.
  std::lock_guard lock(impl.geometryMutex);
  std::vector<std::string> orphans;
  {
    auto query = impl.geometry.db.prepare("load (geometry)", {}, "SELECT session_id FROM geometry");
    while (query.step()) {
      std::string id = query.text(0);
      if (snapshot.lastEventSeq.count(id) != 0) {
        snapshot.sessionsWithGeometry.insert(std::move(id));
      } else {
        orphans.push_back(std::move(id));
      }
    }
  }
  for (const std::string& id : orphans) {
    impl.geometry.db.prepare("load (drop orphan geometry)", id, "DELETE FROM geometry WHERE session_id = ?1")
        .bind(1, id)
        .run();
  }
  return snapshot;
}

void Store::checkpoint() {
  Impl& impl = this->impl();
  if (impl.main.depth != 0)
    throw std::logic_error("membrane::store: checkpoint() inside a transaction");
  impl.main.db.check("checkpoint", sqlite3_wal_checkpoint_v2(impl.main.db.handle(), nullptr,
                                                             SQLITE_CHECKPOINT_TRUNCATE, nullptr, nullptr));
  std::lock_guard lock(impl.geometryMutex);
  impl.geometry.db.check("checkpoint", sqlite3_wal_checkpoint_v2(impl.geometry.db.handle(), nullptr,
                                                                 SQLITE_CHECKPOINT_TRUNCATE, nullptr, nullptr));
}

void Store::beginTransaction() { impl().main.begin(); }
void Store::commitTransaction() { impl().main.commit(); }
void Store::rollbackTransaction() noexcept {
  if (impl_) impl_->main.rollback();
}

}  // namespace membrane::store
