// The per-session summaries both stores keep on ingest (store.hpp, SessionSummary) against a
// recomputation from the stored windows, on SQLite and on a real PostgreSQL server started
// once for the binary: equal bit for bit for every kind of selection, after random batches
// with keys re-sent (with other values) in later batches and within a batch, and a batch the
// store rejects as a whole; equal again when a database of the previous schema is migrated
// (the back-fill); and the version FreezeVersion computes from them equals, bit for bit, the
// one computed from the windows.
#include <gtest/gtest.h>
#include <libpq-fe.h>
#include <sqlite3.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <ostream>
#include <random>
#include <span>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "calibration.hpp"
#include "clearcert/calibration/postgres_store.hpp"
#include "clearcert/calibration/sqlite_store.hpp"
#include "clearcert/calibration/store.hpp"
#include "postgres_server.hpp"
#include "support.hpp"

namespace clearcert::calibration {
namespace {

std::uint64_t bits(double d) { return std::bit_cast<std::uint64_t>(d); }

testing::PostgresServer& shared_postgres_server() {
  static testing::PostgresServer server;
  return server;
}

// One back end: a fresh database, (re)opened by open(); sql() runs a statement on it directly,
// to take the database back to the schema before the summaries.
struct Backend {
  std::function<std::unique_ptr<ResidualStore>()> open;
  std::function<void(const std::string&)> sql;
  std::vector<std::string> downgrade;  // statements that undo the summaries' migration
  std::shared_ptr<void> keep_alive;
};

struct BackendFactory {
  std::string name;
  std::function<std::optional<std::string>()> unavailable;
  std::function<Backend()> fresh;
};

void PrintTo(const BackendFactory& f, std::ostream* os) { *os << f.name; }

BackendFactory sqlite_backend() {
  return {"sqlite", [] { return std::optional<std::string>(); },
          [] {
            auto dir = std::make_shared<testing::TempDir>();
            const auto path = dir->path() / "store.sqlite";
            // Migrations 6 (tags on the summary row), 5 (monitor) and 4 (retention) first:
            // the schema version is the highest applied.
            std::vector<std::string> downgrade = testing::sqlite_schema_5();
            for (const char* sql :
                 {"DROP TABLE monitors", "DROP TABLE monitor_units",
                  "DELETE FROM schema_migrations WHERE version = 5",
                  "DROP INDEX sessions_live_by_day", "ALTER TABLE sessions DROP COLUMN first_day",
                  "ALTER TABLE sessions DROP COLUMN retired",
                  "DELETE FROM schema_migrations WHERE version = 4", "DROP TABLE session_summaries",
                  "DROP TABLE session_tags", "DELETE FROM schema_migrations WHERE version = 3",
                  "PRAGMA user_version = 2"}) {
              downgrade.emplace_back(sql);
            }
            return Backend{
                [path] { return open_sqlite_store(path); },
                [path](const std::string& sql) {
                  sqlite3* db = nullptr;
                  char* error = nullptr;
                  if (sqlite3_open(path.c_str(), &db) != SQLITE_OK ||
                      sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error) != SQLITE_OK) {
                    ADD_FAILURE() << sql << ": " << sqlite3_errmsg(db);
                  }
                  sqlite3_free(error);
                  sqlite3_close(db);
                },
                std::move(downgrade), dir};
          }};
}

BackendFactory postgres_backend() {
  return {"postgres", [] { return testing::PostgresServer::unavailable(); },
          [] {
            static int next = 0;
            auto db = std::make_shared<testing::ScratchDatabase>(
                shared_postgres_server(), "summaries_" + std::to_string(next++));
            // Migrations 5 (monitor), 4 (integer keys) and 3 (day partitions) first: the
            // schema version is the highest applied.
            std::vector<std::string> downgrade = testing::postgres_schema_3();
            for (const char* sql :
                 {"CREATE TABLE residuals_flat (LIKE residuals)",
                  "ALTER TABLE residuals_flat DROP COLUMN day",
                  "INSERT INTO residuals_flat SELECT fingerprint, statistic, session, "
                  "window_index, vehicle, plan_time_margin, realized_certified_margin, "
                  "realized_distance, plan_time, site, city, received_at_unix_ms "
                  "FROM residuals",
                  "DROP TABLE residuals", "ALTER TABLE residuals_flat RENAME TO residuals",
                  "ALTER TABLE residuals ADD PRIMARY KEY "
                  "(fingerprint, statistic, session, window_index)",
                  "DROP FUNCTION clearcert_residual_partition",
                  "DELETE FROM schema_migrations WHERE version = 3", "DROP TABLE session_summaries",
                  "DROP TABLE session_tags", "DROP FUNCTION clearcert_ieee_minus",
                  "DELETE FROM schema_migrations WHERE version = 2"}) {
              downgrade.emplace_back(sql);
            }
            return Backend{[db] { return open_postgres_store(db->uri()); },
                           [db](const std::string& sql) {
                             PGconn* c = PQconnectdb(db->uri().c_str());
                             PGresult* r = PQexec(c, sql.c_str());
                             const ExecStatusType status = PQresultStatus(r);
                             if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK) {
                               ADD_FAILURE() << sql << ": " << PQresultErrorMessage(r);
                             }
                             PQclear(r);
                             PQfinish(c);
                           },
                           std::move(downgrade), db};
          }};
}

constexpr const char* kFp = "0123456789abcdef";

// A pool of windows over 40 sessions; the values include zeros of both signs, integral and
// huge doubles (residuals that overflow to ±inf), tags that change within a session and plan
// times spread over [0, 100).
std::vector<ResidualRecord> random_windows(std::mt19937_64& rng, std::size_t count) {
  std::uniform_int_distribution<int> session(0, 39), window(0, 60), pick(0, 19);
  std::uniform_real_distribution<double> u(-2, 2), t(0, 100);
  auto value = [&] {
    switch (pick(rng)) {
      case 0:
        return 0.0;
      case 1:
        return -0.0;
      case 2:
        return std::floor(u(rng) * 1e6);
      case 3:
        return std::copysign(1.5e308, u(rng));
      default:
        return u(rng);
    }
  };
  const std::vector<std::string> sites = {"site-a", "site-b", ""};
  const std::vector<std::string> cities = {"Berkeley", "Pasadena"};
  std::vector<ResidualRecord> out;
  for (std::size_t i = 0; i < count; ++i) {
    ResidualRecord r;
    r.fingerprint = kFp;
    r.statistic = pick(rng) < 2 ? "cvar0.30" : "nominal";
    r.vehicle = "vehicle-" + std::to_string(pick(rng));
    const int s = session(rng);
    r.session = "DR_USA/track_" + std::to_string(s % 7) + ".csv#" + std::to_string(s);
    r.window = static_cast<std::uint32_t>(window(rng));
    r.plan_time_margin = value();
    r.realized_certified_margin = value();
    r.realized_distance = value();
    // Sessions 0-9 stay in [10 + s, 20 + s): they fall inside the tested ranges.
    r.plan_time = s < 10 ? 10.0 + s + u(rng) * 0.1 + 0.5 : t(rng);
    r.site = sites[static_cast<std::size_t>(s + pick(rng) / 18) % sites.size()];
    r.city = cities[static_cast<std::size_t>(s) % cities.size()];
    out.push_back(std::move(r));
  }
  // Runs of one session, as vehicles send them, but not all: sort most of the batch.
  std::sort(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(out.size() * 3 / 4),
            [](const ResidualRecord& a, const ResidualRecord& b) { return a.session < b.session; });
  return out;
}

std::vector<SessionSelection> selections() {
  return {AllSessions{},
          SessionList{
              {"DR_USA/track_3.csv#3", "nope", "DR_USA/track_0.csv#14", "DR_USA/track_3.csv#3"}},
          TagSelection{"site", "site-a"},
          TagSelection{"site", ""},
          TagSelection{"city", "Pasadena"},
          TagSelection{"city", "Nowhere"},
          TimeRange{10, 20},
          TimeRange{0, 100.5}};
}

// The store's summaries, and the version from them, equal the recomputation from its windows.
void expect_summaries_match_windows(ResidualStore& store, const std::string& context) {
  const std::vector<double> etas = {0.5, 0.2, 0.1, 0.01};
  for (const std::string statistic : {"nominal", "cvar0.30"}) {
    for (const SessionSelection& selection : selections()) {
      SCOPED_TRACE(context + ", " + statistic + ", selection #" +
                   std::to_string(selection.index()));
      const WindowSet windows = store.list_windows(kFp, statistic, selection);
      const SessionSummaries expected = summarize_windows(windows);
      const SessionSummaries actual = store.list_session_summaries(kFp, statistic, selection);
      ASSERT_EQ(actual.sessions, expected.sessions);
      ASSERT_EQ(actual.summaries.size(), expected.summaries.size());
      for (std::size_t u = 0; u < expected.summaries.size(); ++u) {
        const SessionSummary& a = actual.summaries[u];
        const SessionSummary& e = expected.summaries[u];
        EXPECT_EQ(std::make_tuple(a.windows, bits(a.unit_score), bits(a.coverage_slack)),
                  std::make_tuple(e.windows, bits(e.unit_score), bits(e.coverage_slack)))
            << expected.sessions[u] << ": (" << a.windows << ", " << a.unit_score << ", "
            << a.coverage_slack << ") expected (" << e.windows << ", " << e.unit_score << ", "
            << e.coverage_slack << ")";
      }
      if (windows.windows.empty()) continue;
      const VersionInfo from_windows = compute_version(windows, etas);
      const VersionInfo from_summaries = compute_version(actual, etas);
      EXPECT_EQ(from_summaries.n, from_windows.n);
      EXPECT_EQ(from_summaries.windows, from_windows.windows);
      EXPECT_EQ(from_summaries.sessions, from_windows.sessions);
      ASSERT_EQ(from_summaries.quantiles.size(), from_windows.quantiles.size());
      for (std::size_t i = 0; i < etas.size(); ++i) {
        const Quantile& a = from_summaries.quantiles[i];
        const Quantile& e = from_windows.quantiles[i];
        EXPECT_EQ(std::make_tuple(bits(a.eta), a.k, bits(a.q_hat)),
                  std::make_tuple(bits(e.eta), e.k, bits(e.q_hat)))
            << "eta " << e.eta;
      }
    }
  }
}

class SessionSummaryTest : public ::testing::TestWithParam<BackendFactory> {
 protected:
  void SetUp() override {
    if (const auto why = GetParam().unavailable()) GTEST_SKIP() << *why;
    backend_ = GetParam().fresh();
    store_ = backend_.open();
  }

  // Eight batches drawn from a growing pool: each re-sends some earlier keys with new values
  // (the first write must win) and repeats some keys within itself.
  void ingest(std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::vector<ResidualRecord> sent;
    for (int batch = 0; batch < 8; ++batch) {
      std::vector<ResidualRecord> records = random_windows(rng, 300);
      for (std::size_t i = 0; i < sent.size() && i < 120; i += 3) {
        ResidualRecord again = sent[(i * 7919 + static_cast<std::size_t>(batch)) % sent.size()];
        again.plan_time_margin += 1;  // a different value: it must not count
        again.plan_time = 1000;       // and must not widen the session's plan-time range
        again.site = "resent";
        records.insert(records.begin() + static_cast<std::ptrdiff_t>(i % records.size()), again);
      }
      records.push_back(records.front());
      records.back().realized_distance = -7;
      const SubmitResult r = store_->append_residuals(records);
      EXPECT_EQ(r.stored + r.duplicates, records.size());
      sent.insert(sent.end(), records.begin(), records.end());
    }
  }

  Backend backend_;
  std::unique_ptr<ResidualStore> store_;
};

TEST_P(SessionSummaryTest, SummariesEqualARecomputationFromTheWindows) {
  ingest(20261215);
  expect_summaries_match_windows(*store_, "after ingest");
  // Some windows of the summaries' sessions can only be counted once.
  const SessionSummaries before = store_->list_session_summaries(kFp, "nominal", AllSessions{});
  ASSERT_FALSE(before.sessions.empty());

  // A batch with new windows of new and known sessions, and one the store refuses (a NaN m̂:
  // NOT NULL in SQLite; a NUL byte in the vehicle: invalid UTF-8 in PostgreSQL) after them:
  // nothing of it may reach a summary.
  std::mt19937_64 rng(7);
  std::vector<ResidualRecord> rejected = random_windows(rng, 200);
  for (ResidualRecord& r : rejected) r.window += 1000;  // all new keys
  rejected[50].session = "a-brand-new-session";
  ResidualRecord poison = rejected[150];
  poison.window += 100000;  // a key of its own: a duplicate's values need not reach the store
  poison.plan_time_margin = std::numeric_limits<double>::quiet_NaN();
  poison.vehicle = std::string("bad\0vehicle", 11);
  rejected.insert(rejected.begin() + 180, poison);
  EXPECT_THROW(store_->append_residuals(rejected), StoreError);
  const SessionSummaries after = store_->list_session_summaries(kFp, "nominal", AllSessions{});
  EXPECT_EQ(after.sessions, before.sessions);
  ASSERT_EQ(after.summaries.size(), before.summaries.size());
  for (std::size_t u = 0; u < before.summaries.size(); ++u) {
    EXPECT_EQ(after.summaries[u].windows, before.summaries[u].windows) << before.sessions[u];
  }
  expect_summaries_match_windows(*store_, "after a rejected batch");

  // The same windows sent again, all of them: duplicates, nothing changes.
  std::mt19937_64 again(20261215);
  for (int batch = 0; batch < 8; ++batch) {
    const std::vector<ResidualRecord> records = random_windows(again, 300);
    EXPECT_EQ(store_->append_residuals(records).stored, 0u);
  }
  const SessionSummaries resent = store_->list_session_summaries(kFp, "nominal", AllSessions{});
  EXPECT_EQ(resent.sessions, before.sessions);
  for (std::size_t u = 0; u < before.summaries.size(); ++u) {
    EXPECT_EQ(resent.summaries[u].windows, before.summaries[u].windows) << before.sessions[u];
  }
  expect_summaries_match_windows(*store_, "after re-sending everything");
}

TEST_P(SessionSummaryTest, TheMigrationBackFillsADatabaseOfThePreviousSchema) {
  ingest(99);
  store_.reset();
  for (const std::string& sql : backend_.downgrade) backend_.sql(sql);
  store_ = backend_.open();  // migrates: the summaries come from the stored windows
  expect_summaries_match_windows(*store_, "after the back-fill");
  // And ingest keeps them up to date from there.
  std::mt19937_64 rng(5);
  std::vector<ResidualRecord> more = random_windows(rng, 300);
  for (ResidualRecord& r : more) r.window += 2000;
  EXPECT_GT(store_->append_residuals(more).stored, 0u);
  expect_summaries_match_windows(*store_, "after ingest on the back-filled database");
}

TEST_P(SessionSummaryTest, ConcurrentOverlappingBatchesCountEveryWindowOnce) {
  // Four writers send the same pool in different orders: each window is stored by one of them
  // and must be counted by that one only.
  std::mt19937_64 rng(11);
  const std::vector<ResidualRecord> pool = random_windows(rng, 1200);
  std::vector<std::thread> writers;
  for (int w = 0; w < 4; ++w) {
    writers.emplace_back([&, w] {
      std::vector<ResidualRecord> mine = pool;
      std::shuffle(mine.begin(), mine.end(), std::mt19937_64(static_cast<std::uint64_t>(w)));
      for (std::size_t i = 0; i < mine.size(); i += 200) {
        store_->append_residuals(
            std::span(mine).subspan(i, std::min<std::size_t>(200, mine.size() - i)));
      }
    });
  }
  for (std::thread& t : writers) t.join();
  expect_summaries_match_windows(*store_, "after concurrent writers");
}

INSTANTIATE_TEST_SUITE_P(BackEnds, SessionSummaryTest,
                         ::testing::Values(sqlite_backend(), postgres_backend()),
                         [](const auto& info) { return info.param.name; });

}  // namespace
}  // namespace clearcert::calibration
