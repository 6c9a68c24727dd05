// Retention of raw windows (docs/calibration-service.md, "Retention"), on SQLite and on one real
// PostgreSQL server for the binary: the day each session belongs to (PostgreSQL: its
// partition), retirement of old days, what survives it (summaries, versions, their q̂),
// re-sent windows of retired sessions, the schema migrations, the config key. The days come
// from an injected clock: nothing sleeps.
#include "retention.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <chrono>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <thread>

#include "clearcert/calibration/config.hpp"
#include "clearcert/calibration/postgres_store.hpp"
#include "clearcert/calibration/server.hpp"
#include "clearcert/calibration/sqlite_store.hpp"
#include "clearcert/error.hpp"
#include "postgres/connection.hpp"
#include "postgres_server.hpp"
#include "support.hpp"

namespace clearcert::calibration {
namespace {

using testing::TempDir;

constexpr const char* kFp = "0123456789abcdef";
constexpr const char* kStat = "nominal";
constexpr std::int64_t kDayMs = 86'400'000;

// A store whose "now" the test moves.
struct ClockedStore {
  explicit ClockedStore(const std::filesystem::path& db) {
    SqliteOptions options;
    options.clock_unix_ms = [this] { return now; };
    store = open_sqlite_store(db, options);
  }
  void day(std::int64_t d) { now = d * kDayMs + 3'600'000; }
  std::int64_t now = 0;
  std::unique_ptr<ResidualStore> store;
};

// Runs `sql` on the database file directly (the test's own connection, writable).
void exec_sql(const std::filesystem::path& db, const std::string& sql) {
  sqlite3* h = nullptr;
  if (sqlite3_open(db.c_str(), &h) != SQLITE_OK) throw std::runtime_error("open " + db.string());
  char* error = nullptr;
  const int rc = sqlite3_exec(h, sql.c_str(), nullptr, nullptr, &error);
  const std::string message = error ? error : "";
  sqlite3_free(error);
  sqlite3_close(h);
  if (rc != SQLITE_OK) throw std::runtime_error(sql + ": " + message);
}

std::vector<ResidualRecord> windows_of(const std::string& prefix, int sessions, int windows,
                                       std::uint64_t seed) {
  return testing::make_records(kFp, kStat, sessions, windows, seed, prefix);
}

TEST(CalibrationRetention, DaysAndTheFirstDayKept) {
  EXPECT_EQ(utc_day(0), 0);
  EXPECT_EQ(utc_day(kDayMs - 1), 0);
  EXPECT_EQ(utc_day(kDayMs), 1);
  EXPECT_EQ(utc_day(-1), -1);
  // Retention 7: on day 20 a session of day 13 keeps its windows, one of day 12 loses them.
  EXPECT_EQ(first_kept_day(20, 7), 13);
}

TEST(CalibrationRetention, RetiresOnlyOldDaysAndKeepsTheirSummaries) {
  TempDir dir;
  ClockedStore s(dir.path() / "c.db");
  const auto old_sessions = windows_of("old", 3, 4, 1);
  const auto new_sessions = windows_of("new", 2, 4, 2);
  s.day(100);
  ASSERT_EQ(s.store->append_residuals(old_sessions).stored, 12u);
  // A session's later windows stay in its first day: old0000 gains a window on day 101.
  s.day(101);
  std::vector<ResidualRecord> late = {old_sessions.front()};
  late[0].window = 99;
  ASSERT_EQ(s.store->append_residuals(late).stored, 1u);
  ASSERT_EQ(s.store->append_residuals(new_sessions).stored, 8u);
  EXPECT_EQ(
      testing::sql_int(dir.path() / "c.db", "SELECT count(*) FROM sessions WHERE first_day = 100"),
      3);
  const SessionSummaries before = s.store->list_session_summaries(kFp, kStat, AllSessions{});
  ASSERT_EQ(before.sessions.size(), 5u);

  EXPECT_EQ(s.store->retire_windows_before(100).sessions, 0u);  // nothing before day 100
  const RetireResult r = s.store->retire_windows_before(101);
  EXPECT_EQ(r.sessions, 3u);
  EXPECT_EQ(r.windows, 13u);  // the late window went with its session's day
  EXPECT_EQ(s.store->retire_windows_before(101).sessions, 0u);  // a second pass: nothing left

  const WindowSet kept = s.store->list_windows(kFp, kStat, AllSessions{});
  EXPECT_EQ(kept.sessions, (std::vector<std::string>{"new0000", "new0001"}));
  EXPECT_EQ(kept.windows.size(), 8u);
  const SessionSummaries after = s.store->list_session_summaries(kFp, kStat, AllSessions{});
  EXPECT_EQ(after.sessions, before.sessions);
  for (std::size_t i = 0; i < before.summaries.size(); ++i) {
    EXPECT_EQ(after.summaries[i].windows, before.summaries[i].windows);
    EXPECT_EQ(after.summaries[i].unit_score, before.summaries[i].unit_score);
    EXPECT_EQ(after.summaries[i].coverage_slack, before.summaries[i].coverage_slack);
  }
  // Tags survive too: a tag selection still finds the retired sessions' summaries.
  const std::string site = old_sessions.front().site;
  EXPECT_FALSE(
      s.store->list_session_summaries(kFp, kStat, TagSelection{"site", site}).sessions.empty());
}

TEST(CalibrationRetention, WindowsResentForARetiredSessionAreDuplicates) {
  TempDir dir;
  ClockedStore s(dir.path() / "c.db");
  const auto records = windows_of("s", 2, 5, 3);
  s.day(10);
  ASSERT_EQ(s.store->append_residuals(records).stored, 10u);
  s.day(40);
  ASSERT_EQ(s.store->retire_windows_before(40).sessions, 2u);
  const SessionSummaries before = s.store->list_session_summaries(kFp, kStat, AllSessions{});
  // Re-sent whole, with one window it never had: all acknowledged, none stored, none counted.
  std::vector<ResidualRecord> again = records;
  again.push_back(records.back());
  again.back().window = 1000;
  const SubmitResult r = s.store->append_residuals(again);
  EXPECT_EQ(r.stored, 0u);
  EXPECT_EQ(r.duplicates, 11u);
  EXPECT_TRUE(s.store->list_windows(kFp, kStat, AllSessions{}).windows.empty());
  const SessionSummaries after = s.store->list_session_summaries(kFp, kStat, AllSessions{});
  ASSERT_EQ(after.summaries.size(), 2u);
  EXPECT_EQ(after.summaries[0].windows, before.summaries[0].windows);
  EXPECT_EQ(after.summaries[1].windows, before.summaries[1].windows);
  // A new session of the same fingerprint is stored as usual, on today's day.
  const auto fresh = windows_of("t", 1, 3, 4);
  EXPECT_EQ(s.store->append_residuals(fresh).stored, 3u);
  EXPECT_EQ(testing::sql_int(dir.path() / "c.db",
                             "SELECT first_day FROM sessions WHERE session = 't0000'"),
            40);
}

// Through the real service: a version frozen before retention and one frozen after over the
// same (now retired) sessions are the same bits, and the old version reads back unchanged.
TEST(CalibrationRetention, VersionsAndFreezesSurviveRetirement) {
  testing::TestServer t;
  const auto records = windows_of("s", 40, 6, 5);
  ASSERT_EQ(t.vehicle.submit_residuals(records).stored, 240u);
  const FreezeRequest freeze{kFp, kStat, {0.1, 0.05}, AllSessions{}, "before"};
  const VersionInfo v1 = t.op.freeze_version(freeze);
  const Calibration c1 = t.vehicle.get_calibration(kFp, kStat, 0.1, std::uint64_t{1});

  {  // A second handle on the same file, thirty days on, retires everything.
    ClockedStore later(t.config.database);
    later.now = testing::sql_int(t.config.database,
                                 "SELECT max(received_at_unix_ms) FROM residual_windows") +
                30 * kDayMs;
    const RetireResult r = later.store->retire_windows_before(utc_day(later.now) - 7);
    EXPECT_EQ(r.sessions, 40u);
    EXPECT_EQ(r.windows, 240u);
  }
  EXPECT_EQ(t.rows(), 0);

  const VersionInfo v2 = t.op.freeze_version(freeze);
  EXPECT_EQ(v2.version, 2u);
  EXPECT_EQ(v2.n, v1.n);
  EXPECT_EQ(v2.windows, v1.windows);
  ASSERT_EQ(v2.quantiles.size(), v1.quantiles.size());
  for (std::size_t i = 0; i < v1.quantiles.size(); ++i) {
    EXPECT_EQ(v2.quantiles[i].k, v1.quantiles[i].k);
    EXPECT_EQ(v2.quantiles[i].q_hat, v1.quantiles[i].q_hat);  // bit for bit
  }
  const VersionList listed = t.op.list_versions(kFp, true);
  ASSERT_EQ(listed.versions.size(), 2u);
  EXPECT_EQ(listed.versions[0].sessions, listed.versions[1].sessions);
  const Calibration c1_after = t.vehicle.get_calibration(kFp, kStat, 0.1, std::uint64_t{1});
  EXPECT_EQ(c1_after.q_hat, c1.q_hat);
  EXPECT_EQ(c1_after.n, c1.n);
  EXPECT_EQ(c1_after.k, c1.k);

  // Re-sent through the service: acknowledged, not stored, the next freeze unchanged.
  const SubmitResult again = t.vehicle.submit_residuals(records);
  EXPECT_EQ(again.stored, 0u);
  EXPECT_EQ(again.duplicates, 240u);
  EXPECT_EQ(t.op.freeze_version(freeze).quantiles[0].q_hat, v1.quantiles[0].q_hat);

  // EvaluateVersion reads windows: it evaluates the sessions whose windows are kept, and an
  // explicit list naming a retired session is refused, naming it.
  ASSERT_EQ(t.vehicle.submit_residuals(windows_of("h", 5, 6, 6)).stored, 30u);
  EvaluateRequest evaluate{kFp, 1, 0.1, 0.0, AllSessions{}, true};
  EXPECT_EQ(t.op.evaluate_version(evaluate).units, 5u);
  evaluate.selection = SessionList{{"h0000", "s0003"}};
  try {
    t.op.evaluate_version(evaluate);
    ADD_FAILURE() << "a retired session was evaluated";
  } catch (const RpcError& e) {
    EXPECT_EQ(e.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(e.message().find("s0003"), std::string::npos) << e.message();
  }
}

// The server's pass: one at start retires what is older than the retention, and the task stops
// at once when it goes (it waits on a condition, not a sleep).
TEST(CalibrationRetention, TheTaskRunsAPassAtStartAndStopsPromptly) {
  TempDir dir;
  ClockedStore s(dir.path() / "c.db");
  const std::int64_t today = utc_day(std::chrono::duration_cast<std::chrono::milliseconds>(
                                         std::chrono::system_clock::now().time_since_epoch())
                                         .count());
  s.day(today - 30);
  ASSERT_EQ(s.store->append_residuals(windows_of("old", 2, 3, 10)).stored, 6u);
  s.day(today);
  ASSERT_EQ(s.store->append_residuals(windows_of("new", 1, 3, 11)).stored, 3u);
  const auto start = std::chrono::steady_clock::now();
  std::optional<RetentionTask> task;
  task.emplace(*s.store, 7, std::chrono::hours(1));
  while (s.store->list_windows(kFp, kStat, AllSessions{}).windows.size() != 3 &&
         std::chrono::steady_clock::now() - start < std::chrono::seconds(30)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const auto stop_started = std::chrono::steady_clock::now();
  task.reset();
  const auto stopping = std::chrono::steady_clock::now() - stop_started;
  // The requirement under test, not a benchmark: the task stops when it goes instead of
  // finishing its period (1 h here) first. A bound far below the period and far above any
  // scheduling delay tells the two apart.
  EXPECT_LT(stopping, std::chrono::seconds(30));
  EXPECT_EQ(s.store->list_windows(kFp, kStat, AllSessions{}).sessions,
            (std::vector<std::string>{"new0000"}));
}

// Migration 4 gives an existing session the day of its earliest stored window.
TEST(CalibrationRetention, MigrationDatesExistingSessions) {
  TempDir dir;
  const auto db = dir.path() / "c.db";
  {
    ClockedStore s(db);
    s.day(7);
    ASSERT_EQ(s.store->append_residuals(windows_of("s", 2, 3, 6)).stored, 6u);
  }
  // Back to schema 3, as a database written before retention existed.
  for (const std::string& sql : testing::sqlite_schema_5()) exec_sql(db, sql);
  exec_sql(db,
           "DROP TABLE monitors; DROP TABLE monitor_units; "
           "DELETE FROM schema_migrations WHERE version = 5; DROP INDEX sessions_live_by_day; ALTER TABLE sessions DROP COLUMN first_day; "
           "ALTER TABLE sessions DROP COLUMN retired; "
           "DELETE FROM schema_migrations WHERE version = 4; PRAGMA user_version = 3");
  {
    ClockedStore s(db);
    s.day(30);
    EXPECT_EQ(testing::sql_int(db, "SELECT count(*) FROM sessions WHERE first_day = 7"), 2);
    EXPECT_EQ(s.store->retire_windows_before(8).windows, 6u);
  }
}

TEST(CalibrationRetention, ConfigKeyIsValidated) {
  TempDir dir;
  auto load = [&](const std::string& database, const std::string& extra) {
    return testing::load_config_text(dir, database, extra);
  };
  EXPECT_EQ(load("c.db", "").retention_days, 0);
  EXPECT_EQ(load("c.db", "retention_days: 90\n").retention_days, 90);
  for (const std::string bad : {"retention_days: -1\n", "retention_days: 1.5\n",
                                "retention_days: forever\n", "retention_days: 40000\n"}) {
    try {
      load("c.db", bad);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find("retention_days"), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(load("postgresql://calib@db/fleet", "retention_days: 30\n").retention_days, 30);
}

// PostgreSQL: one server for the binary, a database per test.
testing::PostgresServer& shared_postgres_server() {
  static testing::PostgresServer server;
  return server;
}

class PostgresRetention : public ::testing::Test {
 protected:
  void SetUp() override {
    if (const auto why = testing::PostgresServer::unavailable()) GTEST_SKIP() << *why;
    static int next = 0;
    name_ = "retention_" + std::to_string(next++);
    uri_ = shared_postgres_server().create_database(name_);
  }
  void TearDown() override {
    if (name_.empty()) return;
    try {
      shared_postgres_server().drop_database(name_);
    } catch (const std::exception&) {
    }
  }
  std::unique_ptr<ResidualStore> open(std::int64_t* now) {
    PostgresOptions options;
    options.connections = 2;
    options.clock_unix_ms = [now] { return *now; };
    return open_postgres_store(uri_, options);
  }
  std::int64_t sql_int(const std::string& sql) {
    postgres::Connection c(uri_, "");
    return c.run(sql).int64(0, 0);
  }
  std::vector<std::string> partitions() {
    postgres::Connection c(uri_, "");
    const postgres::Result r = c.run(
        "SELECT p.relname::text FROM pg_inherits i JOIN pg_class p ON p.oid = i.inhrelid "
        "WHERE i.inhparent = 'residual_windows'::regclass ORDER BY 1");
    std::vector<std::string> out;
    for (int i = 0; i < r.rows(); ++i) out.emplace_back(r.text(i, 0));
    return out;
  }
  std::string name_;
  std::string uri_;
};

TEST_F(PostgresRetention, PartitionsFollowSessionDaysAndRetireWhole) {
  std::int64_t now = 100 * kDayMs + 1000;
  auto store = open(&now);
  const auto old_sessions = windows_of("old", 3, 4, 1);
  ASSERT_EQ(store->append_residuals(old_sessions).stored, 12u);
  now = 101 * kDayMs + 1000;  // the day changes: a new partition, the old sessions stay put
  std::vector<ResidualRecord> late = {old_sessions.front()};
  late[0].window = 99;
  ASSERT_EQ(store->append_residuals(late).stored, 1u);
  ASSERT_EQ(store->append_residuals(windows_of("new", 2, 4, 2)).stored, 8u);
  EXPECT_EQ(partitions(),
            (std::vector<std::string>{"residual_windows_100", "residual_windows_101"}));
  EXPECT_EQ(sql_int("SELECT count(*) FROM residual_windows_100"), 13);
  EXPECT_EQ(sql_int("SELECT count(*) FROM residual_windows_101"), 8);
  const SessionSummaries before = store->list_session_summaries(kFp, kStat, AllSessions{});
  ASSERT_EQ(before.sessions.size(), 5u);

  const RetireResult r = store->retire_windows_before(101);
  EXPECT_EQ(r.sessions, 3u);
  EXPECT_EQ(r.windows, 13u);
  EXPECT_EQ(partitions(), (std::vector<std::string>{"residual_windows_101"}));
  EXPECT_EQ(store->retire_windows_before(101).sessions, 0u);
  EXPECT_EQ(store->list_windows(kFp, kStat, AllSessions{}).sessions,
            (std::vector<std::string>{"new0000", "new0001"}));
  const SessionSummaries after = store->list_session_summaries(kFp, kStat, AllSessions{});
  EXPECT_EQ(after.sessions, before.sessions);
  for (std::size_t i = 0; i < before.summaries.size(); ++i) {
    EXPECT_EQ(after.summaries[i].windows, before.summaries[i].windows);
    EXPECT_EQ(after.summaries[i].unit_score, before.summaries[i].unit_score);
    EXPECT_EQ(after.summaries[i].coverage_slack, before.summaries[i].coverage_slack);
  }

  // Re-sent on a later day: duplicates, no partition made again for the old day.
  now = 102 * kDayMs + 1000;
  std::vector<ResidualRecord> again = old_sessions;
  again.push_back(late[0]);
  const SubmitResult resent = store->append_residuals(again);
  EXPECT_EQ(resent.stored, 0u);
  EXPECT_EQ(resent.duplicates, 13u);
  EXPECT_EQ(partitions(),
            (std::vector<std::string>{"residual_windows_101", "residual_windows_102"}));
  EXPECT_EQ(store->list_session_summaries(kFp, kStat, AllSessions{}).summaries[0].windows,
            before.summaries[0].windows);
}

// Through a real server on PostgreSQL: freezes before and after retirement are the same bits.
TEST_F(PostgresRetention, VersionsAndFreezesSurviveRetirement) {
  testing::TempDir dir;
  ServerConfig config = testing::test_config(dir.path());
  config.database = uri_;
  CalibrationServer server(config);
  Client vehicle = testing::connect_insecure(server.port(), testing::kVehicleToken);
  Client op = testing::connect_insecure(server.port(), testing::kOperatorToken);
  const auto records = windows_of("s", 30, 5, 7);
  ASSERT_EQ(vehicle.submit_residuals(records).stored, 150u);
  const FreezeRequest freeze{kFp, kStat, {0.1, 0.05}, AllSessions{}, ""};
  const VersionInfo v1 = op.freeze_version(freeze);
  const Calibration c1 = vehicle.get_calibration(kFp, kStat, 0.05, std::uint64_t{1});
  {
    std::int64_t later = sql_int("SELECT max(received_at_unix_ms) FROM residuals") + 30 * kDayMs;
    auto store = open(&later);
    EXPECT_EQ(store->retire_windows_before(utc_day(later) - 7).windows, 150u);
  }
  EXPECT_EQ(sql_int("SELECT count(*) FROM residuals"), 0);
  const VersionInfo v2 = op.freeze_version(freeze);
  EXPECT_EQ(v2.n, v1.n);
  EXPECT_EQ(v2.windows, v1.windows);
  ASSERT_EQ(v2.quantiles.size(), v1.quantiles.size());
  for (std::size_t i = 0; i < v1.quantiles.size(); ++i) {
    EXPECT_EQ(v2.quantiles[i].k, v1.quantiles[i].k);
    EXPECT_EQ(v2.quantiles[i].q_hat, v1.quantiles[i].q_hat);
  }
  const Calibration c1_after = vehicle.get_calibration(kFp, kStat, 0.05, std::uint64_t{1});
  EXPECT_EQ(c1_after.q_hat, c1.q_hat);
  EXPECT_EQ(c1_after.k, c1.k);
  EXPECT_EQ(vehicle.submit_residuals(records).duplicates, 150u);
}

// Migration 3 moves the rows of a flat residuals table into one partition per session day.
TEST_F(PostgresRetention, MigrationPartitionsExistingWindows) {
  std::int64_t now = 5 * kDayMs + 1000;
  {
    auto store = open(&now);
    ASSERT_EQ(store->append_residuals(windows_of("a", 2, 3, 8)).stored, 6u);
    now = 6 * kDayMs + 1000;
    ASSERT_EQ(store->append_residuals(windows_of("b", 1, 3, 9)).stored, 3u);
  }
  {  // Back to schema 2, as a database written before partitions existed.
    postgres::Connection c(uri_, "");
    for (const std::string& sql : testing::postgres_schema_3()) c.run(sql);
    for (const char* sql :
         {"CREATE TABLE residuals_flat (LIKE residuals)",
          "ALTER TABLE residuals_flat DROP COLUMN day",
          "INSERT INTO residuals_flat SELECT fingerprint, statistic, session, window_index, "
          "vehicle, plan_time_margin, realized_certified_margin, realized_distance, plan_time, "
          "site, city, received_at_unix_ms FROM residuals",
          "DROP TABLE residuals", "ALTER TABLE residuals_flat RENAME TO residuals",
          "ALTER TABLE residuals ADD PRIMARY KEY (fingerprint, statistic, session, window_index)",
          "DROP FUNCTION clearcert_residual_partition",
          "ALTER TABLE session_summaries DROP COLUMN first_day, DROP COLUMN retired",
          "DELETE FROM schema_migrations WHERE version = 3"}) {
      c.run(sql);
    }
  }
  auto store = open(&now);
  EXPECT_EQ(partitions(), (std::vector<std::string>{"residual_windows_5", "residual_windows_6"}));
  EXPECT_EQ(sql_int("SELECT count(*) FROM residual_windows_5"), 6);
  EXPECT_EQ(sql_int("SELECT count(*) FROM session_summaries WHERE first_day = 6"), 1);
  EXPECT_EQ(store->retire_windows_before(6).windows, 6u);
  EXPECT_EQ(store->list_windows(kFp, kStat, AllSessions{}).windows.size(), 3u);
}

}  // namespace
}  // namespace clearcert::calibration
