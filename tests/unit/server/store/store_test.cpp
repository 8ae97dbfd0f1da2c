// membrane::store against real files in a temporary directory: round trips of every record,
// restarts, WAL durability after a crash-like exit, trimming and paging of the event log,
// transactions, refused files and hostile strings. Counts and pragmas are read back through
// SQLite's C API directly (RawDb), not through the Store under test.
#include "membrane/store/store.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <functional>
#include <fstream>
#include <limits>
#include <optional>
#include <random>
#include <atomic>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace fs = std::filesystem;
using namespace membrane::store;

namespace {

// An independent reader of the file, on its own connection.
class RawDb {
 public:
  explicit RawDb(const fs::path& file) {
    if (sqlite3_open_v2(file.c_str(), &db_, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK)
      throw std::runtime_error("RawDb: cannot open " + file.string());
  }
  ~RawDb() { sqlite3_close(db_); }
  RawDb(const RawDb&) = delete;
  RawDb& operator=(const RawDb&) = delete;

  std::string text(const std::string& sql) const {
    sqlite3_stmt* stmt = nullptr;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &stmt, nullptr) != SQLITE_OK)
      throw std::runtime_error("RawDb: " + sql + ": " + sqlite3_errmsg(db_));
    std::string result;
    if (sqlite3_step(stmt) == SQLITE_ROW && sqlite3_column_text(stmt, 0) != nullptr)
      result.assign(reinterpret_cast<const char*>(sqlite3_column_text(stmt, 0)),
                    static_cast<std::size_t>(sqlite3_column_bytes(stmt, 0)));
    sqlite3_finalize(stmt);
    return result;
  }
  std::int64_t count(const std::string& table, const std::string& sessionId) const {
    const std::string column = table == "sessions" ? "id" : "session_id";
    sqlite3_stmt* stmt = nullptr;
    const std::string sql = "SELECT count(*) FROM " + table + " WHERE " + column + " = ?1";
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &stmt, nullptr) != SQLITE_OK)
      throw std::runtime_error("RawDb: " + sql + ": " + sqlite3_errmsg(db_));
    sqlite3_bind_text(stmt, 1, sessionId.data(), static_cast<int>(sessionId.size()), SQLITE_TRANSIENT);
    std::int64_t n = -1;
    if (sqlite3_step(stmt) == SQLITE_ROW) n = sqlite3_column_int64(stmt, 0);
    sqlite3_finalize(stmt);
    return n;
  }
  void exec(const std::string& sql) {
    if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, nullptr) != SQLITE_OK)
      throw std::runtime_error("RawDb: " + sql + ": " + sqlite3_errmsg(db_));
  }

 private:
  sqlite3* db_ = nullptr;
};

// A fresh directory per test (process id and test name: ctest runs tests in parallel).
class StoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("membrane-store-test-" + std::to_string(::getpid()) + "-" + info->name());
    fs::remove_all(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path dataDir() const { return dir_ / "data"; }
  fs::path dbFile() const { return dataDir() / kFileName; }
  fs::path geometryFile() const { return dataDir() / kGeometryFileName; }

  fs::path dir_;
};

SessionRecord session(const std::string& id, std::int64_t createdAtMs) {
  SessionRecord s;
  s.id = id;
  s.name = "drum " + id;
  s.sceneJson = R"({"name":"drum","geometry":{"level":4}})";
  s.ownerTokenHash = std::string(64, 'a');
  s.sessionKey = std::string(64, 'f');
  s.heartbeatTimeoutSeconds = 0.1;  // not exact in binary: the round trip must be bit for bit
  s.createdAtMs = createdAtMs;
  s.nextPeerId = 3;
  s.partitionVersion = 7;
  return s;
}

PeerRecord peer(const std::string& sessionId, std::uint32_t id) {
  PeerRecord p;
  p.sessionId = sessionId;
  p.id = id;
  p.role = id == 1 ? "actor" : "viewer";
  p.endpoint = "127.0.0.1:" + std::to_string(40000 + id);
  p.tokenHash = std::string(64, static_cast<char>('0' + id));
  if (id == 1) {
    p.pointOfInterestJson = R"({"level":4,"face":12})";
    p.statsJson = R"({"fps":59.5})";
  } else {
    p.pointOfInterestJson = "";  // empty, not null: the two must stay apart
  }
  p.joinedAtMs = 1'700'000'000'000 + id;
  p.lastSeenAtMs = 1'700'000'000'500 + id;
  return p;
}

EventRecord event(const std::string& sessionId, std::uint64_t seq) {
  return EventRecord{sessionId, seq, 1'700'000'000'000 + static_cast<std::int64_t>(seq % 1'000'000'000), "poke",
                     R"({"seq":)" + std::to_string(seq) + R"(,"type":"poke"})"};
}

std::vector<std::byte> randomBytes(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<std::byte> bytes(n);
  for (std::size_t i = 0; i < n; i += 8) {
    const std::uint64_t word = rng();
    std::memcpy(bytes.data() + i, &word, std::min<std::size_t>(8, n - i));
  }
  return bytes;
}

// A populated store: two sessions, one with geometry, peers, a partition and events.
struct Fixture {
  SessionRecord a = session("0123456789abcdef", 1000);
  SessionRecord b = [] {
    SessionRecord s = session("fedcba9876543210", 2000);
    s.viewerTokenHash = std::string(64, 'c');  // a private session; a's has none
    return s;
  }();
  PeerRecord a1 = peer(a.id, 1);
  PeerRecord a2 = peer(a.id, 2);
  PeerRecord b1 = peer(b.id, 1);
  std::vector<std::byte> mgrid = randomBytes(4096 + 3, 1);
  std::string plan = R"({"version":7,"level":4,"tile_depth":2,"actors":[1],"owners":[1,1,1,1]})";

  void write(Store& store) const {
    store.putSession(b);  // out of creation order: load() sorts
    store.putSession(a);
    store.putGeometry(a.id, mgrid);
    store.putPeer(a2);
    store.putPeer(a1);
    store.putPeer(b1);
    store.putPartition(a.id, 7, plan);
    for (std::uint64_t seq = 1; seq <= 5; ++seq) store.appendEvent(event(a.id, seq));
  }
  Snapshot expected() const {
    Snapshot s;
    s.sessions = {a, b};
    s.peers = {a1, a2, b1};
    s.partitionJson = {{a.id, plan}};
    s.lastEventSeq = {{a.id, 5}, {b.id, 0}};
    s.lastEventTimeMs = {{a.id, 1'700'000'000'005}};
    s.sessionsWithGeometry = {a.id};
    return s;
  }
  std::vector<EventRecord> expectedEvents() const {
    std::vector<EventRecord> events;
    for (std::uint64_t seq = 1; seq <= 5; ++seq) events.push_back(event(a.id, seq));
    return events;
  }
};

void expectSnapshot(const Snapshot& got, const Snapshot& want) {
  EXPECT_EQ(got.sessions, want.sessions);
  EXPECT_EQ(got.peers, want.peers);
  EXPECT_EQ(got.partitionJson, want.partitionJson);
  EXPECT_EQ(got.lastEventSeq, want.lastEventSeq);
  EXPECT_EQ(got.lastEventTimeMs, want.lastEventTimeMs);
  EXPECT_EQ(got.sessionsWithGeometry, want.sessionsWithGeometry);
}

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "(no runtime_error)";
}

TEST_F(StoreTest, RoundTripsEveryRecordType) {
  Fixture f;
  Store store(dataDir());
  EXPECT_EQ(store.file(), dbFile());
  EXPECT_TRUE(fs::exists(dbFile()));
  expectSnapshot(store.load(), Snapshot{});
  f.write(store);

  expectSnapshot(store.load(), f.expected());
  EXPECT_EQ(store.geometry(f.a.id), f.mgrid);
  EXPECT_TRUE(store.hasGeometry(f.a.id));
  EXPECT_FALSE(store.hasGeometry(f.b.id));
  EXPECT_EQ(store.geometry(f.b.id), std::nullopt);
  EXPECT_EQ(store.events(f.a.id, 0, 100), f.expectedEvents());
  EXPECT_TRUE(store.events(f.b.id, 0, 100).empty());
  // The peer with "" and the one with null point of interest stay apart.
  const Snapshot loaded = store.load();
  EXPECT_EQ(loaded.peers[1].pointOfInterestJson, std::optional<std::string>(""));
  EXPECT_EQ(loaded.peers[1].statsJson, std::nullopt);
}

TEST_F(StoreTest, UpdatesReplaceRecordsAndKeepChildren) {
  Fixture f;
  Store store(dataDir());
  f.write(store);

  // Updating a session must not cascade into its children (INSERT OR REPLACE would).
  SessionRecord a = f.a;
  a.name = "renamed";
  a.nextPeerId = 9;
  a.partitionVersion = 8;
  store.putSession(a);
  PeerRecord a1 = f.a1;
  a1.lastSeenAtMs += 1000;
  a1.statsJson = std::nullopt;
  store.putPeer(a1);
  store.putGeometry(f.a.id, randomBytes(10, 2));

  Snapshot want = f.expected();
  want.sessions[0] = a;
  want.peers[0] = a1;
  expectSnapshot(store.load(), want);
  EXPECT_EQ(store.geometry(f.a.id), randomBytes(10, 2));
  EXPECT_EQ(store.events(f.a.id, 0, 100), f.expectedEvents());

  // putPartition moves the session's partitionVersion with it.
  store.putPartition(f.a.id, 12, "{}");
  const Snapshot after = store.load();
  EXPECT_EQ(after.sessions[0].partitionVersion, 12u);
  EXPECT_EQ(after.partitionJson.at(f.a.id), "{}");

  store.deletePeer(f.a.id, 2);
  store.deletePeer(f.a.id, 99);  // absent: no-op
  EXPECT_EQ(store.load().peers, (std::vector<PeerRecord>{a1, f.b1}));
}

TEST_F(StoreTest, ReopenAfterCloseLosesNothing) {
  Fixture f;
  {
    Store store(dataDir());
    f.write(store);
  }
  // The destructor checkpointed: the WAL is gone or empty, the database file holds it all.
  const fs::path wal = dbFile().string() + "-wal";
  EXPECT_TRUE(!fs::exists(wal) || fs::file_size(wal) == 0);

  Store store(dataDir());
  expectSnapshot(store.load(), f.expected());
  EXPECT_EQ(store.geometry(f.a.id), f.mgrid);
  EXPECT_EQ(store.events(f.a.id, 0, 100), f.expectedEvents());
  // and carries on where it stopped
  store.appendEvent(event(f.a.id, 6));
  EXPECT_EQ(store.load().lastEventSeq.at(f.a.id), 6u);
}

TEST_F(StoreTest, UsesWalMode) {
  Store store(dataDir());
  RawDb raw(dbFile());
  EXPECT_EQ(raw.text("PRAGMA journal_mode"), "wal");
  EXPECT_EQ(raw.text("PRAGMA user_version"), std::to_string(kSchemaVersion));
}

TEST_F(StoreTest, DeleteSessionRemovesEverythingOfIt) {
  Fixture f;
  Store store(dataDir());
  f.write(store);
  store.putGeometry(f.b.id, f.mgrid);
  store.appendEvent(event(f.b.id, 1));
  RawDb raw(dbFile());
  RawDb rawGeometry(geometryFile());
  const char* tables[] = {"sessions", "peers", "partitions", "events"};
  const std::int64_t before[] = {1, 2, 1, 5};
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(raw.count(tables[i], f.a.id), before[i]) << tables[i];
  EXPECT_EQ(rawGeometry.count("geometry", f.a.id), 1);

  store.deleteSession(f.a.id);
  for (const char* table : tables) EXPECT_EQ(raw.count(table, f.a.id), 0) << table;
  EXPECT_EQ(rawGeometry.count("geometry", f.a.id), 1);  // the other file: deleteGeometry's
  store.deleteGeometry(f.a.id);
  EXPECT_EQ(rawGeometry.count("geometry", f.a.id), 0);
  // The other session is untouched.
  const std::int64_t other[] = {1, 1, 0, 1};
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(raw.count(tables[i], f.b.id), other[i]) << tables[i];
  EXPECT_EQ(rawGeometry.count("geometry", f.b.id), 1);
  EXPECT_FALSE(store.geometry(f.a.id).has_value());
  store.deleteGeometry(f.a.id);  // absent: no-op

  store.deleteSession(f.a.id);  // absent: no-op
  store.deleteSession("no such session");
  EXPECT_EQ(store.load().sessions, std::vector<SessionRecord>{f.b});
}

TEST_F(StoreTest, EventLogKeepsTheNewestAndPages) {
  const std::uint64_t total = kMaxEventsPerSession + 250;
  const std::string id = "00000000000000aa";
  const std::string other = "00000000000000bb";
  {
    Store store(dataDir());
    store.putSession(session(id, 1));
    store.putSession(session(other, 2));
    for (std::uint64_t seq = 1; seq <= 3; ++seq) store.appendEvent(event(other, seq));
    // Half one by one (each append its own transaction), half in one transaction.
    for (std::uint64_t seq = 1; seq <= total / 2; ++seq) store.appendEvent(event(id, seq));
    store.transaction([&] {
      for (std::uint64_t seq = total / 2 + 1; seq <= total; ++seq) store.appendEvent(event(id, seq));
    });

    const auto all = store.events(id, 0, 2 * kMaxEventsPerSession);
    ASSERT_EQ(all.size(), kMaxEventsPerSession);
    for (std::size_t i = 0; i < all.size(); ++i) ASSERT_EQ(all[i], event(id, 251 + i));
    EXPECT_EQ(store.events(other, 0, 100).size(), 3u);  // trimming is per session
  }
  Store store(dataDir());
  // After a restart the trimming goes on counting from where it was.
  store.appendEvent(event(id, total + 1));
  const auto all = store.events(id, 0, 2 * kMaxEventsPerSession);
  ASSERT_EQ(all.size(), kMaxEventsPerSession);
  EXPECT_EQ(all.front().seq, 252u);
  EXPECT_EQ(all.back().seq, total + 1);

  // Paging: (after, limit] windows, in order, short at the end, empty past it.
  const auto page = store.events(id, 500, 100);
  ASSERT_EQ(page.size(), 100u);
  for (std::size_t i = 0; i < page.size(); ++i) EXPECT_EQ(page[i].seq, 501 + i);
  EXPECT_EQ(store.events(id, 0, 3).front().seq, 252u);  // the oldest kept
  EXPECT_EQ(store.events(id, total - 49, 100).size(), 50u);
  EXPECT_TRUE(store.events(id, total + 1, 100).empty());
  EXPECT_TRUE(store.events(id, 500, 0).empty());
  EXPECT_TRUE(store.events(id, std::numeric_limits<std::uint64_t>::max(), 10).empty());
  // Walking every page sees every event once.
  std::uint64_t after = 0;
  std::size_t seen = 0;
  for (auto p = store.events(id, after, 777); !p.empty(); p = store.events(id, after, 777)) {
    EXPECT_GT(p.front().seq, after);
    seen += p.size();
    after = p.back().seq;
  }
  EXPECT_EQ(seen, kMaxEventsPerSession);
  EXPECT_EQ(after, total + 1);
}

TEST_F(StoreTest, TransactionCommitsAllOrNothing) {
  Fixture f;
  Store store(dataDir());
  struct Boom {};
  EXPECT_THROW(store.transaction([&] {
    store.putSession(f.a);
    store.putPeer(f.a1);
    store.putPartition(f.a.id, 7, f.plan);
    store.appendEvent(event(f.a.id, 1));
    throw Boom{};
  }),
               Boom);
  expectSnapshot(store.load(), Snapshot{});
  RawDb raw(dbFile());
  for (const char* table : {"sessions", "peers", "partitions", "events"})
    EXPECT_EQ(raw.count(table, f.a.id), 0) << table;

  // A failing statement rolls back too (peer of an unknown session), and the store goes on.
  EXPECT_THROW(store.transaction([&] {
    store.putSession(f.a);
    store.putPeer(f.b1);
  }),
               std::runtime_error);
  EXPECT_TRUE(store.load().sessions.empty());

  // Committed, with a value; a nested transaction that fails undoes only itself.
  const int result = store.transaction([&] {
    store.putSession(f.a);
    EXPECT_THROW(store.transaction([&] {
      store.putPeer(f.a1);
      throw Boom{};
    }),
                 Boom);
    store.putPeer(f.a2);
    return 42;
  });
  EXPECT_EQ(result, 42);
  const Snapshot s = store.load();
  EXPECT_EQ(s.sessions, std::vector<SessionRecord>{f.a});
  EXPECT_EQ(s.peers, std::vector<PeerRecord>{f.a2});
}

TEST_F(StoreTest, RefusesAFileThatIsNotSqlite) {
  fs::create_directories(dataDir());
  {
    const auto garbage = randomBytes(8192, 3);
    std::ofstream out(dbFile(), std::ios::binary);
    out.write(reinterpret_cast<const char*>(garbage.data()), static_cast<std::streamsize>(garbage.size()));
  }
  const std::string message = errorOf([&] { Store store(dataDir()); });
  EXPECT_NE(message.find(dbFile().string()), std::string::npos) << message;
  EXPECT_NE(message.find("not a database"), std::string::npos) << message;
}

TEST_F(StoreTest, RefusesANewerSchema) {
  { Store store(dataDir()); }
  {
    RawDb raw(dbFile());
    raw.exec("PRAGMA user_version = " + std::to_string(kSchemaVersion + 1));
  }
  const std::string message = errorOf([&] { Store store(dataDir()); });
  EXPECT_NE(message.find("newer"), std::string::npos) << message;
  EXPECT_NE(message.find(dbFile().string()), std::string::npos) << message;
}

TEST_F(StoreTest, RefusesAnotherProgramsDatabase) {
  fs::create_directories(dataDir());
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(dbFile().c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, "CREATE TABLE accounts (id INTEGER)", nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
  }
  const std::string message = errorOf([&] { Store store(dataDir()); });
  EXPECT_NE(message.find(dbFile().string()), std::string::npos) << message;
  RawDb raw(dbFile());
  EXPECT_EQ(raw.text("SELECT count(*) FROM sqlite_schema"), "1");  // left as it was
  EXPECT_EQ(raw.text("PRAGMA journal_mode"), "delete");
}

TEST_F(StoreTest, RefusesADataDirectoryThatIsAFile) {
  fs::create_directories(dir_);
  std::ofstream(dataDir()) << "not a directory";
  const std::string message = errorOf([&] { Store store(dataDir()); });
  EXPECT_NE(message.find(dataDir().string()), std::string::npos) << message;
}

TEST_F(StoreTest, OneStoreADirectoryAtATime) {
  std::optional<Store> first(std::in_place, dataDir());
  const std::string message = errorOf([&] { Store second(dataDir()); });
  EXPECT_NE(message.find(dataDir().string()), std::string::npos) << message;
  EXPECT_NE(message.find("in use by another coordinator (pid " + std::to_string(::getpid()) + ")"), std::string::npos)
      << message;
  first->putSession(session("0000000000000001", 1));  // the refused one touched nothing
  EXPECT_EQ(first->load().sessions.size(), 1u);
  first.reset();
  // The lock went with the first; the file with its pid stays and does not stop the next one.
  EXPECT_TRUE(fs::exists(dataDir() / "coordinator.lock"));
  Store again(dataDir());
  EXPECT_EQ(again.load().sessions.size(), 1u);
}

TEST_F(StoreTest, LargeGeometryRoundTripsBitForBit) {
  const std::string id = "00000000000000cc";
  const auto mgrid = randomBytes(std::size_t{16} << 20, 4);
  {
    Store store(dataDir());
    store.putSession(session(id, 1));
    store.putGeometry(id, mgrid);
    EXPECT_TRUE(store.geometry(id) == mgrid);
  }
  Store store(dataDir());
  const auto back = store.geometry(id);
  ASSERT_TRUE(back.has_value());
  ASSERT_EQ(back->size(), mgrid.size());
  EXPECT_EQ(std::memcmp(back->data(), mgrid.data(), mgrid.size()), 0);

  // Empty is kept as empty (not as absent); over the limit is the caller's mistake.
  store.putGeometry(id, {});
  EXPECT_EQ(store.geometry(id), std::optional<std::vector<std::byte>>(std::vector<std::byte>{}));
  const std::vector<std::byte> tooLarge(kMaxGeometryBytes + 1);
  EXPECT_THROW(store.putGeometry(id, tooLarge), std::invalid_argument);
  EXPECT_TRUE(store.hasGeometry(id));
}

TEST_F(StoreTest, HostileStringsRoundTrip) {
  using namespace std::string_literals;
  const std::string nul = "a\0b\0\0c"s;
  const std::string quotes = R"(' " ''; DROP TABLE sessions; -- \ %)";
  const std::string unicode = "Trommel \u00fc\u00df \u65e5\u672c \U0001F941 \u202e";
  const std::string invalidUtf8 = "\xff\xfe\xc0\x80"s;
  const std::string id = "sess'\"\0id"s;  // keys too

  SessionRecord s = session(id, 5);
  s.name = nul + quotes;
  s.sceneJson = unicode + invalidUtf8;
  s.ownerTokenHash = quotes;
  s.sessionKey = ""s;
  PeerRecord p = peer(id, 1);
  p.endpoint = nul;
  p.tokenHash = unicode;
  p.pointOfInterestJson = "\0"s;
  p.statsJson = invalidUtf8 + nul;
  EventRecord e{id, 1, 5, quotes + nul, unicode + nul + invalidUtf8};
  const std::string plan = nul + unicode + quotes;
  {
    Store store(dataDir());
    store.putSession(s);
    store.putPeer(p);
    store.putPartition(id, 7, plan);
    store.appendEvent(e);
    store.putSession(session(std::string(id.data(), 4), 6));  // a prefix up to the NUL is another key
  }
  Store store(dataDir());
  const Snapshot loaded = store.load();
  ASSERT_EQ(loaded.sessions.size(), 2u);
  EXPECT_EQ(loaded.sessions[0], s);
  EXPECT_EQ(loaded.sessions[0].name.size(), nul.size() + quotes.size());
  EXPECT_EQ(loaded.peers, std::vector<PeerRecord>{p});
  EXPECT_EQ(loaded.partitionJson.at(id), plan);
  EXPECT_EQ(store.events(id, 0, 10), std::vector<EventRecord>{e});
  store.deleteSession(id);
  EXPECT_EQ(store.load().sessions.size(), 1u);
}

TEST_F(StoreTest, CommittedDataSurvivesACrashLikeExit) {
  Fixture f;
  Store store(dataDir());
  f.write(store);
  // Copy the files as a crash would leave them: the Store still open, nothing checkpointed.
  const fs::path wal = dbFile().string() + "-wal";
  ASSERT_TRUE(fs::exists(wal));
  ASSERT_GT(fs::file_size(wal), 0u);
  const fs::path crashed = dir_ / "crashed";
  const fs::path mainOnly = dir_ / "main-only";
  fs::create_directories(crashed);
  fs::create_directories(mainOnly);
  const fs::path geometryWal = geometryFile().string() + "-wal";
  ASSERT_TRUE(fs::exists(geometryWal));
  fs::copy_file(dbFile(), crashed / kFileName);
  fs::copy_file(wal, crashed / (std::string(kFileName) + "-wal"));
  fs::copy_file(geometryFile(), crashed / kGeometryFileName);
  fs::copy_file(geometryWal, crashed / (std::string(kGeometryFileName) + "-wal"));
  fs::copy_file(dbFile(), mainOnly / kFileName);

  {
    Store copy(crashed);
    expectSnapshot(copy.load(), f.expected());
    EXPECT_EQ(copy.geometry(f.a.id), f.mgrid);
    EXPECT_EQ(copy.events(f.a.id, 0, 100), f.expectedEvents());
  }
  // Without its WAL the database file lacks the data: it really was the WAL that kept it.
  Store withoutWal(mainOnly);
  EXPECT_TRUE(withoutWal.load().sessions.empty());
}

TEST_F(StoreTest, ChildOfAnUnknownSessionIsRefusedNamingIt) {
  Store store(dataDir());
  const std::string message = errorOf([&] { store.putPeer(peer("0000000000000bad", 1)); });
  EXPECT_NE(message.find("putPeer"), std::string::npos) << message;
  EXPECT_NE(message.find("0000000000000bad"), std::string::npos) << message;
  EXPECT_NE(message.find(dbFile().string()), std::string::npos) << message;
  EXPECT_NE(message.find("FOREIGN KEY"), std::string::npos) << message;
  EXPECT_THROW(store.appendEvent(event("0000000000000bad", 1)), std::runtime_error);
  EXPECT_THROW(store.putPartition("0000000000000bad", 1, "{}"), std::runtime_error);

  store.putSession(session("0000000000000001", 1));
  store.appendEvent(event("0000000000000001", 1));
  EXPECT_THROW(store.appendEvent(event("0000000000000001", 1)), std::runtime_error);  // same seq
  expectSnapshot(store.load(), [] {
    Snapshot s;
    s.sessions = {session("0000000000000001", 1)};
    s.lastEventSeq = {{"0000000000000001", 1}};
    s.lastEventTimeMs = {{"0000000000000001", event("0000000000000001", 1).timeMs}};
    return s;
  }());
}

TEST_F(StoreTest, ValuesSqliteCannotHoldAreCallerMistakes) {
  Store store(dataDir());
  SessionRecord s = session("0000000000000001", 1);
  store.putSession(s);
  const std::uint64_t tooBig = std::uint64_t{1} << 63;
  SessionRecord big = s;
  big.partitionVersion = tooBig;
  EXPECT_THROW(store.putSession(big), std::invalid_argument);
  SessionRecord nan = s;
  nan.heartbeatTimeoutSeconds = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(store.putSession(nan), std::invalid_argument);
  EXPECT_THROW(store.putPartition(s.id, tooBig, "{}"), std::invalid_argument);
  EXPECT_THROW(store.appendEvent(event(s.id, tooBig)), std::invalid_argument);

  // The largest values that fit do round-trip.
  SessionRecord edge = s;
  edge.nextPeerId = std::numeric_limits<std::uint32_t>::max();
  edge.partitionVersion = tooBig - 1;
  edge.createdAtMs = std::numeric_limits<std::int64_t>::min();
  store.putSession(edge);
  PeerRecord p = peer(s.id, std::numeric_limits<std::uint32_t>::max());
  store.putPeer(p);
  store.appendEvent(event(s.id, tooBig - 1));
  const Snapshot loaded = store.load();
  EXPECT_EQ(loaded.sessions, std::vector<SessionRecord>{edge});
  EXPECT_EQ(loaded.peers, std::vector<PeerRecord>{p});
  EXPECT_EQ(loaded.lastEventSeq.at(s.id), tooBig - 1);
}

TEST_F(StoreTest, MovesKeepTheConnection) {
  Fixture f;
  Store first(dataDir());
  f.write(first);
  Store second(std::move(first));
  expectSnapshot(second.load(), f.expected());
  Store third(dir_ / "other");
  third = std::move(second);
  EXPECT_EQ(third.file(), dbFile());
  expectSnapshot(third.load(), f.expected());
}

TEST_F(StoreTest, GeometryOfASessionThatIsGoneIsDroppedAtLoad) {
  Fixture f;
  Store store(dataDir());
  f.write(store);
  // The geometry file knows no sessions: what a crash inside deleteSession would leave.
  store.putGeometry("0000000000000bad", randomBytes(8, 5));
  EXPECT_TRUE(store.hasGeometry("0000000000000bad"));
  expectSnapshot(store.load(), f.expected());
  EXPECT_FALSE(store.hasGeometry("0000000000000bad"));
  EXPECT_EQ(store.geometry(f.a.id), f.mgrid);
}

// A coordinator.sqlite of schema version 1 as membrane-coordinator wrote it (a level-3 sphere
// session after its host left; tests/data/store): its geometry moves into geometry.sqlite.
TEST_F(StoreTest, AVersionOneFileHasItsGeometryMovedOut) {
  fs::create_directories(dataDir());
  fs::copy_file(fs::path(MEMBRANE_SOURCE_DIR) / "tests/data/store/coordinator-schema1.sqlite", dbFile());
  const std::string id = "01df84e4be3ccf81";
  std::string before;
  {
    RawDb raw(dbFile());
    ASSERT_EQ(raw.text("PRAGMA user_version"), "1");
    before = raw.text("SELECT hex(mgrid) FROM geometry WHERE session_id = '" + id + "'");
  }
  ASSERT_EQ(before.size(), 2u * 3708);
  {
    Store store(dataDir());
    const Snapshot s = store.load();
    ASSERT_EQ(s.sessions.size(), 1u);
    EXPECT_EQ(s.sessions[0].id, id);
    EXPECT_EQ(s.sessions[0].name, "sphere");
    EXPECT_EQ(s.sessions[0].viewerTokenHash, std::nullopt);
    EXPECT_EQ(s.lastEventSeq.at(id), 10u);  // 7 logged; stats events take a seq unlogged
    EXPECT_EQ(s.sessionsWithGeometry, std::set<std::string>{id});
    EXPECT_EQ(store.events(id, 0, 100).size(), 7u);
    EXPECT_EQ(store.geometry(id)->size(), 3708u);
  }
  RawDb raw(dbFile());
  EXPECT_EQ(raw.text("PRAGMA user_version"), std::to_string(kSchemaVersion));
  EXPECT_EQ(raw.text("SELECT count(*) FROM sqlite_schema WHERE name = 'geometry'"), "0");
  EXPECT_EQ(raw.text("SELECT count(*) FROM sessions WHERE viewer_token_hash IS NULL"), "1");
  RawDb rawGeometry(geometryFile());
  EXPECT_EQ(rawGeometry.text("SELECT hex(mgrid) FROM geometry WHERE session_id = '" + id + "'"), before);
  // Opened again, it is a version 2 file like any other.
  Store again(dataDir());
  EXPECT_EQ(again.load().sessionsWithGeometry, std::set<std::string>{id});
}

// The geometry has its own connection and lock: a transfer on one thread is not held up by a
// transaction of the main file on another, nor the other way round (and ThreadSanitizer, which
// runs StoreTest, sees no race between them).
TEST_F(StoreTest, GeometryGoesOnWhileTheMainFileIsInATransaction) {
  Fixture f;
  Store store(dataDir());
  f.write(store);
  const std::vector<std::byte> big = randomBytes(std::size_t{4} << 20, 9);
  std::atomic<bool> inside{false};
  std::atomic<bool> release{false};
  std::atomic<int> transfers{0};
  std::thread main([&] {
    store.transaction([&] {
      store.appendEvent(event(f.a.id, 6));
      inside = true;
      while (!release) std::this_thread::yield();
      store.putPeer(peer(f.b.id, 2));
    });
  });
  while (!inside) std::this_thread::yield();
  // The main file's write lock is held until `release`: each of these would wait 5 s (the busy
  // timeout) and fail if the geometry shared its file or its connection.
  for (int i = 0; i < 3; ++i) {
    store.putGeometry(f.b.id, big);
    EXPECT_EQ(store.geometry(f.b.id), big);
    ++transfers;
  }
  release = true;
  main.join();
  EXPECT_EQ(transfers, 3);
  Snapshot want = f.expected();
  want.peers.push_back(peer(f.b.id, 2));
  want.lastEventSeq[f.a.id] = 6;
  want.lastEventTimeMs[f.a.id] = event(f.a.id, 6).timeMs;
  want.sessionsWithGeometry.insert(f.b.id);
  expectSnapshot(store.load(), want);
}

}  // namespace
