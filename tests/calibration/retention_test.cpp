// Retention of raw windows on the SQLite store (docs/calibration-service.md, "Retention"): the
// day each session belongs to, retirement of old days, what survives it (summaries, versions,
// their q̂), re-sent windows of retired sessions, the schema migration, the config key. The
// days come from an injected clock: nothing sleeps.
#include <gtest/gtest.h>

#include <sqlite3.h>

#include <fstream>
#include <stdexcept>

#include "clearcert/calibration/config.hpp"
#include "clearcert/calibration/sqlite_store.hpp"
#include "clearcert/error.hpp"
#include "retention.hpp"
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
  EXPECT_EQ(testing::sql_int(dir.path() / "c.db",
                             "SELECT count(*) FROM sessions WHERE first_day = 100"),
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
  exec_sql(db,
           "DROP INDEX sessions_live_by_day; ALTER TABLE sessions DROP COLUMN first_day; "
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
    std::ofstream(dir.path() / "c.yaml") << "database: \"" << database << "\"\ninsecure: true\n"
                                         << extra;
    return load_config(dir.path() / "c.yaml");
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
  EXPECT_THROW(load("postgresql://calib@db/fleet", "retention_days: 30\n"), InvalidArgument);
}

}  // namespace
}  // namespace clearcert::calibration
