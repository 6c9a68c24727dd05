// The SQLite store on its own, on real database files: reading back in session-name order
// whatever the arrival order, every kind of selection, the migration of a database that the
// previous release wrote, its opening beside a live writer, its WAL checkpoints, and the
// writer's savepoints kept in memory.
#include "clearcert/calibration/sqlite_store.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/inotify.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <map>
#include <random>
#include <thread>
#include <tuple>

#include "support.hpp"

namespace clearcert::calibration {
namespace {

using testing::sql_int;
using testing::sql_text;
using testing::TempDir;

// What list_windows must return, computed from the records by brute force.
WindowSet expected_windows(
    const std::vector<ResidualRecord>& records, const std::string& fingerprint,
    const std::string& statistic,
    const std::function<bool(const std::vector<const ResidualRecord*>&)>& keep_session) {
  std::map<std::string, std::map<std::uint32_t, const ResidualRecord*>> by_session;
  for (const ResidualRecord& r : records) {
    if (r.fingerprint != fingerprint || r.statistic != statistic) continue;
    by_session[r.session].emplace(r.window, &r);  // the first write of a key wins
  }
  WindowSet out;
  for (const auto& [session, windows] : by_session) {
    std::vector<const ResidualRecord*> rows;
    for (const auto& [window, r] : windows) rows.push_back(r);
    if (!keep_session(rows)) continue;
    out.sessions.push_back(session);
    for (const ResidualRecord* r : rows) {
      out.windows.push_back({out.sessions.size() - 1, r->window, r->plan_time_margin,
                             r->realized_certified_margin, r->realized_distance});
    }
  }
  return out;
}

void expect_equal(const WindowSet& actual, const WindowSet& expected) {
  ASSERT_EQ(actual.sessions, expected.sessions);
  ASSERT_EQ(actual.windows.size(), expected.windows.size());
  for (std::size_t i = 0; i < expected.windows.size(); ++i) {
    const StoredWindow& a = actual.windows[i];
    const StoredWindow& e = expected.windows[i];
    EXPECT_EQ(std::tie(a.unit, a.window, a.plan_time_margin, a.realized_certified_margin,
                       a.realized_distance),
              std::tie(e.unit, e.window, e.plan_time_margin, e.realized_certified_margin,
                       e.realized_distance))
        << "window " << i;
  }
}

// Sessions arrive in a shuffled order, in several batches, with one session's windows split
// across batches and interleaved with other sessions': the stored ids follow arrival, the
// reads must follow names.
TEST(SqliteStore, ReadsInSessionNameOrderWhateverTheArrivalOrder) {
  TempDir dir;
  auto store = open_sqlite_store(dir.path() / "store.sqlite");
  std::vector<ResidualRecord> records;
  std::mt19937_64 rng(7);
  for (int s = 0; s < 60; ++s) {
    for (std::uint32_t w = 0; w < 1 + static_cast<std::uint32_t>(s % 4); ++w) {
      for (const char* statistic : {"nominal", "cvar0.30"}) {
        ResidualRecord r;
        r.fingerprint = "ffffffffffffffff";
        r.statistic = statistic;
        r.vehicle = "vehicle-" + std::to_string(s % 5);
        r.session =
            (s % 3 == 0 ? "DR_CHN_Roundabout_LN/t.csv#" : "DR_USA_Intersection_EP0/t.csv#") +
            std::to_string(s);
        r.window = w;
        r.plan_time_margin = std::uniform_real_distribution<double>(0, 3)(rng);
        r.realized_certified_margin = std::uniform_real_distribution<double>(-1, 3)(rng);
        r.realized_distance = r.realized_certified_margin + 0.1;
        r.plan_time = 100.0 * s + w;
        r.site = s % 3 == 0 ? "DR_CHN_Roundabout_LN" : "DR_USA_Intersection_EP0";
        r.city = s % 2 == 0 ? "even" : "odd";
        records.push_back(r);
      }
    }
  }
  std::shuffle(records.begin(), records.end(), rng);
  for (std::size_t i = 0; i < records.size(); i += 37) {
    const std::size_t n = std::min<std::size_t>(37, records.size() - i);
    const SubmitResult result = store->append_residuals(std::span(records).subspan(i, n));
    EXPECT_EQ(result.stored, n);
  }
  EXPECT_EQ(store->append_residuals(records).duplicates, records.size());

  const auto all = [](const auto&) { return true; };
  expect_equal(store->list_windows("ffffffffffffffff", "cvar0.30", AllSessions{}),
               expected_windows(records, "ffffffffffffffff", "cvar0.30", all));
  expect_equal(store->list_windows("ffffffffffffffff", "nominal", AllSessions{}),
               expected_windows(records, "ffffffffffffffff", "nominal", all));

  expect_equal(store->list_windows("ffffffffffffffff", "nominal",
                                   TagSelection{"site", "DR_CHN_Roundabout_LN"}),
               expected_windows(records, "ffffffffffffffff", "nominal", [](const auto& rows) {
                 return rows.front()->site == "DR_CHN_Roundabout_LN";
               }));
  expect_equal(store->list_windows("ffffffffffffffff", "nominal", TagSelection{"city", "odd"}),
               expected_windows(records, "ffffffffffffffff", "nominal",
                                [](const auto& rows) { return rows.front()->city == "odd"; }));

  // [1000, 3002): sessions 10..29 lie inside; session 30 starts at 3000 but ends at 3002.
  expect_equal(store->list_windows("ffffffffffffffff", "nominal", TimeRange{1000, 3002}),
               expected_windows(records, "ffffffffffffffff", "nominal", [](const auto& rows) {
                 return rows.front()->plan_time >= 1000 && rows.back()->plan_time < 3002;
               }));

  const std::vector<std::string> listed = {"DR_USA_Intersection_EP0/t.csv#7",
                                           "DR_CHN_Roundabout_LN/t.csv#3", "no such session",
                                           "DR_CHN_Roundabout_LN/t.csv#3"};
  expect_equal(store->list_windows("ffffffffffffffff", "nominal", SessionList{listed}),
               expected_windows(records, "ffffffffffffffff", "nominal", [&](const auto& rows) {
                 return std::find(listed.begin(), listed.end(), rows.front()->session) !=
                        listed.end();
               }));

  EXPECT_TRUE(store->list_windows("0000000000000000", "nominal", AllSessions{}).sessions.empty());
}

// One row of the residual table of a database, for comparing before and after a migration.
using Row = std::tuple<std::string, std::string, std::string, std::int64_t, std::string, double,
                       double, double, double, std::string, std::string, std::int64_t>;

std::vector<Row> residual_rows(const std::filesystem::path& db) {
  sqlite3* handle = nullptr;
  EXPECT_EQ(sqlite3_open(db.c_str(), &handle), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(handle,
                               "SELECT fingerprint, statistic, session, window_index, vehicle, "
                               "plan_time_margin, realized_certified_margin, realized_distance, "
                               "plan_time, site, city, received_at_unix_ms FROM residuals ORDER BY "
                               "fingerprint, statistic, session, window_index",
                               -1, &s, nullptr),
            SQLITE_OK);
  std::vector<Row> rows;
  const auto text = [&](int i) {
    return std::string(reinterpret_cast<const char*>(sqlite3_column_text(s, i)));
  };
  while (sqlite3_step(s) == SQLITE_ROW) {
    rows.emplace_back(text(0), text(1), text(2), sqlite3_column_int64(s, 3), text(4),
                      sqlite3_column_double(s, 5), sqlite3_column_double(s, 6),
                      sqlite3_column_double(s, 7), sqlite3_column_double(s, 8), text(9), text(10),
                      sqlite3_column_int64(s, 11));
  }
  sqlite3_finalize(s);
  sqlite3_close(handle);
  return rows;
}

TEST(SqliteStore, MigratesADatabaseOfThePreviousRelease) {
  TempDir dir;
  const auto db = dir.path() / "v1.sqlite";
  testing::write_previous_release_store(db);
  ASSERT_EQ(sql_int(db, "SELECT MAX(version) FROM schema_migrations"), 1);
  const std::vector<Row> before = residual_rows(db);
  ASSERT_EQ(before.size(), 144u);

  auto store = open_sqlite_store(db);
  EXPECT_EQ(sql_int(db, "SELECT MAX(version) FROM schema_migrations"), sqlite_schema_version());
  EXPECT_EQ(sql_int(db, "PRAGMA user_version"), sqlite_schema_version());
  EXPECT_EQ(residual_rows(db), before);  // through the view, every column as it was
  EXPECT_EQ(sql_text(db, "PRAGMA integrity_check"), "ok");

  // The version, its session set and the alias survive; so does idempotency.
  const auto version = store->get_version("aaaaaaaaaaaaaaaa", 1);
  ASSERT_TRUE(version.has_value());
  EXPECT_EQ(version->n, 12u);
  EXPECT_EQ(store->version_sessions("aaaaaaaaaaaaaaaa", 1).size(), 12u);
  EXPECT_EQ(store->get_alias("aaaaaaaaaaaaaaaa", "production"), std::optional<std::uint64_t>(1));
  const WindowSet windows = store->list_windows("aaaaaaaaaaaaaaaa", "nominal", AllSessions{});
  EXPECT_EQ(windows.sessions, store->version_sessions("aaaaaaaaaaaaaaaa", 1));
  EXPECT_EQ(windows.windows.size(), 36u);

  ResidualRecord again;
  again.fingerprint = "bbbbbbbbbbbbbbbb";
  again.statistic = "cvar0.30";
  again.vehicle = "vehicle-1";
  again.session = "DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#1";
  again.window = 2;
  again.plan_time_margin = 99;  // differs: the first write wins
  ResidualRecord fresh = again;
  fresh.window = 3;
  const SubmitResult result = store->append_residuals(std::vector{again, fresh});
  EXPECT_EQ(result.duplicates, 1u);
  EXPECT_EQ(result.stored, 1u);
  EXPECT_EQ(sql_int(db, "SELECT count(*) FROM residuals"), 145);

  // Opening again applies nothing twice.
  store.reset();
  store = open_sqlite_store(db);
  EXPECT_EQ(sql_int(db, "SELECT count(*) FROM schema_migrations"), sqlite_schema_version());
  EXPECT_EQ(sql_int(db, "SELECT count(*) FROM residuals"), 145);
}

// A store at this build's schema opens with no write lock: another writer may hold it nearly
// all the time (a live server under ingest, beside `--migrate-from` of the same file). The
// previous release's database needs it, and waits for it.
TEST(SqliteStore, AStoreAtThisSchemaOpensWhileAnotherConnectionHoldsTheWriteLock) {
  TempDir dir;
  const auto db = dir.path() / "live.db";
  open_sqlite_store(db)->append_residuals(
      testing::make_records("aaaaaaaaaaaaaaaa", "nominal", 2, 5, 1));
  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &other), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(other, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);
  SqliteOptions options;
  options.busy_timeout = std::chrono::milliseconds(200);
  {
    auto store = open_sqlite_store(db, options);
    EXPECT_EQ(store->list_windows("aaaaaaaaaaaaaaaa", "nominal", AllSessions{}).windows.size(),
              10u);
  }
  // The control: a database that needs a migration cannot open until the lock is free.
  const auto old = dir.path() / "v1.sqlite";
  testing::write_previous_release_store(old);
  sqlite3* holder = nullptr;
  ASSERT_EQ(sqlite3_open(old.c_str(), &holder), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(holder, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);
  EXPECT_THROW(open_sqlite_store(old, options), StoreError);
  sqlite3_exec(holder, "ROLLBACK", nullptr, nullptr, nullptr);
  sqlite3_close(holder);
  EXPECT_NO_THROW(open_sqlite_store(old, options));
  sqlite3_exec(other, "ROLLBACK", nullptr, nullptr, nullptr);
  sqlite3_close(other);
}

// Migration 6: the tags of a schema-5 database (session_tags rows) become the summary rows'
// tag lists, the selections by tag keep the same sessions, and ingest merges new tags in.
TEST(SqliteStore, MigrationSixPutsTheTagsOnTheSummaryRows) {
  TempDir dir;
  const auto db = dir.path() / "tags.sqlite";
  const std::string odd = "a,\"b\"\\{c}";  // printable ASCII that needs no escape here
  auto window = [](std::string session, std::uint32_t w, std::string site, std::string city) {
    ResidualRecord r;
    r.fingerprint = "aaaaaaaaaaaaaaaa";
    r.statistic = "nominal";
    r.vehicle = "vehicle-1";
    r.session = std::move(session);
    r.window = w;
    r.plan_time_margin = 1.0 + w;
    r.site = std::move(site);
    r.city = std::move(city);
    return r;
  };
  auto list = [&](const std::string& session, const std::string& column) {
    return sql_text(db, "SELECT a." + column +
                            " FROM session_summaries a JOIN sessions s ON s.id = a.session_id "
                            "WHERE s.session = '" +
                            session + "'");
  };
  const std::vector<TagSelection> tags = {{"site", odd},       {"site", ""},         {"site", "x"},
                                          {"site", "a"},       {"city", "Berkeley"}, {"city", ""},
                                          {"city", "Pasadena"}};
  auto selected = [&](ResidualStore& store) {
    std::vector<std::vector<std::string>> out;
    for (const TagSelection& t : tags) {
      out.push_back(store.list_session_summaries("aaaaaaaaaaaaaaaa", "nominal", t).sessions);
    }
    return out;
  };
  std::vector<std::vector<std::string>> before;
  {
    auto store = open_sqlite_store(db);
    ASSERT_EQ(store
                  ->append_residuals(
                      std::vector{window("A", 0, odd, "Berkeley"), window("A", 1, "", "Berkeley"),
                                  window("B", 0, "x", "Pasadena"), window("C", 0, "", "")})
                  .stored,
              4u);
    // A later batch brings B a city it lacked, and re-sends A's window 0 with another site:
    // a duplicate, whose tag is not the session's.
    ASSERT_EQ(store
                  ->append_residuals(
                      std::vector{window("B", 1, "x", "Berkeley"), window("A", 0, "a", "Berkeley")})
                  .stored,
              1u);
    EXPECT_EQ(list("A", "sites"), "\n" + odd + "\n");  // sorted: "" < "a,..."
    EXPECT_EQ(list("A", "cities"), "Berkeley\n");
    EXPECT_EQ(list("B", "cities"), "Berkeley\nPasadena\n");
    EXPECT_EQ(list("C", "sites"), "\n");
    before = selected(*store);
    EXPECT_EQ(before[0], std::vector<std::string>{"A"});
    EXPECT_EQ(before[1], (std::vector<std::string>{"A", "C"}));
    EXPECT_EQ(before[3], std::vector<std::string>{});
    EXPECT_EQ(before[4], (std::vector<std::string>{"A", "B"}));
  }
  sqlite3* handle = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &handle), SQLITE_OK);
  for (const std::string& sql : testing::sqlite_schema_5()) {
    ASSERT_EQ(sqlite3_exec(handle, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK)
        << sql << ": " << sqlite3_errmsg(handle);
  }
  sqlite3_close(handle);
  ASSERT_EQ(sql_int(db, "SELECT count(*) FROM session_tags"), 8);  // A 3, B 3, C 2
  {
    auto store = open_sqlite_store(db);
    EXPECT_EQ(sql_int(db, "PRAGMA user_version"), 6);
    EXPECT_EQ(sql_int(db, "SELECT count(*) FROM sqlite_master WHERE name = 'session_tags'"), 0);
    EXPECT_EQ(list("A", "sites"), "\n" + odd + "\n");
    EXPECT_EQ(list("B", "cities"), "Berkeley\nPasadena\n");
    EXPECT_EQ(list("C", "cities"), "\n");
    EXPECT_EQ(selected(*store), before);
    ASSERT_EQ(store->append_residuals(std::vector{window("C", 1, "a", "")}).stored, 1u);
    EXPECT_EQ(list("C", "sites"), "\na\n");
    EXPECT_EQ(
        store->list_session_summaries("aaaaaaaaaaaaaaaa", "nominal", TagSelection{"site", "a"})
            .sessions,
        std::vector<std::string>{"C"});
  }
}

// The tag lists end each value with a line feed, so the store refuses a tag that holds one (the
// service's validation refuses it before: tags are printable ASCII), and the batch leaves no
// trace.
TEST(SqliteStore, ATagWithALineFeedIsRefusedAndNothingIsStored) {
  TempDir dir;
  const auto db = dir.path() / "lf.sqlite";
  auto store = open_sqlite_store(db);
  ResidualRecord good;
  good.fingerprint = "aaaaaaaaaaaaaaaa";
  good.statistic = "nominal";
  good.vehicle = "vehicle-1";
  good.session = "s";
  good.site = "site";
  ResidualRecord bad = good;
  bad.window = 1;
  bad.city = "Berkeley\nPasadena";
  try {
    store->append_residuals(std::vector{good, bad});
    ADD_FAILURE() << "a city with a line feed was stored";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("city must not contain a line feed"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(sql_int(db, "SELECT count(*) FROM residuals"), 0);
  EXPECT_EQ(sql_int(db, "SELECT count(*) FROM sessions"), 0);
  EXPECT_EQ(sql_int(db, "SELECT count(*) FROM session_summaries"), 0);
}

// The database file changes only when a checkpoint copies the WAL into it. With the writer's
// inline checkpoint out of reach, the file grows only if the store's own thread checkpoints.
TEST(SqliteStore, ItsThreadCheckpointsTheWalWhileTheWriterGoesOn) {
  TempDir dir;
  const auto db = dir.path() / "checkpoints.sqlite";
  SqliteOptions options;
  options.checkpoint_after_pages = 8;
  options.checkpoint_inline_pages = 1'000'000;
  auto store = open_sqlite_store(db, options);
  const auto before = std::filesystem::file_size(db);
  std::vector<ResidualRecord> all;
  for (int batch = 0; batch < 20; ++batch) {
    auto records = testing::make_records("cccccccccccccccc", "nominal", 20, 10, batch,
                                         std::to_string(batch) + "-");
    ASSERT_EQ(store->append_residuals(records).stored, records.size());
    all.insert(all.end(), records.begin(), records.end());
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::filesystem::file_size(db) <= before && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_GT(std::filesystem::file_size(db), before) << "no checkpoint copied the WAL";
  expect_equal(
      store->list_windows("cccccccccccccccc", "nominal", AllSessions{}),
      expected_windows(all, "cccccccccccccccc", "nominal", [](const auto&) { return true; }));
}

// Under a steady stream of commits the WAL starts over only after the writer's inline
// checkpoint: the same batches grow a store's WAL without bound when neither checkpoint runs.
TEST(SqliteStore, TheWritersInlineCheckpointKeepsTheWalBounded) {
  TempDir dir;
  auto wal_bytes_after_ingest = [&](const std::string& name, int inline_pages) {
    const auto db = dir.path() / name;
    SqliteOptions options;
    options.checkpoint_after_pages = 1'000'000;  // the thread never runs
    options.checkpoint_inline_pages = inline_pages;
    auto store = open_sqlite_store(db, options);
    for (int batch = 0; batch < 100; ++batch) {
      const auto records = testing::make_records("dddddddddddddddd", "nominal", 20, 10, batch,
                                                 std::to_string(batch) + "-");
      EXPECT_EQ(store->append_residuals(records).stored, records.size());
    }
    const auto wal = std::filesystem::file_size(db.string() + "-wal");
    // Everything acknowledged is there, whichever way the WAL went.
    EXPECT_EQ(store->list_windows("dddddddddddddddd", "nominal", AllSessions{}).windows.size(),
              100u * 20u * 10u);
    return wal;
  };
  const auto bounded = wal_bytes_after_ingest("bounded.sqlite", 32);
  const auto unbounded = wal_bytes_after_ingest("unbounded.sqlite", 1'000'000);
  EXPECT_GT(unbounded, 4 * bounded) << "bounded " << bounded << " B, unbounded " << unbounded;
  EXPECT_LT(bounded, 1u << 20);
}

// SQLite's temporary files go to the directory it is given, and are unlinked as soon as they
// are open: a watch on that directory sees each one made.
class TemporaryFilesWatch {
 public:
  explicit TemporaryFilesWatch(const std::filesystem::path& dir)
      : previous_(sqlite3_temp_directory), fd_(inotify_init1(IN_NONBLOCK | IN_CLOEXEC)) {
    sqlite3_temp_directory = sqlite3_mprintf("%s", dir.c_str());
    if (fd_ < 0 || inotify_add_watch(fd_, dir.c_str(), IN_CREATE) < 0) {
      ADD_FAILURE() << "inotify: " << std::strerror(errno);
    }
  }
  ~TemporaryFilesWatch() {
    sqlite3_free(sqlite3_temp_directory);
    sqlite3_temp_directory = previous_;
    if (fd_ >= 0) close(fd_);
  }
  TemporaryFilesWatch(const TemporaryFilesWatch&) = delete;
  TemporaryFilesWatch& operator=(const TemporaryFilesWatch&) = delete;

  int files_made() {
    int made = 0;
    alignas(inotify_event) char buffer[4096];
    for (ssize_t n; (n = read(fd_, buffer, sizeof buffer)) > 0;) {
      for (char* p = buffer; p < buffer + n;) {
        const auto* event = reinterpret_cast<const inotify_event*>(p);
        made += (event->mask & IN_CREATE) != 0;
        p += sizeof(inotify_event) + event->len;
      }
    }
    return made;
  }

 private:
  char* previous_;
  int fd_;
};

// One savepoint that changes 100 pages stored before it, on a connection with SQLite's defaults
// (as the writer's before temp_store=MEMORY).
void change_stored_pages_in_a_savepoint(const std::filesystem::path& db) {
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr),
            SQLITE_OK);
  const char* script =
      "PRAGMA journal_mode=WAL;"
      "CREATE TABLE pages (x BLOB);"
      "WITH RECURSIVE n(i) AS (SELECT 1 UNION ALL SELECT i + 1 FROM n WHERE i < 100) "
      "INSERT INTO pages SELECT zeroblob(3000) FROM n;"
      "BEGIN; SAVEPOINT batch; UPDATE pages SET x = zeroblob(3001); RELEASE batch; COMMIT;";
  char* error = nullptr;
  EXPECT_EQ(sqlite3_exec(h, script, nullptr, nullptr, &error), SQLITE_OK) << error;
  sqlite3_free(error);
  sqlite3_close(h);
}

// A batch's savepoint changes pages all over the session-name index when its sessions sort
// between the stored ones. Their first images stay in the writer's memory, where SQLite's
// default spills them to a temporary file past 64 KiB (the control, on the same watch).
TEST(SqliteStore, TheWritersSavepointsKeepTheirPagesInMemory) {
  TempDir dir;
  const auto temporary = dir.path() / "tmp";
  std::filesystem::create_directory(temporary);
  TemporaryFilesWatch watch(temporary);  // before any connection: SQLite's rule for the variable
  change_stored_pages_in_a_savepoint(dir.path() / "control.sqlite");
  EXPECT_GE(watch.files_made(), 1) << "the control's savepoint made no temporary file";

  auto store = open_sqlite_store(dir.path() / "savepoints.sqlite");
  watch.files_made();  // from here on: the ingest's
  std::vector<ResidualRecord> all;
  for (int batch = 0; batch < 20; ++batch) {
    auto records = testing::make_records("eeeeeeeeeeeeeeee", "nominal", 300, 3, batch, "");
    const std::string suffix = std::to_string(batch);
    for (ResidualRecord& r : records) r.session.append("-").append(suffix);
    ASSERT_EQ(store->append_residuals(records).stored, records.size());
    all.insert(all.end(), records.begin(), records.end());
  }
  EXPECT_EQ(watch.files_made(), 0);
  expect_equal(
      store->list_windows("eeeeeeeeeeeeeeee", "nominal", AllSessions{}),
      expected_windows(all, "eeeeeeeeeeeeeeee", "nominal", [](const auto&) { return true; }));
  store.reset();  // its connections close before the watch puts the variable back
}

}  // namespace
}  // namespace clearcert::calibration
