// The PostgreSQL store against a real server: every call next to the SQLite store doing the
// same (results must be identical, doubles bit for bit), all-or-nothing batches, consecutive
// version numbers under concurrent freezes from two stores (as two servers), concurrent
// migrations, alias history. On CLEARCERT_TEST_POSTGRES_URI when set (a database the test may
// create tables and databases in), else a server it starts itself. Each run uses fresh
// fingerprints, so a database can be reused.
#include "clearcert/calibration/postgres_store.hpp"

#include <gtest/gtest.h>
#include <libpq-fe.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <random>
#include <set>
#include <span>
#include <thread>
#include <tuple>

#include "clearcert/calibration/config.hpp"
#include "clearcert/calibration/open_store.hpp"
#include "clearcert/calibration/sqlite_store.hpp"
#include "clearcert/error.hpp"
#include "postgres_server.hpp"
#include "support.hpp"

namespace clearcert::calibration {
namespace {

using testing::TempDir;

// The database under test: CLEARCERT_TEST_POSTGRES_URI when set (an existing server), else a
// real server this process starts once (postgres_server.hpp).
std::string test_uri() { return testing::shared_test_database_uri(); }

// A fingerprint no earlier run used.
std::string fresh(const std::string& prefix) {
  static std::mt19937_64 rng(std::random_device{}());
  return prefix + "-" + std::to_string(rng());
}

// `uri` with another database name in its path.
std::string with_database(std::string uri, const std::string& database) {
  const std::size_t slash = uri.find('/', uri.find("://") + 3);
  const std::size_t query = uri.find('?', slash);
  if (slash == std::string::npos) return uri + "/" + database;
  uri.replace(slash + 1, (query == std::string::npos ? uri.size() : query) - slash - 1, database);
  return uri;
}

// A plain libpq session for what the store's interface does not show.
class Sql {
 public:
  explicit Sql(const std::string& uri) : c_(PQconnectdb(uri.c_str())) {
    if (PQstatus(c_) != CONNECTION_OK) ADD_FAILURE() << PQerrorMessage(c_);
  }
  ~Sql() { PQfinish(c_); }
  std::string text(const std::string& sql, const std::vector<std::string>& params = {}) {
    std::vector<const char*> values;
    for (const std::string& p : params) values.push_back(p.c_str());
    PGresult* r = PQexecParams(c_, sql.c_str(), static_cast<int>(values.size()), nullptr,
                               values.data(), nullptr, nullptr, 0);
    std::string out;
    const ExecStatusType status = PQresultStatus(r);
    if (status != PGRES_TUPLES_OK && status != PGRES_COMMAND_OK) {
      ADD_FAILURE() << sql << ": " << PQresultErrorMessage(r);
    } else if (PQntuples(r) > 0 && !PQgetisnull(r, 0, 0)) {
      out = PQgetvalue(r, 0, 0);
    }
    PQclear(r);
    return out;
  }

 private:
  PGconn* c_;
};

std::vector<ResidualRecord> records_for(const std::string& fingerprint, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-3, 3);
  std::vector<ResidualRecord> out;
  // Names whose byte order differs from a linguistic order: case, punctuation, digits.
  const std::vector<std::string> names = {"b/x.csv#2", "B/x.csv#1", "a_1", "a-1", "a.1",
                                          "Z",         "z",         "10",  "9",   "a/b#10"};
  for (std::size_t s = 0; s < names.size(); ++s) {
    for (std::uint32_t w = 0; w < 1 + s % 4; ++w) {
      for (const char* statistic : {"nominal", "cvar0.30"}) {
        ResidualRecord r;
        r.fingerprint = fingerprint;
        r.statistic = statistic;
        r.vehicle = "vehicle-" + std::to_string(s % 3);
        r.session = names[s];
        r.window = w * 7 + (s == 0 ? 4'000'000'000u : 0);  // a window beyond int32
        r.plan_time_margin = u(rng);
        r.realized_certified_margin = u(rng) * 1e-300;  // tiny, all digits significant
        r.realized_distance = s == 1 ? -0.0 : std::nextafter(u(rng), 10.0);
        r.plan_time = 100.0 * static_cast<double>(s) + w;
        r.site = s % 2 ? "site-a" : "site-b";
        r.city = s % 3 ? "Berlin" : "Zürich";
        out.push_back(std::move(r));
      }
    }
  }
  return out;
}

void expect_same(const WindowSet& a, const WindowSet& b, const std::string& what) {
  ASSERT_EQ(a.sessions, b.sessions) << what;
  ASSERT_EQ(a.windows.size(), b.windows.size()) << what;
  for (std::size_t i = 0; i < a.windows.size(); ++i) {
    const StoredWindow& x = a.windows[i];
    const StoredWindow& y = b.windows[i];
    EXPECT_EQ(std::tie(x.unit, x.window), std::tie(y.unit, y.window)) << what << " " << i;
    // Bit for bit: -0.0 and denormals included.
    EXPECT_EQ(std::signbit(x.plan_time_margin), std::signbit(y.plan_time_margin));
    EXPECT_EQ(std::signbit(x.realized_distance), std::signbit(y.realized_distance));
    EXPECT_EQ(x.plan_time_margin, y.plan_time_margin) << what << " " << i;
    EXPECT_EQ(x.realized_certified_margin, y.realized_certified_margin) << what << " " << i;
    EXPECT_EQ(x.realized_distance, y.realized_distance) << what << " " << i;
  }
}

VersionInfo version_of(const std::string& fingerprint, const std::string& statistic,
                       std::vector<std::string> sessions) {
  VersionInfo v;
  v.fingerprint = fingerprint;
  v.statistic = statistic;
  v.n = sessions.size();
  v.windows = 3 * sessions.size();
  v.quantiles = {{0.1, 17, 0.123456789012345678},
                 {0.05, std::nullopt, std::numeric_limits<double>::infinity()},
                 {0.2, 3, -1e-310}};
  v.created_at_unix_ms = 1'700'000'000'123;
  v.note = "note ü \"quoted\" ' ; DROP TABLE versions; --";
  v.selection = "all";
  std::sort(sessions.begin(), sessions.end());
  v.sessions = std::move(sessions);
  return v;
}

void expect_same(const VersionInfo& a, const VersionInfo& b) {
  EXPECT_EQ(std::tie(a.fingerprint, a.version, a.statistic, a.n, a.windows, a.created_at_unix_ms,
                     a.note, a.selection),
            std::tie(b.fingerprint, b.version, b.statistic, b.n, b.windows, b.created_at_unix_ms,
                     b.note, b.selection));
  ASSERT_EQ(a.quantiles.size(), b.quantiles.size());
  for (std::size_t i = 0; i < a.quantiles.size(); ++i) {
    EXPECT_EQ(a.quantiles[i].eta, b.quantiles[i].eta);
    EXPECT_EQ(a.quantiles[i].k, b.quantiles[i].k);
    EXPECT_EQ(a.quantiles[i].q_hat, b.quantiles[i].q_hat);
    EXPECT_EQ(std::signbit(a.quantiles[i].q_hat), std::signbit(b.quantiles[i].q_hat));
  }
}

TEST(PostgresStore, AppendsAndListsExactlyAsTheSqliteStore) {
  CLEARCERT_REQUIRE_POSTGRES();
  TempDir dir;
  auto sqlite = open_sqlite_store(dir.path() / "reference.sqlite");
  auto pg = open_postgres_store(test_uri());
  const std::string fp = fresh("smoke");
  std::vector<ResidualRecord> records = records_for(fp, 7);
  // Two batches that overlap, one holding a key twice with other values: first write wins.
  std::vector<ResidualRecord> first(records.begin(), records.begin() + 30);
  std::vector<ResidualRecord> second(records.begin() + 20, records.end());
  ResidualRecord twice = records.back();
  twice.plan_time_margin = 99;
  second.push_back(twice);
  for (const auto* batch : {&first, &second, &second}) {
    const SubmitResult a = sqlite->append_residuals(*batch);
    const SubmitResult b = pg->append_residuals(*batch);
    EXPECT_EQ(std::tie(a.stored, a.duplicates), std::tie(b.stored, b.duplicates));
  }
  const SubmitResult again = pg->append_residuals(second);
  EXPECT_EQ(again.stored, 0u);
  EXPECT_EQ(again.duplicates, second.size());
  EXPECT_EQ(pg->append_residuals({}).stored, 0u);

  const std::vector<std::pair<std::string, SessionSelection>> selections = {
      {"all", AllSessions{}},
      {"list", SessionList{{"z", "a.1", "missing", "Z", "a.1", "10"}}},
      {"site", TagSelection{"site", "site-a"}},
      {"city", TagSelection{"city", "Zürich"}},
      {"no tag", TagSelection{"city", "Paris"}},
      {"range", TimeRange{100, 450}},
      {"empty range", TimeRange{5000, 6000}}};
  for (const char* statistic : {"nominal", "cvar0.30", "absent"}) {
    for (const auto& [what, selection] : selections) {
      expect_same(pg->list_windows(fp, statistic, selection),
                  sqlite->list_windows(fp, statistic, selection),
                  std::string(statistic) + " " + what);
    }
  }
  const WindowSet all = pg->list_windows(fp, "nominal", AllSessions{});
  EXPECT_EQ(all.sessions.front(), "10");  // byte order: digits < upper case < lower case
  EXPECT_EQ(all.sessions.back(), "z");
  EXPECT_TRUE(pg->list_windows(fresh("none"), "nominal", AllSessions{}).sessions.empty());
}

// More windows than one cursor fetch holds, a session split across fetches.
TEST(PostgresStore, ListsMoreWindowsThanOneFetch) {
  CLEARCERT_REQUIRE_POSTGRES();
  TempDir dir;
  auto sqlite = open_sqlite_store(dir.path() / "reference.sqlite");
  auto pg = open_postgres_store(test_uri());
  const std::string fp = fresh("large");
  std::vector<ResidualRecord> records =
      testing::make_records(fp, "nominal", 450, 100, 5, "DR_USA_Intersection/x.csv#");
  for (std::size_t at = 0; at < records.size(); at += 10'000) {
    const std::span<const ResidualRecord> batch(records.data() + at,
                                                std::min<std::size_t>(10'000, records.size() - at));
    EXPECT_EQ(pg->append_residuals(batch).stored, batch.size());
    sqlite->append_residuals(batch);
  }
  expect_same(pg->list_windows(fp, "nominal", AllSessions{}),
              sqlite->list_windows(fp, "nominal", AllSessions{}), "all");
  EXPECT_EQ(pg->list_windows(fp, "nominal", AllSessions{}).windows.size(), 45'000u);
}

TEST(PostgresStore, ABatchThatFailsStoresNothing) {
  CLEARCERT_REQUIRE_POSTGRES();
  auto pg = open_postgres_store(test_uri());
  const std::string fp = fresh("atomic");
  std::vector<ResidualRecord> records = records_for(fp, 3);
  records.back().vehicle = "\xff\xfe not UTF-8";  // the server rejects the batch
  EXPECT_THROW(pg->append_residuals(records), StoreError);
  EXPECT_TRUE(pg->list_windows(fp, "nominal", AllSessions{}).windows.empty());
  EXPECT_TRUE(pg->list_windows(fp, "cvar0.30", AllSessions{}).windows.empty());
  records.pop_back();
  EXPECT_EQ(pg->append_residuals(records).stored, records.size());  // the store still works
}

TEST(PostgresStore, VersionsAliasesAndHistoryMatchTheSqliteStore) {
  CLEARCERT_REQUIRE_POSTGRES();
  TempDir dir;
  auto sqlite = open_sqlite_store(dir.path() / "reference.sqlite");
  auto pg = open_postgres_store(test_uri());
  const std::string fp = fresh("versions");
  EXPECT_FALSE(pg->latest_version(fp, std::nullopt));
  EXPECT_FALSE(pg->get_version(fp, 1));
  EXPECT_THROW(pg->version_sessions(fp, 1), NotFound);
  EXPECT_THROW(pg->set_alias(fp, "production", 1), NotFound);

  const std::vector<VersionInfo> versions = {
      version_of(fp, "nominal", {"s2", "s10", "s1"}), version_of(fp, "cvar0.30", {}),
      version_of(fp, "nominal", {"DR_USA/a.csv.gz#1", "DR_USA/a.csv.gz#12", "DR_USA/b#3"})};
  for (std::size_t i = 0; i < versions.size(); ++i) {
    EXPECT_EQ(pg->create_version(versions[i]), i + 1);
    EXPECT_EQ(sqlite->create_version(versions[i]), i + 1);
  }
  for (std::uint64_t n = 1; n <= versions.size(); ++n) {
    const auto a = pg->get_version(fp, n);
    const auto b = sqlite->get_version(fp, n);
    ASSERT_TRUE(a && b);
    expect_same(*a, *b);
    EXPECT_TRUE(std::isinf(a->quantiles[2].q_hat));  // sorted by eta descending: 0.2, 0.1, 0.05
    EXPECT_EQ(pg->version_sessions(fp, n), sqlite->version_sessions(fp, n));
    EXPECT_EQ(pg->version_sessions(fp, n), versions[n - 1].sessions);
  }
  EXPECT_FALSE(pg->get_version(fp, 4));
  for (const std::optional<std::string>& statistic :
       {std::optional<std::string>(), std::optional<std::string>("nominal"),
        std::optional<std::string>("cvar0.30"), std::optional<std::string>("absent")}) {
    const auto a = pg->latest_version(fp, statistic);
    const auto b = sqlite->latest_version(fp, statistic);
    ASSERT_EQ(a.has_value(), b.has_value());
    if (a) expect_same(*a, *b);
  }
  const auto listed = pg->list_versions(fp);
  const auto reference = sqlite->list_versions(fp);
  ASSERT_EQ(listed.size(), reference.size());
  for (std::size_t i = 0; i < listed.size(); ++i) expect_same(listed[i], reference[i]);

  for (auto* store : {pg.get(), sqlite.get()}) {
    EXPECT_EQ(store->set_alias(fp, "production", 1), std::nullopt);
    EXPECT_EQ(store->set_alias(fp, "production", 3), 1u);
    EXPECT_EQ(store->set_alias(fp, "Canary", 2), std::nullopt);
    EXPECT_EQ(store->set_alias(fp, "production", 2), 3u);
    EXPECT_THROW(store->set_alias(fp, "production", 9), NotFound);
    EXPECT_EQ(store->get_alias(fp, "production"), 2u);
    EXPECT_EQ(store->get_alias(fp, "absent"), std::nullopt);
  }
  EXPECT_EQ(pg->list_aliases(fp), sqlite->list_aliases(fp));
  EXPECT_EQ(pg->list_aliases(fp).front().first, "Canary");

  Sql sql(test_uri());
  EXPECT_EQ(sql.text("SELECT string_agg(coalesce(previous_version::text, '-') || '>' || version, "
                     "' ' ORDER BY id) FROM alias_history WHERE fingerprint = $1 AND alias = $2",
                     {fp, "production"}),
            "->1 1>3 3>2");
  // Versions are immutable in the database too.
  EXPECT_EQ(sql.text("SELECT count(*) FROM versions WHERE fingerprint = $1", {fp}), "3");
  PGconn* raw = PQconnectdb(test_uri().c_str());
  PGresult* r =
      PQexecParams(raw, "UPDATE versions SET note = 'x' WHERE fingerprint = $1", 1, nullptr,
                   std::vector<const char*>{fp.c_str()}.data(), nullptr, nullptr, 0);
  EXPECT_EQ(PQresultStatus(r), PGRES_FATAL_ERROR);
  EXPECT_NE(std::string(PQresultErrorMessage(r)).find("immutable"), std::string::npos);
  PQclear(r);
  PQfinish(raw);
}

// Four threads on two stores (as two servers) freeze one fingerprint five times each.
TEST(PostgresStore, ConcurrentFreezesGetConsecutiveNumbers) {
  CLEARCERT_REQUIRE_POSTGRES();
  PostgresOptions options;
  options.connections = 2;
  auto a = open_postgres_store(test_uri(), options);
  auto b = open_postgres_store(test_uri(), options);
  const std::string fp = fresh("freeze");
  std::vector<std::vector<std::uint64_t>> numbers(4);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      ResidualStore& store = t % 2 ? *a : *b;
      for (int i = 0; i < 5; ++i) {
        numbers[t].push_back(store.create_version(
            version_of(fp, "nominal", {std::string("t").append(std::to_string(t))})));
      }
    });
  }
  for (std::thread& t : threads) t.join();
  std::vector<std::uint64_t> all;
  for (const auto& n : numbers) {
    EXPECT_TRUE(std::is_sorted(n.begin(), n.end()));
    all.insert(all.end(), n.begin(), n.end());
  }
  std::sort(all.begin(), all.end());
  std::vector<std::uint64_t> expected(20);
  for (std::size_t i = 0; i < expected.size(); ++i) expected[i] = i + 1;
  EXPECT_EQ(all, expected);
  const auto listed = a->list_versions(fp);
  ASSERT_EQ(listed.size(), 20u);
  for (std::size_t i = 0; i < listed.size(); ++i) EXPECT_EQ(listed[i].version, i + 1);
  EXPECT_EQ(b->latest_version(fp, std::nullopt)->version, 20u);
}

// Concurrent appends of overlapping batches: every key stored once, counted once.
TEST(PostgresStore, ConcurrentOverlappingAppendsCountEachKeyOnce) {
  CLEARCERT_REQUIRE_POSTGRES();
  auto pg = open_postgres_store(test_uri());
  const std::string fp = fresh("overlap");
  std::vector<ResidualRecord> records = records_for(fp, 11);
  std::vector<std::uint64_t> stored(4);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      std::vector<ResidualRecord> batch = records;
      std::shuffle(batch.begin(), batch.end(), std::mt19937_64(t));
      for (int i = 0; i < 5; ++i) stored[t] += pg->append_residuals(batch).stored;
    });
  }
  for (std::thread& t : threads) t.join();
  std::uint64_t total = 0;
  for (std::uint64_t s : stored) total += s;
  EXPECT_EQ(total, records.size());
}

// Windows from .. from + count - 1 of one session, in both statistics.
std::vector<ResidualRecord> windows_of(const std::string& fingerprint, const std::string& session,
                                       std::uint32_t from, std::uint32_t count) {
  std::vector<ResidualRecord> out;
  for (std::uint32_t w = from; w < from + count; ++w) {
    for (const char* statistic : {"nominal", "cvar0.30"}) {
      ResidualRecord r;
      r.fingerprint = fingerprint;
      r.statistic = statistic;
      r.vehicle = "vehicle-1";
      r.session = session;
      r.window = w;
      r.plan_time_margin = 0.5 + w;
      r.realized_certified_margin = 0.25;
      r.realized_distance = 1.0 + w;
      r.plan_time = 10.0 * w;
      r.site = "site-a";
      r.city = "Berlin";
      out.push_back(std::move(r));
    }
  }
  return out;
}

// Each server keeps a hint of the sessions it found stored (postgres/known_sessions.hpp): a
// session another server made is news to it, and its batch must still add to that session.
TEST(PostgresStore, ServersAddToTheSessionsOfEachOtherExactlyOnce) {
  CLEARCERT_REQUIRE_POSTGRES();
  auto a = open_postgres_store(test_uri());
  auto b = open_postgres_store(test_uri());
  const std::string fp = fresh("hint");
  EXPECT_EQ(a->append_residuals(windows_of(fp, "s", 0, 5)).stored, 10u);
  const SubmitResult through_b = b->append_residuals(windows_of(fp, "s", 3, 7));  // 3 .. 9
  EXPECT_EQ(through_b.stored, 10u);
  EXPECT_EQ(through_b.duplicates, 4u);
  const SubmitResult back_at_a = a->append_residuals(windows_of(fp, "s", 8, 5));  // 8 .. 12
  EXPECT_EQ(back_at_a.stored, 6u);
  EXPECT_EQ(back_at_a.duplicates, 4u);
  for (const char* statistic : {"nominal", "cvar0.30"}) {
    EXPECT_EQ(a->list_windows(fp, statistic, AllSessions{}).windows.size(), 13u);
    const SessionSummaries summaries = b->list_session_summaries(fp, statistic, AllSessions{});
    ASSERT_EQ(summaries.sessions.size(), 1u);
    EXPECT_EQ(summaries.summaries[0].windows, 13u);
  }
}

// A hint that is wrong the other way: the session's rows are gone (a database restored from a
// backup older than the session, say). The batch makes the session again.
TEST(PostgresStore, ASessionGoneFromTheDatabaseIsMadeAgain) {
  CLEARCERT_REQUIRE_POSTGRES();
  auto pg = open_postgres_store(test_uri());
  const std::string fp = fresh("gone");
  EXPECT_EQ(pg->append_residuals(windows_of(fp, "s", 0, 3)).stored, 6u);
  Sql sql(test_uri());
  sql.text(
      "DELETE FROM residual_windows WHERE session_id IN "
      "(SELECT id FROM session_summaries WHERE fingerprint = $1)",
      {fp});
  sql.text("DELETE FROM session_summaries WHERE fingerprint = $1", {fp});
  ASSERT_TRUE(pg->list_windows(fp, "nominal", AllSessions{}).windows.empty());
  const SubmitResult again = pg->append_residuals(windows_of(fp, "s", 0, 4));
  EXPECT_EQ(again.stored, 8u);
  EXPECT_EQ(again.duplicates, 0u);
  EXPECT_EQ(pg->list_windows(fp, "nominal", AllSessions{}).windows.size(), 4u);
  EXPECT_EQ(pg->append_residuals(windows_of(fp, "s", 2, 4)).stored, 4u);  // 4 and 5 are new
}

// Servers starting together on an empty database: each migration applied once.
TEST(PostgresStore, ConcurrentMigrationsApplyEachOnce) {
  CLEARCERT_REQUIRE_POSTGRES();
  const std::string database = "clearcert_migrate_" + std::to_string(std::random_device{}());
  Sql admin(test_uri());
  admin.text("CREATE DATABASE " + database);
  const std::string uri = with_database(test_uri(), database);
  {
    std::vector<std::unique_ptr<ResidualStore>> stores(4);
    std::vector<std::thread> threads;
    std::vector<std::string> errors(stores.size());
    for (std::size_t i = 0; i < stores.size(); ++i) {
      threads.emplace_back([&, i] {
        try {
          stores[i] = open_postgres_store(uri, {"", 1});
        } catch (const std::exception& e) {
          errors[i] = e.what();
        }
      });
    }
    for (std::thread& t : threads) t.join();
    for (const std::string& e : errors) EXPECT_EQ(e, "");
    Sql sql(uri);
    EXPECT_EQ(sql.text("SELECT count(*) FROM schema_migrations"),
              std::to_string(postgres_schema_version()));
    EXPECT_EQ(sql.text("SELECT max(version) FROM schema_migrations"),
              std::to_string(postgres_schema_version()));
  }
  admin.text("DROP DATABASE " + database);
}

// Migration 4 on a database of schema 3 with data in it (taken back from this schema:
// windows by name in day partitions): every row keeps its values, shown by name through the
// view as the table showed them, every read answers as before, and ingest goes on with the
// same first-write-wins (a re-sent window is a duplicate, a new one is stored once).
TEST(PostgresStore, MigrationToIntegerKeysKeepsEveryRowAndRead) {
  CLEARCERT_REQUIRE_POSTGRES();
  const std::string database = "clearcert_upgrade_" + std::to_string(std::random_device{}());
  Sql admin(test_uri());
  admin.text("CREATE DATABASE " + database);
  const std::string uri = with_database(test_uri(), database);
  const std::string fp = fresh("upgrade");
  const std::vector<ResidualRecord> records = records_for(fp, 11);
  // Row text prints doubles exactly (shortest round trip, PostgreSQL >= 12).
  const std::string kRows =
      "SELECT string_agg(r::text, E'\\n' ORDER BY fingerprint, statistic, session, "
      "window_index) FROM residuals r";
  const std::string kSummaries =
      "SELECT string_agg(s::text, E'\\n' ORDER BY fingerprint, statistic, session) FROM "
      "(SELECT fingerprint, statistic, session, windows, unit_score, coverage_slack, "
      "first_plan_time, last_plan_time, first_day, retired FROM session_summaries) s";
  const std::string kTags =
      "SELECT string_agg(format('%s %s %s %s %s', fingerprint, statistic, session, sites, "
      "cities), E'\\n' ORDER BY fingerprint, statistic, session) "
      "FROM session_summaries";
  std::string rows, summaries, tags;
  WindowSet windows;
  SessionSummaries read;
  {
    auto store = open_postgres_store(uri);
    const std::span<const ResidualRecord> all(records);
    ASSERT_EQ(store->append_residuals(all.first(all.size() / 2)).stored, all.size() / 2);
    ASSERT_EQ(store->append_residuals(all).stored, all.size() - all.size() / 2);
    Sql sql(uri);
    rows = sql.text(kRows);
    summaries = sql.text(kSummaries);
    tags = sql.text(kTags);
    windows = store->list_windows(fp, "nominal", AllSessions{});
    read = store->list_session_summaries(fp, "nominal", AllSessions{});
  }
  {
    Sql sql(uri);
    for (const std::string& statement : testing::postgres_schema_3()) sql.text(statement);
    ASSERT_EQ(sql.text("SELECT max(version) FROM schema_migrations"), "3");
    ASSERT_EQ(sql.text("SELECT relkind FROM pg_class WHERE relname = 'residuals'"), "p");
    ASSERT_EQ(sql.text(kRows), rows);
  }
  {
    auto store = open_postgres_store(uri);
    Sql sql(uri);
    EXPECT_EQ(sql.text("SELECT max(version) FROM schema_migrations"),
              std::to_string(postgres_schema_version()));
    EXPECT_EQ(sql.text("SELECT relkind FROM pg_class WHERE relname = 'residuals'"), "v");
    EXPECT_EQ(sql.text(kRows), rows);
    EXPECT_EQ(sql.text(kSummaries), summaries);
    EXPECT_EQ(sql.text(kTags), tags);
    EXPECT_EQ(
        sql.text("SELECT count(*) FROM session_summaries s WHERE last_window <> "
                 "(SELECT max(window_index) FROM residual_windows w WHERE w.session_id = s.id)"),
        "0");
    const WindowSet after = store->list_windows(fp, "nominal", AllSessions{});
    EXPECT_EQ(after.sessions, windows.sessions);
    ASSERT_EQ(after.windows.size(), windows.windows.size());
    for (std::size_t i = 0; i < after.windows.size(); ++i) {
      EXPECT_EQ(after.windows[i].unit, windows.windows[i].unit);
      EXPECT_EQ(after.windows[i].window, windows.windows[i].window);
      EXPECT_EQ(after.windows[i].plan_time_margin, windows.windows[i].plan_time_margin);
      EXPECT_EQ(after.windows[i].realized_distance, windows.windows[i].realized_distance);
    }
    EXPECT_EQ(store->list_session_summaries(fp, "nominal", AllSessions{}).sessions, read.sessions);

    EXPECT_EQ(store->append_residuals(records).duplicates, records.size());
    std::vector<ResidualRecord> more = records;
    for (ResidualRecord& r : more) r.window += 1;  // window 7w + 1: new keys of the same sessions
    EXPECT_EQ(store->append_residuals(more).stored, more.size());
    // Below the highest window stored, a session's new and re-sent windows: only the new count.
    std::vector<ResidualRecord> gaps = records;
    for (ResidualRecord& r : gaps) r.window += 2;
    gaps.insert(gaps.end(), records.begin(), records.end());
    EXPECT_EQ(store->append_residuals(gaps).stored, records.size());
    const SessionSummaries expected =
        summarize_windows(store->list_windows(fp, "cvar0.30", AllSessions{}));
    const SessionSummaries got = store->list_session_summaries(fp, "cvar0.30", AllSessions{});
    EXPECT_EQ(got.sessions, expected.sessions);
    ASSERT_EQ(got.summaries.size(), expected.summaries.size());
    for (std::size_t i = 0; i < got.summaries.size(); ++i) {
      EXPECT_EQ(got.summaries[i].windows, expected.summaries[i].windows);
      EXPECT_EQ(got.summaries[i].unit_score, expected.summaries[i].unit_score);
      EXPECT_EQ(got.summaries[i].coverage_slack, expected.summaries[i].coverage_slack);
    }
  }
  admin.text("DROP DATABASE " + database);
}

TEST(PostgresStore, ErrorsNameTheDatabaseButNeverThePassword) {
  // No server needed: nothing listens on port 1.
  try {
    open_postgres_store("postgresql://someone:s3cr3t-pw@127.0.0.1:1/fleetdb?connect_timeout=2");
    FAIL() << "connected to port 1";
  } catch (const StoreError& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.rfind("postgresql fleetdb: connect: ", 0), 0u) << message;
    EXPECT_EQ(message.find("s3cr3t-pw"), std::string::npos) << message;
  }
  EXPECT_EQ(describe_database("postgresql://someone:s3cr3t-pw@db.example:5432/fleetdb"),
            "postgresql://someone@db.example:5432/fleetdb");
  EXPECT_EQ(describe_database("/var/lib/clearcert/calibration.db"),
            "/var/lib/clearcert/calibration.db");
}

TEST(PostgresStore, ConfigKeepsAUriAndRefusesAPasswordInIt) {
  TempDir dir;
  auto load = [&](const std::string& database, const std::string& extra = "") {
    return testing::load_config_text(dir, database, extra);
  };
  const ServerConfig c =
      load("postgresql://calib@db:5432/fleet", "database_password_file: pgpass\n");
  EXPECT_EQ(c.database.string(), "postgresql://calib@db:5432/fleet");
  EXPECT_EQ(c.database_password_file, dir.path() / "pgpass");
  EXPECT_EQ(load("postgres://db/fleet").database.string(), "postgres://db/fleet");
  EXPECT_EQ(load("calibration.db").database, dir.path() / "calibration.db");
  EXPECT_THROW(load("postgresql://calib:pw@db/fleet"), InvalidArgument);
  EXPECT_THROW(load("calibration.db", "database_password_file: pgpass\n"), InvalidArgument);
}

// PostgreSQL itself stops as in a crash (pg_ctl stop -m immediate) while four writers ingest;
// after the restart every acknowledged batch is there exactly once and every other batch is
// there whole or not at all (a batch is one transaction).
TEST(PostgresStore, AnImmediateShutdownDuringIngestLosesNoAcknowledgedRowAndHalvesNoBatch) {
  if (const auto why = testing::PostgresServer::unavailable()) GTEST_SKIP() << *why;
  testing::PostgresServer server;  // its own: this test stops it
  const std::string uri = server.create_database("crash");
  constexpr int kWriters = 4, kBatch = 50;
  struct Sent {
    std::vector<ResidualRecord> batch;
    bool acknowledged = false;
  };
  std::vector<std::vector<Sent>> sent(kWriters);
  std::atomic<bool> stop{false};
  std::atomic<int> acknowledged{0};
  {
    const auto store = open_postgres_store(uri);
    std::vector<std::thread> writers;
    for (int w = 0; w < kWriters; ++w) {
      writers.emplace_back([&, w] {
        for (int b = 0; !stop; ++b) {
          std::string prefix = "w";
          prefix.append(std::to_string(w)).append("b").append(std::to_string(b)).append("s");
          Sent s;
          s.batch =
              testing::make_records("crashfp", "nominal", 5, kBatch / 5, 1000 * w + b, prefix);
          try {
            const SubmitResult r = store->append_residuals(s.batch);
            s.acknowledged = r.stored == s.batch.size();
            ++acknowledged;
          } catch (const StoreError&) {
            // The server is gone: not acknowledged; whether it committed is what we check.
          }
          const bool acked = s.acknowledged;
          sent[w].push_back(std::move(s));
          if (!acked && stop) break;
        }
      });
    }
    while (acknowledged < 40) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    server.stop_immediate();
    stop = true;
    for (auto& t : writers) t.join();
  }
  server.start();
  const auto store = open_postgres_store(uri);
  const WindowSet all = store->list_windows("crashfp", "nominal", AllSessions{});
  std::set<std::pair<std::string, std::uint32_t>> stored;
  for (const StoredWindow& w : all.windows) {
    EXPECT_TRUE(stored.insert({all.sessions[w.unit], w.window}).second) << "a key twice";
  }
  std::size_t acked = 0, whole = 0, absent = 0;
  for (const auto& writer : sent) {
    for (const Sent& s : writer) {
      std::size_t present = 0;
      for (const ResidualRecord& r : s.batch) present += stored.count({r.session, r.window});
      if (s.acknowledged) {
        ++acked;
        EXPECT_EQ(present, s.batch.size()) << "an acknowledged batch lost rows";
      } else {
        EXPECT_TRUE(present == 0 || present == s.batch.size()) << "half a batch: " << present;
        (present ? whole : absent) += 1;
      }
    }
  }
  EXPECT_GE(acked, 40u);
  EXPECT_GE(whole + absent, 1u) << "the shutdown interrupted no batch: nothing was tested";
  // Every stored row belongs to a batch that was sent.
  std::size_t sent_rows = 0;
  for (const auto& writer : sent) {
    for (const Sent& s : writer) {
      for (const ResidualRecord& r : s.batch) sent_rows += stored.count({r.session, r.window});
    }
  }
  EXPECT_EQ(sent_rows, stored.size());
}

}  // namespace
}  // namespace clearcert::calibration
