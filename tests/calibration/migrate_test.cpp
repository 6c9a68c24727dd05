// The SQLite -> PostgreSQL migration (migrate_store.hpp) against a real PostgreSQL server,
// started once for this binary: a SQLite store with several fingerprints, statistics, tagged
// residuals, versions (one with q̂ = +inf) and aliases moved several times is copied, then every
// call of both stores and every row of both schemas must be equal (doubles bit for bit); the
// next freeze continues the numbering; a refused or failed copy leaves the target exactly as it
// was; a live source is copied as one snapshot; and the real binary runs it with its exit codes.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <libpq-fe.h>
#include <spawn.h>
#include <sqlite3.h>
#include <sys/resource.h>
#include <sys/wait.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <random>
#include <thread>
#include <tuple>

#include "clearcert/calibration/config.hpp"
#include "clearcert/calibration/migrate_store.hpp"
#include "clearcert/calibration/postgres_store.hpp"
#include "clearcert/calibration/sqlite_store.hpp"
#include "clearcert/error.hpp"
#include "postgres_server.hpp"
#include "support.hpp"

extern char** environ;

namespace clearcert::calibration {
namespace {

using testing::TempDir;

testing::PostgresServer* server() {
  if (testing::PostgresServer::unavailable()) return nullptr;
  static testing::PostgresServer s;
  return &s;
}

#define REQUIRE_POSTGRES()                                                               \
  if (!server()) {                                                                       \
    GTEST_SKIP() << "no PostgreSQL server: " << *testing::PostgresServer::unavailable(); \
  }

// A database of its own for one test, dropped at the end (declare it before the stores).
struct Database : testing::ScratchDatabase {
  explicit Database(std::string name) : ScratchDatabase(*server(), std::move(name)) {}
};

// Rows as text; doubles in hexadecimal (%a), so equal text means equal bits.
using Rows = std::vector<std::vector<std::string>>;

std::string exact(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%a", v);
  return b;
}

Rows sqlite_rows(const std::filesystem::path& db, const std::string& sql) {
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(h, sql.c_str(), -1, &s, nullptr), SQLITE_OK) << sqlite3_errmsg(h);
  Rows out;
  while (sqlite3_step(s) == SQLITE_ROW) {
    std::vector<std::string> row;
    for (int i = 0; i < sqlite3_column_count(s); ++i) {
      switch (sqlite3_column_type(s, i)) {
        case SQLITE_NULL:
          row.emplace_back("NULL");
          break;
        case SQLITE_FLOAT:
          row.push_back(exact(sqlite3_column_double(s, i)));
          break;
        case SQLITE_INTEGER:
          row.push_back(std::to_string(sqlite3_column_int64(s, i)));
          break;
        default:
          row.emplace_back(static_cast<const char*>(sqlite3_column_blob(s, i)),
                           static_cast<std::size_t>(sqlite3_column_bytes(s, i)));
      }
    }
    out.push_back(std::move(row));
  }
  sqlite3_finalize(s);
  sqlite3_close(h);
  return out;
}

Rows pg_rows(const std::string& uri, const std::string& sql) {
  PGconn* c = PQconnectdb(uri.c_str());
  EXPECT_EQ(PQstatus(c), CONNECTION_OK) << PQerrorMessage(c);
  PGresult* r = PQexec(c, sql.c_str());
  EXPECT_EQ(PQresultStatus(r), PGRES_TUPLES_OK) << sql << ": " << PQresultErrorMessage(r);
  Rows out;
  for (int i = 0; i < PQntuples(r); ++i) {
    std::vector<std::string> row;
    for (int j = 0; j < PQnfields(r); ++j) {
      if (PQgetisnull(r, i, j)) {
        row.emplace_back("NULL");
      } else if (PQftype(r, j) == 701) {  // float8: shortest exact text, "Infinity"
        row.push_back(exact(std::strtod(PQgetvalue(r, i, j), nullptr)));
      } else {
        row.emplace_back(PQgetvalue(r, i, j), static_cast<std::size_t>(PQgetlength(r, i, j)));
      }
    }
    out.push_back(std::move(row));
  }
  PQclear(r);
  PQfinish(c);
  return out;
}

// Every table of the PostgreSQL schema, rows in a fixed order (alias history by id).
Rows pg_everything(const std::string& uri) {
  Rows out;
  for (const char* sql : {"SELECT 'residuals', * FROM residuals ORDER BY 2, 3, 4, 5",
                          "SELECT 'versions', * FROM versions ORDER BY 2, 3",
                          "SELECT 'counters', * FROM version_counters ORDER BY 2",
                          "SELECT 'quantiles', * FROM version_quantiles ORDER BY 2, 3, 4",
                          "SELECT 'sessions', fingerprint, version, md5(sessions) FROM "
                          "version_sessions ORDER BY 2, 3",
                          "SELECT 'aliases', * FROM aliases ORDER BY 2, 3",
                          "SELECT 'history', * FROM alias_history ORDER BY 2"}) {
    const Rows rows = pg_rows(uri, sql);
    out.insert(out.end(), rows.begin(), rows.end());
  }
  return out;
}

const std::vector<std::string> kStatistics = {"nominal", "cvar0.30"};

// Tagged residuals with edge values: names whose byte order differs from a linguistic one, a
// window beyond int32, denormals and tiny values, -0.0 (SQLite reads it back as 0.0).
std::vector<ResidualRecord> records_for(const std::string& fingerprint, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-3, 3);
  std::vector<ResidualRecord> out;
  const std::vector<std::string> names = {"b/x.csv#2", "B/x.csv#1", "a_1", "a-1", "a.1",
                                          "Z",         "z",         "10",  "9",   "a/b#10"};
  for (std::size_t s = 0; s < names.size(); ++s) {
    for (std::uint32_t w = 0; w < 1 + s % 4; ++w) {
      for (const std::string& statistic : kStatistics) {
        ResidualRecord r;
        r.fingerprint = fingerprint;
        r.statistic = statistic;
        r.vehicle = "vehicle-" + std::to_string(s % 3);
        r.session = names[s];
        r.window = w * 7 + (s == 0 ? 4'000'000'000u : 0);
        r.plan_time_margin = s == 2 ? 4.9e-324 : u(rng);
        r.realized_certified_margin = u(rng) * 1e-300;
        r.realized_distance = s == 1 ? -0.0 : std::nextafter(u(rng), 10.0);
        r.plan_time = 100.0 * static_cast<double>(s) + w + 0.1;
        r.site = s % 2 ? "site-a" : "";
        r.city = s % 3 ? "Berlin" : "Zürich";
        out.push_back(std::move(r));
      }
    }
  }
  return out;
}

VersionInfo version_of(ResidualStore& store, const std::string& fingerprint,
                       const std::string& statistic, const SessionSelection& selection,
                       bool unreachable) {
  VersionInfo v;
  v.fingerprint = fingerprint;
  v.statistic = statistic;
  v.sessions = store.list_windows(fingerprint, statistic, selection).sessions;
  v.n = v.sessions.size();
  v.windows = 3 * v.sessions.size();
  v.quantiles = {{0.1, 17, 0.123456789012345678}, {0.2, 3, -1e-310}};
  if (unreachable)
    v.quantiles.push_back({0.05, std::nullopt, std::numeric_limits<double>::infinity()});
  v.created_at_unix_ms = 1'700'000'000'123 + static_cast<std::int64_t>(v.n);
  v.note = "note ü \"quoted\" ' ; DROP TABLE versions; --";
  v.selection = statistic + " selection";
  return v;
}

// fp-a: both statistics, three versions, aliases moved back and forth; fp-b: one version with
// q̂ = +inf; fp-c: residuals only.
void fill_source(ResidualStore& store) {
  for (const char* fingerprint : {"fp-a", "fp-b", "fp-c"}) {
    store.append_residuals(records_for(fingerprint, std::hash<std::string>{}(fingerprint)));
  }
  ASSERT_EQ(store.create_version(version_of(store, "fp-a", "nominal", AllSessions{}, false)), 1u);
  ASSERT_EQ(store.create_version(
                version_of(store, "fp-a", "cvar0.30", TagSelection{"site", "site-a"}, true)),
            2u);
  ASSERT_EQ(store.create_version(
                version_of(store, "fp-a", "nominal", SessionList{{"Z", "z", "9"}}, false)),
            3u);
  ASSERT_EQ(store.create_version(version_of(store, "fp-b", "cvar0.30", AllSessions{}, true)), 1u);
  store.set_alias("fp-a", "production", 1);
  store.set_alias("fp-a", "canary", 2);
  store.set_alias("fp-a", "production", 3);
  store.set_alias("fp-b", "production", 1);
  store.set_alias("fp-a", "production", 1);  // a rollback
  store.set_alias("fp-a", "canary", 3);
  // The coverage monitor's record of production -> 1, saved twice (revision 2, two units).
  MonitorRecord m;
  m.fingerprint = "fp-a";
  m.alias = "production";
  m.version = 1;
  m.calibration = "0x1p-2 0x0p+0";
  m.state = "{\"pass\": 1}";
  ASSERT_TRUE(store.save_monitor(m, {}));
  m.revision = 1;
  m.state = "{\"pass\": 2}";
  const std::vector<MonitorUnit> units = {{"b_1", 0.5}, {"a_1", -0.25}};
  ASSERT_TRUE(store.save_monitor(m, units));
}

void expect_same(const WindowSet& a, const WindowSet& b, const std::string& what) {
  ASSERT_EQ(a.sessions, b.sessions) << what;
  ASSERT_EQ(a.windows.size(), b.windows.size()) << what;
  for (std::size_t i = 0; i < a.windows.size(); ++i) {
    const StoredWindow& x = a.windows[i];
    const StoredWindow& y = b.windows[i];
    EXPECT_EQ(std::make_tuple(x.unit, x.window, exact(x.plan_time_margin),
                              exact(x.realized_certified_margin), exact(x.realized_distance)),
              std::make_tuple(y.unit, y.window, exact(y.plan_time_margin),
                              exact(y.realized_certified_margin), exact(y.realized_distance)))
        << what << " window " << i;
  }
}

void expect_same(const VersionInfo& a, const VersionInfo& b) {
  EXPECT_EQ(std::tie(a.fingerprint, a.version, a.statistic, a.n, a.windows, a.created_at_unix_ms,
                     a.note, a.selection),
            std::tie(b.fingerprint, b.version, b.statistic, b.n, b.windows, b.created_at_unix_ms,
                     b.note, b.selection));
  ASSERT_EQ(a.quantiles.size(), b.quantiles.size());
  for (std::size_t i = 0; i < a.quantiles.size(); ++i) {
    EXPECT_EQ(exact(a.quantiles[i].eta), exact(b.quantiles[i].eta));
    EXPECT_EQ(a.quantiles[i].k, b.quantiles[i].k);
    EXPECT_EQ(exact(a.quantiles[i].q_hat), exact(b.quantiles[i].q_hat));
  }
}

// Every read of the interface, on both stores.
void expect_same_stores(ResidualStore& sqlite, ResidualStore& postgres,
                        const std::vector<std::string>& fingerprints) {
  const std::vector<SessionSelection> selections = {
      AllSessions{}, SessionList{{"z", "a_1", "missing", "Z"}}, TagSelection{"site", "site-a"},
      TagSelection{"city", "Zürich"}, TimeRange{0, 450}};
  for (const std::string& f : fingerprints) {
    for (const std::string& statistic : kStatistics) {
      for (std::size_t i = 0; i < selections.size(); ++i) {
        expect_same(sqlite.list_windows(f, statistic, selections[i]),
                    postgres.list_windows(f, statistic, selections[i]),
                    f + " " + statistic + " selection " + std::to_string(i));
        // The summaries the copy filled, against the source's and against its own windows.
        const SessionSummaries x = sqlite.list_session_summaries(f, statistic, selections[i]);
        const SessionSummaries y = postgres.list_session_summaries(f, statistic, selections[i]);
        const SessionSummaries z =
            summarize_windows(postgres.list_windows(f, statistic, selections[i]));
        ASSERT_EQ(x.sessions, y.sessions) << f << " " << statistic << " selection " << i;
        ASSERT_EQ(z.sessions, y.sessions) << f << " " << statistic << " selection " << i;
        for (std::size_t u = 0; u < y.summaries.size(); ++u) {
          for (const SessionSummary* other : {&x.summaries[u], &z.summaries[u]}) {
            EXPECT_EQ(std::make_tuple(other->windows, exact(other->unit_score),
                                      exact(other->coverage_slack)),
                      std::make_tuple(y.summaries[u].windows, exact(y.summaries[u].unit_score),
                                      exact(y.summaries[u].coverage_slack)))
                << f << " " << statistic << " session " << y.sessions[u];
          }
        }
      }
      const auto a = sqlite.latest_version(f, statistic);
      const auto b = postgres.latest_version(f, statistic);
      ASSERT_EQ(a.has_value(), b.has_value()) << f << " " << statistic;
      if (a) expect_same(*a, *b);
    }
    const auto a = sqlite.latest_version(f, std::nullopt);
    const auto b = postgres.latest_version(f, std::nullopt);
    ASSERT_EQ(a.has_value(), b.has_value()) << f;
    if (a) expect_same(*a, *b);
    const std::vector<VersionInfo> versions = sqlite.list_versions(f);
    const std::vector<VersionInfo> copied = postgres.list_versions(f);
    ASSERT_EQ(versions.size(), copied.size()) << f;
    for (std::size_t i = 0; i < versions.size(); ++i) {
      expect_same(versions[i], copied[i]);
      const auto got = postgres.get_version(f, versions[i].version);
      ASSERT_TRUE(got.has_value());
      expect_same(versions[i], *got);
      EXPECT_EQ(sqlite.version_sessions(f, versions[i].version),
                postgres.version_sessions(f, versions[i].version))
          << f << " version " << versions[i].version;
    }
    EXPECT_EQ(sqlite.list_aliases(f), postgres.list_aliases(f)) << f;
    for (const auto& [alias, version] : sqlite.list_aliases(f)) {
      EXPECT_EQ(postgres.get_alias(f, alias), std::optional<std::uint64_t>(version));
      const std::optional<MonitorRecord> x = sqlite.load_monitor(f, alias, version, true);
      const std::optional<MonitorRecord> y = postgres.load_monitor(f, alias, version, true);
      ASSERT_EQ(x.has_value(), y.has_value()) << f << " " << alias;
      if (!x) continue;
      EXPECT_EQ(std::tie(x->revision, x->calibration, x->state, x->updated_at_unix_ms),
                std::tie(y->revision, y->calibration, y->state, y->updated_at_unix_ms));
      ASSERT_EQ(x->units.size(), y->units.size());
      for (std::size_t i = 0; i < x->units.size(); ++i) {
        EXPECT_EQ(x->units[i].session, y->units[i].session);
        EXPECT_EQ(exact(x->units[i].unit_score), exact(y->units[i].unit_score));
      }
    }
  }
}

// The rows of both schemas that the interface does not show (vehicle, plan time, tags,
// received_at, alias timestamps and history), the copied fingerprints only.
void expect_same_rows(const std::filesystem::path& db, const std::string& uri) {
  const std::string copied = " WHERE fingerprint IN ('fp-a', 'fp-b', 'fp-c') ";
  const std::string residuals =
      "SELECT fingerprint, statistic, session, window_index, vehicle, plan_time_margin, "
      "realized_certified_margin, realized_distance, plan_time, site, city, received_at_unix_ms "
      "FROM residuals" +
      copied + "ORDER BY fingerprint, statistic, session, window_index";
  const Rows rows = sqlite_rows(db, residuals);
  EXPECT_EQ(rows.size(), 3 * records_for("x", 0).size());
  EXPECT_EQ(pg_rows(uri, residuals), rows);
  // What ingest relies on to look up only windows it may hold: each session's highest window.
  EXPECT_EQ(
      pg_rows(uri,
              "SELECT count(*) FROM session_summaries s WHERE last_window <> "
              "(SELECT max(window_index) FROM residual_windows w WHERE w.session_id = s.id)")[0][0],
      "0");
  for (const std::string& sql :
       {"SELECT fingerprint, version, statistic, units, windows, created_at_unix_ms, note, "
        "selection FROM versions" +
            copied + "ORDER BY 1, 2",
        "SELECT fingerprint, version, eta, k, q_hat FROM version_quantiles" + copied +
            "ORDER BY 1, 2, 3",
        "SELECT fingerprint, alias, version, updated_at_unix_ms FROM aliases" + copied +
            "ORDER BY 1, 2"}) {
    EXPECT_EQ(pg_rows(uri, sql), sqlite_rows(db, sql)) << sql;
  }
  const std::string history =
      "SELECT fingerprint, alias, version, previous_version, changed_at_unix_ms FROM "
      "alias_history" +
      copied + "ORDER BY ";
  const Rows moves = sqlite_rows(db, history + "rowid");
  EXPECT_EQ(moves.size(), 6u);
  EXPECT_EQ(pg_rows(uri, history + "id"), moves);  // the ids are the target's, the order ours
}

TEST(MigrateStore, CopiesEveryRowAndEveryCallExactlyAndNumberingContinues) {
  REQUIRE_POSTGRES();
  Database target("migrate_exact");
  TempDir dir;
  const auto db = dir.path() / "old.db";
  auto sqlite = open_sqlite_store(db);
  fill_source(*sqlite);
  // Another fingerprint already on PostgreSQL, with alias history: the copy goes next to it,
  // and the history ids of the copied rows are not SQLite's rowids.
  {
    auto before = open_postgres_store(target.uri());
    before->append_residuals(records_for("fp-other", 7));
    before->create_version(version_of(*before, "fp-other", "nominal", AllSessions{}, false));
    before->set_alias("fp-other", "production", 1);
    before->set_alias("fp-other", "production", 1);
  }
  const Rows other = pg_everything(target.uri());

  const MigrationReport report = migrate_sqlite_to_postgres(db, target.uri(), {});
  EXPECT_EQ(report.fingerprints, 3u);
  EXPECT_EQ(report.residuals, 3 * records_for("x", 0).size());
  EXPECT_EQ(report.versions, 4u);
  EXPECT_EQ(report.version_quantiles, 10u);
  EXPECT_EQ(report.version_sessions, 4u);
  EXPECT_EQ(report.version_counters, 2u);
  EXPECT_EQ(report.aliases, 3u);
  EXPECT_EQ(report.alias_history, 6u);
  EXPECT_NE(describe(report).find("residuals 138\n"), std::string::npos) << describe(report);

  auto postgres = open_postgres_store(target.uri());
  expect_same_stores(*sqlite, *postgres, {"fp-a", "fp-b", "fp-c", "fp-none"});
  expect_same_rows(db, target.uri());
  EXPECT_EQ(postgres->get_alias("fp-other", "production"), std::optional<std::uint64_t>(1));
  EXPECT_EQ(postgres->list_versions("fp-other").size(), 1u);

  // The next freeze of each fingerprint numbers after the copied versions.
  EXPECT_EQ(
      postgres->create_version(version_of(*postgres, "fp-a", "nominal", AllSessions{}, false)), 4u);
  EXPECT_EQ(
      postgres->create_version(version_of(*postgres, "fp-b", "nominal", AllSessions{}, false)), 2u);
  EXPECT_EQ(
      postgres->create_version(version_of(*postgres, "fp-c", "nominal", AllSessions{}, false)), 1u);
  EXPECT_EQ(
      postgres->create_version(version_of(*postgres, "fp-other", "nominal", AllSessions{}, false)),
      2u);
}

TEST(MigrateStore, RefusesATargetHoldingACopiedFingerprintAndLeavesItUnchanged) {
  REQUIRE_POSTGRES();
  Database target("migrate_refused");
  TempDir dir;
  const auto db = dir.path() / "old.db";
  fill_source(*open_sqlite_store(db));
  {
    auto before = open_postgres_store(target.uri());
    std::vector<ResidualRecord> one = records_for("fp-c", 1);
    one.resize(1);
    before->append_residuals(one);  // a single residual of one copied fingerprint
    before->append_residuals(records_for("fp-other", 2));
  }
  const Rows before = pg_everything(target.uri());
  try {
    migrate_sqlite_to_postgres(db, target.uri(), {});
    FAIL() << "a target holding fp-c was accepted";
  } catch (const StoreError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("--migrate-from"), std::string::npos) << message;
    EXPECT_NE(message.find("residuals of fingerprint fp-c"), std::string::npos) << message;
    EXPECT_NE(message.find("nothing was copied"), std::string::npos) << message;
  }
  EXPECT_EQ(pg_everything(target.uri()), before);
}

TEST(MigrateStore, AFailureMidwayLeavesTheTargetAsItWas) {
  REQUIRE_POSTGRES();
  Database target("migrate_midway");
  TempDir dir;
  const auto db = dir.path() / "old.db";
  {
    auto sqlite = open_sqlite_store(db);
    fill_source(*sqlite);
    // Residuals are copied last, after every version and alias: bytes that are not UTF-8 (the
    // service's validation would refuse them, the store itself does not) fail that last COPY.
    std::vector<ResidualRecord> bad = records_for("fp-z", 3);
    bad.back().session = "bad\xff";
    sqlite->append_residuals(bad);
  }
  { open_postgres_store(target.uri())->append_residuals(records_for("fp-other", 2)); }
  const Rows before = pg_everything(target.uri());
  try {
    migrate_sqlite_to_postgres(db, target.uri(), {});
    FAIL() << "invalid UTF-8 was copied";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("COPY migrated_residuals"), std::string::npos) << e.what();
  }
  EXPECT_EQ(pg_everything(target.uri()), before);
  EXPECT_TRUE(pg_rows(target.uri(), "SELECT 1 FROM versions").empty());

  // A failure on this side, in the middle of a COPY (a corrupt session set, written past the
  // immutability triggers): the COPY is aborted and the transaction rolled back.
  const auto corrupt = dir.path() / "corrupt.db";
  fill_source(*open_sqlite_store(corrupt));
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(corrupt.c_str(), &h), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(h,
                         "DROP TRIGGER version_sessions_no_update; "
                         "UPDATE version_sessions SET sessions = x'ffffffff' "
                         "WHERE fingerprint = 'fp-b'",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(h);
  try {
    migrate_sqlite_to_postgres(corrupt, target.uri(), {});
    FAIL() << "a corrupt session set was copied";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("corrupt session set"), std::string::npos) << e.what();
  }
  EXPECT_EQ(pg_everything(target.uri()), before);
}

TEST(MigrateStore, RefusesASourceOrTargetItCannotUseNamingTheFlag) {
  TempDir dir;
  const std::string uri = "postgresql://postgres@127.0.0.1:1/none";
  auto field_of = [&](const std::filesystem::path& source, const std::string& target) {
    try {
      migrate_sqlite_to_postgres(source, target, {});
    } catch (const InvalidArgument& e) {
      return e.field() + ": " + e.reason();
    }
    return std::string("accepted");
  };
  EXPECT_NE(field_of(dir.path() / "missing.db", uri).find("--migrate-from: "), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "missing.db"));  // not created either
  std::ofstream(dir.path() / "junk.db") << "not a database, certainly not a calibration store";
  EXPECT_NE(field_of(dir.path() / "junk.db", uri).find("not a readable calibration store"),
            std::string::npos);
  {
    open_sqlite_store(dir.path() / "newer.db").reset();
    sqlite3* h = nullptr;
    ASSERT_EQ(sqlite3_open((dir.path() / "newer.db").c_str(), &h), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(h, "INSERT INTO schema_migrations VALUES (99, 'future', 0)", nullptr,
                           nullptr, nullptr),
              SQLITE_OK);
    sqlite3_close(h);
  }
  EXPECT_NE(field_of(dir.path() / "newer.db", uri).find("newer than this build's"),
            std::string::npos);
  EXPECT_NE(field_of(dir.path() / "newer.db", (dir.path() / "target.db").string())
                .find("--migrate-from: copies into a PostgreSQL database"),
            std::string::npos);
}

TEST(MigrateStore, CopiesALiveStoreAsOneSnapshot) {
  REQUIRE_POSTGRES();
  Database target("migrate_live");
  TempDir dir;
  const auto db = dir.path() / "live.db";
  auto sqlite = open_sqlite_store(db);
  constexpr int kBatch = 100;
  // The writer's bound, a few MB of SQLite: unbounded, a slow or hung migration (killed at the
  // ctest timeout, when no destructor runs) left a live.db of 134 MB in /tmp.
  constexpr int kMaxBatches = 2000;
  std::atomic<int> batches{0};
  std::atomic<bool> writing{true};
  std::string writer_error;  // written before `writing` turns false
  // A jthread: if the migration throws, the writer stops and is joined before `dir` is removed,
  // and the test fails with the exception's message. The writer's own exception is kept.
  std::jthread ingest([&](std::stop_token stop) {
    try {
      for (int b = 0; b < kMaxBatches && !stop.stop_requested(); ++b) {
        std::string prefix = std::to_string(b);
        prefix += "x";
        sqlite->append_residuals(testing::make_records("fp-live", "nominal", 1, kBatch, 1, prefix));
        ++batches;
      }
    } catch (const std::exception& e) {
      writer_error = e.what();
    }
    writing = false;
  });
  const auto await_batches = [&](int n) {
    while (batches < n && writing) std::this_thread::yield();
  };
  await_batches(5);
  ASSERT_GE(batches, 5) << writer_error;
  const MigrationReport report = migrate_sqlite_to_postgres(db, target.uri(), {});
  // The writer goes on after the snapshot.
  const int after = batches;
  await_batches(after + 2);
  ingest.request_stop();
  ingest.join();
  ASSERT_EQ(writer_error, "");
  ASSERT_GE(batches, after + 2) << "the writer reached its bound of " << kMaxBatches
                                << " batches before the migration returned";
  EXPECT_GE(report.residuals, 5u * kBatch);
  EXPECT_EQ(report.residuals % kBatch, 0u) << "a batch was half copied";
  EXPECT_LT(report.residuals, static_cast<std::uint64_t>(batches) * kBatch);
  EXPECT_EQ(pg_rows(target.uri(), "SELECT count(*) FROM residuals")[0][0],
            std::to_string(report.residuals));
}

TEST(MigrateStore, CopiesADatabaseOfThePreviousRelease) {
  REQUIRE_POSTGRES();
  Database target("migrate_v1");
  TempDir dir;
  const auto db = dir.path() / "v1.sqlite";
  testing::write_previous_release_store(db);
  const MigrationReport report = migrate_sqlite_to_postgres(db, target.uri(), {});
  EXPECT_EQ(report.residuals, 144u);  // the source is migrated first, as a server would
  auto sqlite = open_sqlite_store(db);
  auto postgres = open_postgres_store(target.uri());
  expect_same_stores(*sqlite, *postgres, {"aaaaaaaaaaaaaaaa", "bbbbbbbbbbbbbbbb"});
  EXPECT_EQ(postgres->version_sessions("aaaaaaaaaaaaaaaa", 1).size(), 12u);
}

// Runs the real binary; returns its exit status and everything it printed.
std::pair<int, std::string> run_binary(const std::vector<std::string>& arguments,
                                       const std::filesystem::path& output) {
  std::vector<std::string> args = {CLEARCERT_CALIBRATION_BINARY};
  args.insert(args.end(), arguments.begin(), arguments.end());
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, 1, output.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  posix_spawn_file_actions_adddup2(&files, 1, 2);
  pid_t pid = -1;
  const int spawned = posix_spawn(&pid, argv[0], &files, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&files);
  if (spawned != 0) return {-1, "cannot spawn"};
  int status = 0;
  waitpid(pid, &status, 0);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, testing::read_file(output)};
}

TEST(MigrateStore, TheBinaryMigratesReportsAndExitsWithTheDocumentedCodes) {
  REQUIRE_POSTGRES();
  Database target("migrate_binary");
  TempDir dir;
  const auto db = dir.path() / "old.db";
  fill_source(*open_sqlite_store(db));
  ServerConfig config = testing::test_config(dir.path());
  config.log_level = "info";
  config.database = target.uri();
  const auto yaml = testing::write_config(config, dir.path() / "fleet.yaml");
  const auto out = dir.path() / "out.txt";

  auto [code, text] = run_binary({"--config", yaml.string(), "--migrate-from", db.string()}, out);
  EXPECT_EQ(code, 0) << text;
  for (const char* line :
       {"fingerprints 3\n", "residuals 138\n", "versions 4\n", "version_quantiles 10\n",
        "version_sessions 4\n", "aliases 3\n", "alias_history 6\n", "version_counters 2\n"}) {
    EXPECT_NE(text.find(line), std::string::npos) << line << " in:\n" << text;
  }
  EXPECT_NE(text.find("migrated " + db.string() + " into postgresql://"), std::string::npos)
      << text;  // the log line
  EXPECT_EQ(pg_rows(target.uri(), "SELECT count(*) FROM residuals")[0][0], "138");

  // The same copy again is refused (it is not idempotent) and changes nothing.
  const Rows once = pg_everything(target.uri());
  std::tie(code, text) =
      run_binary({"--config", yaml.string(), "--migrate-from", db.string()}, out);
  EXPECT_EQ(code, 1) << text;
  EXPECT_EQ(pg_everything(target.uri()), once);
  EXPECT_NE(text.find("--migrate-from " + db.string() + ": nothing was copied"), std::string::npos)
      << text;

  std::tie(code, text) = run_binary(
      {"--config", yaml.string(), "--migrate-from", (dir.path() / "missing.db").string()}, out);
  EXPECT_EQ(code, 2) << text;
  EXPECT_NE(text.find("--migrate-from"), std::string::npos) << text;

  config.database = dir.path() / "sqlite-target.db";
  const auto sqlite_yaml = testing::write_config(config, dir.path() / "sqlite.yaml");
  std::tie(code, text) =
      run_binary({"--config", sqlite_yaml.string(), "--migrate-from", db.string()}, out);
  EXPECT_EQ(code, 2) << text;
  EXPECT_NE(text.find("copies into a PostgreSQL database"), std::string::npos) << text;
  EXPECT_FALSE(std::filesystem::exists(config.database));
}

// Not part of the suite: the rate of a large copy, for docs/benchmarks.md (the command is
// there). CLEARCERT_MIGRATE_BENCH_ROWS sets the number of residuals, 10^6 by default.
TEST(MigrateStore, DISABLED_Benchmark) {
  REQUIRE_POSTGRES();
  const char* env = std::getenv("CLEARCERT_MIGRATE_BENCH_ROWS");
  const int rows = env ? std::atoi(env) : 1'000'000;
  constexpr int kWindows = 10;  // replay-style sessions of 10 windows
  Database target("migrate_bench");
  TempDir dir;
  const auto db = dir.path() / "bench.db";
  {
    auto sqlite = open_sqlite_store(db);
    for (int done = 0; done < rows; done += 10'000) {
      std::string prefix = "DR_USA/t";  // make_records keeps ids under 32 bytes
      prefix.append(std::to_string(done / 10'000)).append(".csv#");
      sqlite->append_residuals(testing::make_records("benchfingerprint", "nominal",
                                                     10'000 / kWindows, kWindows,
                                                     static_cast<std::uint64_t>(done), prefix));
    }
    sqlite->create_version(version_of(*sqlite, "benchfingerprint", "nominal", AllSessions{}, true));
  }
  auto cpu = [] {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
  };
  const double cpu_before = cpu();
  const MigrationReport report = migrate_sqlite_to_postgres(db, target.uri(), {});
  // This process's CPU: the SQLite read and the COPY encoding; the rest is the server's.
  std::printf("%sclient_cpu_seconds %.3f\n", describe(report).c_str(), cpu() - cpu_before);
  EXPECT_EQ(report.residuals, static_cast<std::uint64_t>(rows));

  // For comparison: the same rows through the PostgreSQL store's ingest statement (batches of
  // 10 000, one transaction each), into a database of their own.
  Database ingest("migrate_bench_ingest");
  auto postgres = open_postgres_store(ingest.uri());
  const auto start = std::chrono::steady_clock::now();
  for (int done = 0; done < rows; done += 10'000) {
    std::string prefix = "DR_USA/t";
    prefix.append(std::to_string(done / 10'000)).append(".csv#");
    postgres->append_residuals(testing::make_records("benchfingerprint", "nominal",
                                                     10'000 / kWindows, kWindows,
                                                     static_cast<std::uint64_t>(done), prefix));
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("ingest_statement_seconds %.3f\ningest_statement_residuals_per_second %.0f\n",
              seconds, rows / seconds);
}

}  // namespace
}  // namespace clearcert::calibration
