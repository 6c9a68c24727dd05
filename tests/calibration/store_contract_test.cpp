// The contract of ResidualStore (store.hpp), one suite run against every back end: SQLite on a
// temporary file and PostgreSQL on a
// real server that this process starts (postgres_server.hpp), a fresh database per test. A back
// end passes when it keeps every promise of the interface; what the SQLite store alone does (its
// migrations, its file) is tested in sqlite_store_test.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cfloat>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "clearcert/calibration/postgres_store.hpp"
#include "clearcert/calibration/sqlite_store.hpp"
#include "clearcert/calibration/store.hpp"
#include "postgres_server.hpp"
#include "support.hpp"

namespace clearcert::calibration {
namespace {

// Opens a store on one database; a second call is a reopen of the same database.
using StoreOpener = std::function<std::unique_ptr<ResidualStore>()>;

// One back end under the contract.
struct StoreFactory {
  std::string name;
  // Why the back end cannot run here (the test skips saying so), or nullopt.
  std::function<std::optional<std::string>()> unavailable;
  // A new, empty database of this back end.
  std::function<StoreOpener()> fresh;
};

StoreFactory sqlite_factory() {
  return {"sqlite", [] { return std::optional<std::string>(); },
          [] {
            auto dir = std::make_shared<testing::TempDir>();  // lives as long as the opener
            return StoreOpener([dir] { return open_sqlite_store(dir->path() / "store.sqlite"); });
          }};
}

// One server for the whole process: initdb and a start cost seconds, a database a few
// milliseconds. Built on first use, so listing the tests starts nothing; stopped at exit.
testing::PostgresServer& shared_postgres_server() {
  static testing::PostgresServer server;
  return server;
}

StoreFactory postgres_factory() {
  return {"postgres", [] { return testing::PostgresServer::unavailable(); },
          [] {
            // Dropped with the last opener, after the fixture has closed its store.
            static std::atomic<int> next{0};
            auto db = std::make_shared<testing::ScratchDatabase>(
                shared_postgres_server(), "contract_" + std::to_string(next++));
            return StoreOpener([db] { return open_postgres_store(db->uri()); });
          }};
}

constexpr const char* kFp = "0123456789abcdef";
constexpr const char* kOtherFp = "fedcba9876543210";

std::uint64_t bits(double d) { return std::bit_cast<std::uint64_t>(d); }

// A record of session `session`, window `window` of kFp/"nominal", its values a function of
// both (so that two keys never look alike) and of `variant` (a re-send with other values).
ResidualRecord rec(const std::string& session, std::uint32_t window, double variant = 0) {
  ResidualRecord r;
  r.fingerprint = kFp;
  r.statistic = "nominal";
  r.vehicle = "vehicle-1";
  r.session = session;
  r.window = window;
  r.plan_time_margin = 1.0 / 3 + window + variant;
  r.realized_certified_margin = -0.1 * (window + 1) - variant;
  r.realized_distance = 0.7 + window * 1e-9 + static_cast<double>(session.size()) + variant;
  r.plan_time = 100.0 + 10.0 * window + variant;
  r.site = "site-a";
  r.city = "city-x";
  return r;
}

// What list_windows must return for `records` sent in this order (the first write of a key
// wins), keeping the sessions for which `keep` holds of their windows in window order.
WindowSet expected_windows(
    const std::vector<ResidualRecord>& records, const std::string& fingerprint,
    const std::string& statistic,
    const std::function<bool(const std::vector<const ResidualRecord*>&)>& keep = [](const auto&) {
      return true;
    }) {
  std::map<std::string, std::map<std::uint32_t, const ResidualRecord*>> by_session;
  for (const ResidualRecord& r : records) {
    if (r.fingerprint == fingerprint && r.statistic == statistic) {
      by_session[r.session].emplace(r.window, &r);
    }
  }
  WindowSet out;
  for (const auto& [session, windows] : by_session) {  // std::string's order: byte order
    std::vector<const ResidualRecord*> rows;
    for (const auto& [window, r] : windows) rows.push_back(r);
    if (!keep(rows)) continue;
    out.sessions.push_back(session);
    for (const ResidualRecord* r : rows) {
      out.windows.push_back({out.sessions.size() - 1, r->window, r->plan_time_margin,
                             r->realized_certified_margin, r->realized_distance});
    }
  }
  return out;
}

// Equal session lists and windows, the doubles bit for bit.
void expect_windows(const WindowSet& actual, const WindowSet& expected) {
  ASSERT_EQ(actual.sessions, expected.sessions);
  ASSERT_EQ(actual.windows.size(), expected.windows.size());
  for (std::size_t i = 0; i < expected.windows.size(); ++i) {
    const StoredWindow& a = actual.windows[i];
    const StoredWindow& e = expected.windows[i];
    EXPECT_EQ(std::make_tuple(a.unit, a.window, bits(a.plan_time_margin),
                              bits(a.realized_certified_margin), bits(a.realized_distance)),
              std::make_tuple(e.unit, e.window, bits(e.plan_time_margin),
                              bits(e.realized_certified_margin), bits(e.realized_distance)))
        << "window " << i << ": (" << a.plan_time_margin << ", " << a.realized_certified_margin
        << ", " << a.realized_distance << ") expected (" << e.plan_time_margin << ", "
        << e.realized_certified_margin << ", " << e.realized_distance << ")";
  }
}

VersionInfo version_of(const std::string& fingerprint, const std::string& statistic,
                       const std::string& note) {
  VersionInfo v;
  v.fingerprint = fingerprint;
  v.version = 999;  // ignored: the store numbers versions
  v.statistic = statistic;
  v.n = 3;
  v.windows = 7;
  // Eta descending, as the service asks and the SQLite store returns them.
  v.quantiles = {{0.2, 2, 0.5},
                 {0.1, 3, 1.0 / 3},
                 {0.01, std::nullopt, std::numeric_limits<double>::infinity()}};
  v.created_at_unix_ms = 1700000000123;
  v.note = note;
  v.selection = "all";
  v.sessions = {"s/a.csv#1", "s/a.csv#10", "s/a.csv#2"};
  return v;
}

// Every field as created, the number the store gave it, without its session set.
void expect_version(const std::optional<VersionInfo>& actual, const VersionInfo& created,
                    std::uint64_t number) {
  ASSERT_TRUE(actual.has_value()) << "version " << number;
  EXPECT_EQ(actual->fingerprint, created.fingerprint);
  EXPECT_EQ(actual->version, number);
  EXPECT_EQ(actual->statistic, created.statistic);
  EXPECT_EQ(actual->n, created.n);
  EXPECT_EQ(actual->windows, created.windows);
  EXPECT_EQ(actual->created_at_unix_ms, created.created_at_unix_ms);
  EXPECT_EQ(actual->note, created.note);
  EXPECT_EQ(actual->selection, created.selection);
  EXPECT_TRUE(actual->sessions.empty());
  ASSERT_EQ(actual->quantiles.size(), created.quantiles.size());
  for (std::size_t i = 0; i < created.quantiles.size(); ++i) {
    const Quantile& a = actual->quantiles[i];
    const Quantile& e = created.quantiles[i];
    EXPECT_EQ(std::make_tuple(bits(a.eta), a.k, bits(a.q_hat)),
              std::make_tuple(bits(e.eta), e.k, bits(e.q_hat)))
        << "quantile " << i << " of version " << number;
  }
}

class StoreContract : public ::testing::TestWithParam<StoreFactory> {
 protected:
  void SetUp() override {
    if (const auto why = GetParam().unavailable()) GTEST_SKIP() << *why;
    open_ = GetParam().fresh();
    store_ = open_();
  }

  // Closes the store and opens the same database again.
  void reopen() {
    store_.reset();
    store_ = open_();
  }

  StoreOpener open_;
  std::unique_ptr<ResidualStore> store_;
};

// ---- append_residuals ----------------------------------------------------------------------

TEST_P(StoreContract, AppendCountsStoredAndDuplicates) {
  std::vector<ResidualRecord> first;
  for (std::uint32_t w = 0; w < 5; ++w) first.push_back(rec("s1", w));
  const SubmitResult a = store_->append_residuals(first);
  EXPECT_EQ(a.stored, 5u);
  EXPECT_EQ(a.duplicates, 0u);

  const SubmitResult again = store_->append_residuals(first);
  EXPECT_EQ(again.stored, 0u);
  EXPECT_EQ(again.duplicates, 5u);

  // Two old keys, three new ones.
  std::vector<ResidualRecord> mixed = {first[1], rec("s1", 5), first[3], rec("s2", 0),
                                       rec("s2", 1)};
  const SubmitResult m = store_->append_residuals(mixed);
  EXPECT_EQ(m.stored, 3u);
  EXPECT_EQ(m.duplicates, 2u);

  std::vector<ResidualRecord> all = first;
  all.insert(all.end(), mixed.begin(), mixed.end());
  expect_windows(store_->list_windows(kFp, "nominal", AllSessions{}),
                 expected_windows(all, kFp, "nominal"));
}

// Tags are any printable ASCII: quotes, backslashes, commas and braces select their sessions
// as any other tag does, in the batch that makes a session and in a later one that adds a tag.
TEST_P(StoreContract, TagsWithQuotesAndBackslashesSelectTheirSessions) {
  std::vector<ResidualRecord> first = {rec("s1", 0), rec("s1", 1), rec("s2", 0)};
  first[0].site = R"(a "quoted", {braced} site)";
  first[1].site = R"(back\slash\)";
  first[2].city = "";
  ASSERT_EQ(store_->append_residuals(first).stored, 3u);
  std::vector<ResidualRecord> later = {rec("s1", 2), rec("s2", 1)};
  later[0].city = R"(NULL)";
  later[1].site = R"(")";
  ASSERT_EQ(store_->append_residuals(later).stored, 2u);

  const auto sessions_tagged = [&](const std::string& key, const std::string& value) {
    return store_->list_session_summaries(kFp, "nominal", TagSelection{key, value}).sessions;
  };
  using Names = std::vector<std::string>;
  EXPECT_EQ(sessions_tagged("site", R"(a "quoted", {braced} site)"), Names{"s1"});
  EXPECT_EQ(sessions_tagged("site", R"(back\slash\)"), Names{"s1"});
  EXPECT_EQ(sessions_tagged("site", R"(")"), Names{"s2"});
  EXPECT_EQ(sessions_tagged("site", first[2].site), (Names{"s1", "s2"}));  // s1's third window
  EXPECT_EQ(sessions_tagged("city", ""), Names{"s2"});
  EXPECT_EQ(sessions_tagged("city", "NULL"), Names{"s1"});
  EXPECT_EQ(sessions_tagged("city", first[0].city), (Names{"s1", "s2"}));
  EXPECT_TRUE(sessions_tagged("site", R"(a "quoted")").empty());
  EXPECT_TRUE(sessions_tagged("site", R"(back\slash)").empty());
}

TEST_P(StoreContract, FirstWriteWinsOnAResentKey) {
  const std::vector<ResidualRecord> original = {rec("s1", 0), rec("s1", 1)};
  ASSERT_EQ(store_->append_residuals(original).stored, 2u);

  // The same keys with every other field changed: acknowledged, and nothing of it is kept —
  // neither the values nor the tags or plan times that selections read.
  std::vector<ResidualRecord> changed = {rec("s1", 0, 50), rec("s1", 1, 50)};
  for (ResidualRecord& r : changed) {
    r.vehicle = "vehicle-2";
    r.site = "site-b";
    r.city = "city-y";
  }
  const SubmitResult result = store_->append_residuals(changed);
  EXPECT_EQ(result.stored, 0u);
  EXPECT_EQ(result.duplicates, 2u);

  expect_windows(store_->list_windows(kFp, "nominal", AllSessions{}),
                 expected_windows(original, kFp, "nominal"));
  EXPECT_TRUE(
      store_->list_windows(kFp, "nominal", TagSelection{"site", "site-b"}).sessions.empty());
  EXPECT_TRUE(
      store_->list_windows(kFp, "nominal", TagSelection{"city", "city-y"}).sessions.empty());
  EXPECT_EQ(store_->list_windows(kFp, "nominal", TimeRange{100, 120}).sessions,
            std::vector<std::string>{"s1"});
}

TEST_P(StoreContract, ADuplicateWithinOneBatchIsAcknowledgedAndTheFirstWins) {
  const std::vector<ResidualRecord> batch = {rec("s1", 0), rec("s1", 1), rec("s1", 0, 7),
                                             rec("s1", 1, 8), rec("s1", 0, 9)};
  const SubmitResult result = store_->append_residuals(batch);
  EXPECT_EQ(result.stored, 2u);
  EXPECT_EQ(result.duplicates, 3u);
  expect_windows(store_->list_windows(kFp, "nominal", AllSessions{}),
                 expected_windows({batch[0], batch[1]}, kFp, "nominal"));
}

// libstdc++ sorts up to 16 elements by insertion, which is stable, so the 5-record batch above
// cannot tell a store that keeps the first record sent of a key from one that puts the batch in
// key order with an unstable sort and keeps whichever comes first then. This batch is 96 records
// out of key order, two sessions interleaved, with every key re-sent twice with other values.
TEST_P(StoreContract, AmongManyInterleavedReSendsInOneBatchTheFirstOfEachKeyWins) {
  std::vector<ResidualRecord> first;  // windows 15..0 of both sessions
  for (std::uint32_t w = 16; w-- > 0;) {
    for (const char* session : {"s2", "s1"}) first.push_back(rec(session, w));
  }
  std::vector<ResidualRecord> batch = first;
  for (int pass = 1; pass <= 2; ++pass) {  // re-sent in window order, other values
    for (std::uint32_t w = 0; w < 16; ++w) {
      for (const char* session : {"s1", "s2"}) batch.push_back(rec(session, w, 100.0 * pass + w));
    }
  }
  ASSERT_EQ(batch.size(), 96u);
  const SubmitResult result = store_->append_residuals(batch);
  EXPECT_EQ(result.stored, 32u);
  EXPECT_EQ(result.duplicates, 64u);
  expect_windows(store_->list_windows(kFp, "nominal", AllSessions{}),
                 expected_windows(first, kFp, "nominal"));
}

// The key is (fingerprint, statistic, session, window): the same session and window under
// another statistic or fingerprint is another record, and no read mixes them.
TEST_P(StoreContract, TheKeyIncludesFingerprintAndStatistic) {
  std::vector<ResidualRecord> records = {rec("s1", 0), rec("s1", 0, 1), rec("s1", 0, 2)};
  records[1].statistic = "cvar0.30";
  records[2].fingerprint = kOtherFp;
  const SubmitResult result = store_->append_residuals(records);
  EXPECT_EQ(result.stored, 3u);
  EXPECT_EQ(result.duplicates, 0u);
  for (const auto& [fp, statistic] : {std::pair<std::string, std::string>{kFp, "nominal"},
                                      {kFp, "cvar0.30"},
                                      {kOtherFp, "nominal"}}) {
    SCOPED_TRACE(fp + "/" + statistic);
    expect_windows(store_->list_windows(fp, statistic, AllSessions{}),
                   expected_windows(records, fp, statistic));
  }
  EXPECT_TRUE(store_->list_windows(kOtherFp, "cvar0.30", AllSessions{}).sessions.empty());
  EXPECT_TRUE(store_->list_windows("0000000000000000", "nominal", AllSessions{}).windows.empty());
}

// All-or-nothing and idempotency under concurrency: four threads send the same 240 keys, each
// in its own order and batches, each thread's values marked with its number. Every key is
// stored exactly once, the acknowledgements add up, and the keys holding a thread's values
// are exactly as many as that thread was told it stored.
TEST_P(StoreContract, ConcurrentOverlappingBatchesStoreEveryKeyOnce) {
  constexpr int kThreads = 4;
  constexpr int kSessions = 24;
  constexpr std::uint32_t kWindows = 10;
  constexpr std::size_t kKeys = kSessions * kWindows;
  std::vector<SubmitResult> totals(kThreads);
  std::vector<std::string> errors;
  std::mutex errors_mutex;
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      std::vector<ResidualRecord> mine;
      for (int s = 0; s < kSessions; ++s) {
        for (std::uint32_t w = 0; w < kWindows; ++w) {
          ResidualRecord r = rec("session-" + std::to_string(s), w);
          r.realized_distance = t;  // whose write won
          mine.push_back(r);
        }
      }
      std::mt19937 rng(static_cast<unsigned>(t) + 1);
      std::shuffle(mine.begin(), mine.end(), rng);
      try {
        for (std::size_t i = 0; i < mine.size(); i += 30) {
          const std::size_t n = std::min<std::size_t>(30, mine.size() - i);
          const SubmitResult r = store_->append_residuals(std::span(mine).subspan(i, n));
          EXPECT_EQ(r.stored + r.duplicates, n);
          totals[t].stored += r.stored;
          totals[t].duplicates += r.duplicates;
        }
      } catch (const std::exception& e) {
        std::lock_guard lock(errors_mutex);
        errors.push_back("thread " + std::to_string(t) + ": " + e.what());
      }
    });
  }
  for (std::thread& t : threads) t.join();
  ASSERT_TRUE(errors.empty()) << errors.front();

  std::uint64_t stored = 0;
  std::uint64_t duplicates = 0;
  for (const SubmitResult& r : totals) {
    stored += r.stored;
    duplicates += r.duplicates;
  }
  EXPECT_EQ(stored, kKeys);
  EXPECT_EQ(duplicates, kKeys * (kThreads - 1));

  const WindowSet set = store_->list_windows(kFp, "nominal", AllSessions{});
  ASSERT_EQ(set.sessions.size(), static_cast<std::size_t>(kSessions));
  ASSERT_EQ(set.windows.size(), kKeys);
  std::set<std::pair<std::size_t, std::uint32_t>> keys;
  std::vector<std::uint64_t> won(kThreads, 0);
  for (const StoredWindow& w : set.windows) {
    keys.emplace(w.unit, w.window);
    const auto t = static_cast<std::size_t>(w.realized_distance);
    ASSERT_LT(t, won.size());
    ++won[t];
  }
  EXPECT_EQ(keys.size(), kKeys);
  for (int t = 0; t < kThreads; ++t) {
    EXPECT_EQ(won[t], totals[t].stored) << "thread " << t;
  }
}

// ---- list_windows ----------------------------------------------------------------------------

// Sessions come back in byte order (not a collation's: "B" < "_x" < "a"), windows by unit then
// window, whatever the order of arrival.
TEST_P(StoreContract, ListsSessionsInByteOrderAndWindowsInOrder) {
  const std::vector<std::string> names = {"b",   "B",   "a",          "_x",        "Z",
                                          "a-b", "ab",  "A10",        "A9",        "~z",
                                          "a.b", "a_b", "s/1.csv#10", "s/1.csv#9", "0"};
  std::vector<ResidualRecord> records;
  for (const std::string& name : names) {
    for (std::uint32_t w : {3u, 0u, 2u, 1u}) records.push_back(rec(name, w));
  }
  std::mt19937 rng(11);
  std::shuffle(records.begin(), records.end(), rng);
  for (std::size_t i = 0; i < records.size(); i += 7) {
    store_->append_residuals(
        std::span(records).subspan(i, std::min<std::size_t>(7, records.size() - i)));
  }
  const WindowSet set = store_->list_windows(kFp, "nominal", AllSessions{});
  std::vector<std::string> sorted = names;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(set.sessions, sorted);
  expect_windows(set, expected_windows(records, kFp, "nominal"));
  // The same order when every session is listed (PostgreSQL reads a list by id, then sorts).
  const WindowSet listed = store_->list_windows(kFp, "nominal", SessionList{names});
  EXPECT_EQ(listed.sessions, sorted);
  expect_windows(listed, expected_windows(records, kFp, "nominal"));
}

TEST_P(StoreContract, KeepsDoublesExactlyAsWritten) {
  const std::vector<double> values = {0.1,
                                      1.0 / 3,
                                      -2.0 / 3,
                                      std::nextafter(1.0, 2.0),
                                      DBL_MIN,
                                      -DBL_MIN,
                                      DBL_MAX,
                                      -DBL_MAX,
                                      5e-324 /* the least subnormal */,
                                      -1.5e-310,
                                      DBL_EPSILON,
                                      0.0,
                                      123456789.12345678,
                                      -9007199254740993.0,
                                      6.02214076e23};
  std::vector<ResidualRecord> records;
  for (std::size_t i = 0; i < values.size(); ++i) {
    ResidualRecord r = rec("exact", static_cast<std::uint32_t>(i));
    r.plan_time_margin = values[i];
    r.realized_certified_margin = values[(i + 1) % values.size()];
    r.realized_distance = values[(i + 2) % values.size()];
    records.push_back(r);
  }
  ASSERT_EQ(store_->append_residuals(records).stored, values.size());
  expect_windows(store_->list_windows(kFp, "nominal", AllSessions{}),
                 expected_windows(records, kFp, "nominal"));
  reopen();  // and as stored, not as cached
  expect_windows(store_->list_windows(kFp, "nominal", AllSessions{}),
                 expected_windows(records, kFp, "nominal"));
}

// An explicit list selects exactly the listed sessions that have windows of this fingerprint
// and statistic: in byte order, once each, whatever the list's order and repeats.
TEST_P(StoreContract, ListSelectsOnlyTheListedSessionsWithWindows) {
  std::vector<ResidualRecord> records;
  for (const char* s : {"s1", "s2", "s3", "S4", "s5"}) {
    for (std::uint32_t w = 0; w < 3; ++w) records.push_back(rec(s, w));
  }
  ResidualRecord elsewhere = rec("only-cvar", 0);
  elsewhere.statistic = "cvar0.30";
  records.push_back(elsewhere);
  ResidualRecord other_fp = rec("only-other-fp", 0);
  other_fp.fingerprint = kOtherFp;
  records.push_back(other_fp);
  store_->append_residuals(records);

  const std::vector<std::string> listed = {
      "s5", "S4", "missing", "s1", "only-cvar", "only-other-fp", "s5", "s1"};
  const WindowSet set = store_->list_windows(kFp, "nominal", SessionList{listed});
  EXPECT_EQ(set.sessions, (std::vector<std::string>{"S4", "s1", "s5"}));
  expect_windows(set, expected_windows(records, kFp, "nominal", [](const auto& rows) {
                   const std::string& s = rows.front()->session;
                   return s == "s1" || s == "S4" || s == "s5";
                 }));
  EXPECT_TRUE(store_->list_windows(kFp, "nominal", SessionList{{"missing"}}).sessions.empty());
}

TEST_P(StoreContract, TagSelectsSessionsBySiteOrCity) {
  std::vector<ResidualRecord> records;
  const std::vector<std::tuple<std::string, std::string, std::string>> sessions = {
      {"a1", "DR_USA_Intersection_MA", "berkeley"},
      {"a2", "DR_USA_Intersection_MA", "berkeley"},
      {"b1", "DR_CHN_Roundabout_LN", "beijing"},
      {"c1", "DR_DEU_Merging_MT", "berkeley"},
      {"d1", "", ""}};
  for (const auto& [session, site, city] : sessions) {
    for (std::uint32_t w = 0; w < 2; ++w) {
      ResidualRecord r = rec(session, w);
      r.site = site;
      r.city = city;
      records.push_back(r);
    }
  }
  // The same site in another fingerprint is not selected with this one.
  ResidualRecord other = rec("z9", 0);
  other.fingerprint = kOtherFp;
  other.site = "DR_USA_Intersection_MA";
  records.push_back(other);
  store_->append_residuals(records);

  const auto with = [&](auto field, const std::string& value) {
    return expected_windows(records, kFp, "nominal",
                            [&](const auto& rows) { return field(*rows.front()) == value; });
  };
  const auto site = [](const ResidualRecord& r) { return r.site; };
  const auto city = [](const ResidualRecord& r) { return r.city; };
  {
    const WindowSet set =
        store_->list_windows(kFp, "nominal", TagSelection{"site", "DR_USA_Intersection_MA"});
    EXPECT_EQ(set.sessions, (std::vector<std::string>{"a1", "a2"}));
    expect_windows(set, with(site, "DR_USA_Intersection_MA"));
  }
  {
    const WindowSet set = store_->list_windows(kFp, "nominal", TagSelection{"city", "berkeley"});
    EXPECT_EQ(set.sessions, (std::vector<std::string>{"a1", "a2", "c1"}));
    expect_windows(set, with(city, "berkeley"));
  }
  // A site value is not a city value.
  EXPECT_TRUE(store_->list_windows(kFp, "nominal", TagSelection{"city", "DR_CHN_Roundabout_LN"})
                  .sessions.empty());
  EXPECT_TRUE(
      store_->list_windows(kFp, "nominal", TagSelection{"site", "nowhere"}).sessions.empty());
}

// A time range [start, end) selects the sessions all of whose windows' plan times lie in it.
TEST_P(StoreContract, TimeRangeSelectsSessionsEntirelyInside) {
  // (session, plan times of its windows)
  const std::vector<std::pair<std::string, std::vector<double>>> sessions = {
      {"inside", {1000.5, 1001, 1500}},
      {"starts-at-start", {1000, 1200}},  // start is inclusive
      {"ends-at-end", {1800, 2000}},      // end is exclusive
      {"just-before-end", {1900, std::nextafter(2000.0, 0.0)}},
      {"straddles-start", {999.5, 1100}},
      {"straddles-end", {1900, 2100}},
      {"before", {10, 20}},
      {"after", {3000}},
      {"covers", {900, 2100}}};
  std::vector<ResidualRecord> records;
  for (const auto& [session, times] : sessions) {
    for (std::size_t w = 0; w < times.size(); ++w) {
      ResidualRecord r = rec(session, static_cast<std::uint32_t>(w));
      r.plan_time = times[w];
      records.push_back(r);
    }
  }
  store_->append_residuals(records);
  const WindowSet set = store_->list_windows(kFp, "nominal", TimeRange{1000, 2000});
  EXPECT_EQ(set.sessions,
            (std::vector<std::string>{"inside", "just-before-end", "starts-at-start"}));
  expect_windows(set, expected_windows(records, kFp, "nominal", [](const auto& rows) {
                   return std::all_of(rows.begin(), rows.end(), [](const ResidualRecord* r) {
                     return r->plan_time >= 1000 && r->plan_time < 2000;
                   });
                 }));
  EXPECT_TRUE(store_->list_windows(kFp, "nominal", TimeRange{5000, 6000}).sessions.empty());
}

// Ids ascend as sessions are made; a read by id returns the sessions above `after` and the listed
// ones, ascending, each with the summary list_session_summaries gives it, inside the time range.
TEST_P(StoreContract, SummariesByIdAreTheNewAndTheListedSessions) {
  const TimeRange range{100, 1000};
  auto add = [&](const std::string& session, std::uint32_t windows, double plan_time_shift = 0) {
    std::vector<ResidualRecord> records;
    for (std::uint32_t w = 0; w < windows; ++w) {
      ResidualRecord r = rec(session, w);
      r.plan_time += plan_time_shift;
      records.push_back(r);
    }
    store_->append_residuals(records);
  };
  // Made in this order, one batch each; "zz-early" has a window before the range.
  add("m", 2);
  add("zz-early", 1, -50);
  add("b", 3);
  ResidualRecord other_fp = rec("other-fp", 0);
  other_fp.fingerprint = kOtherFp;
  store_->append_residuals(std::vector<ResidualRecord>{other_fp});
  add("k", 1);

  const NumberedSessionSummaries all =
      store_->list_session_summaries_by_id(kFp, "nominal", range, 0, {});
  ASSERT_EQ(all.sessions, (std::vector<std::string>{"m", "b", "k"})) << "in the order made";
  ASSERT_EQ(all.ids.size(), 3u);
  EXPECT_LT(all.ids[0], all.ids[1]);
  EXPECT_LT(all.ids[1], all.ids[2]);
  const SessionSummaries by_name =
      store_->list_session_summaries(kFp, "nominal", SessionList{{"m", "b", "k"}});
  ASSERT_EQ(by_name.sessions, (std::vector<std::string>{"b", "k", "m"}));
  for (const auto& [i, j] : {std::pair{0, 2}, std::pair{1, 0}, std::pair{2, 1}}) {
    EXPECT_EQ(all.summaries[i].windows, by_name.summaries[j].windows) << all.sessions[i];
    EXPECT_EQ(bits(all.summaries[i].unit_score), bits(by_name.summaries[j].unit_score));
    EXPECT_EQ(bits(all.summaries[i].coverage_slack), bits(by_name.summaries[j].coverage_slack));
  }
  const std::uint64_t m = all.ids[0], b = all.ids[1], k = all.ids[2];
  EXPECT_EQ(all.newest, k);

  auto read = [&](std::uint64_t after, std::vector<std::uint64_t> ids) {
    return store_->list_session_summaries_by_id(kFp, "nominal", range, after, ids).sessions;
  };
  EXPECT_EQ(read(m, {}), (std::vector<std::string>{"b", "k"}));
  EXPECT_EQ(read(k, {}), std::vector<std::string>{});
  EXPECT_EQ(read(k, {m, m}), std::vector<std::string>{"m"});
  EXPECT_EQ(read(b, {m, k}), (std::vector<std::string>{"m", "k"})) << "each once, ascending";
  EXPECT_EQ(read(k, {k + 1000}), std::vector<std::string>{}) << "an id no session has";

  // A window before the range takes a listed session out; a new session gets a larger id.
  add("b", 4, -1000);
  add("a-new", 1);
  const NumberedSessionSummaries later =
      store_->list_session_summaries_by_id(kFp, "nominal", range, k, std::vector{b, m});
  EXPECT_EQ(later.sessions, (std::vector<std::string>{"m", "a-new"}));
  ASSERT_EQ(later.ids.size(), 2u);
  EXPECT_GT(later.ids[1], k);
  EXPECT_EQ(later.newest, later.ids[1]);
  // `newest` counts sessions outside the range and of other fingerprints too, so that a reader
  // goes on past them.
  add("zz-early-2", 1, -50);
  const NumberedSessionSummaries past =
      store_->list_session_summaries_by_id(kFp, "nominal", range, later.newest, {});
  EXPECT_TRUE(past.sessions.empty());
  EXPECT_GT(past.newest, later.newest);
  const NumberedSessionSummaries none =
      store_->list_session_summaries_by_id(kOtherFp, "cvar0.30", range, 0, {});
  EXPECT_TRUE(none.sessions.empty());
  EXPECT_EQ(none.newest, past.newest) << "a statistic without sessions";
}

// ---- versions ----------------------------------------------------------------------------------

TEST_P(StoreContract, VersionNumbersCountPerFingerprint) {
  EXPECT_EQ(store_->create_version(version_of(kFp, "nominal", "a")), 1u);
  EXPECT_EQ(store_->create_version(version_of(kOtherFp, "nominal", "x")), 1u);
  EXPECT_EQ(store_->create_version(version_of(kFp, "cvar0.30", "b")), 2u);
  EXPECT_EQ(store_->create_version(version_of(kFp, "nominal", "c")), 3u);
  EXPECT_EQ(store_->create_version(version_of(kOtherFp, "nominal", "y")), 2u);
  EXPECT_EQ(store_->get_version(kFp, 2)->note, "b");
  EXPECT_EQ(store_->get_version(kOtherFp, 2)->note, "y");
}

// Twenty concurrent freezes of one fingerprint get the numbers 1..20, each once, and each
// number names the version of the call that got it.
TEST_P(StoreContract, ConcurrentFreezesGetConsecutiveUniqueNumbers) {
  constexpr int kThreads = 4;
  constexpr int kEach = 5;
  std::vector<std::vector<std::pair<std::uint64_t, std::string>>> got(kThreads);
  std::vector<std::string> errors;
  std::mutex errors_mutex;
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      try {
        for (int i = 0; i < kEach; ++i) {
          const std::string note = "thread " + std::to_string(t) + " freeze " + std::to_string(i);
          got[t].emplace_back(store_->create_version(version_of(kFp, "nominal", note)), note);
        }
      } catch (const std::exception& e) {
        std::lock_guard lock(errors_mutex);
        errors.push_back("thread " + std::to_string(t) + ": " + e.what());
      }
    });
  }
  for (std::thread& t : threads) t.join();
  ASSERT_TRUE(errors.empty()) << errors.front();

  std::vector<std::uint64_t> numbers;
  for (const auto& mine : got) {
    for (std::size_t i = 1; i < mine.size(); ++i) {
      EXPECT_LT(mine[i - 1].first, mine[i].first);  // one thread's freezes are ordered
    }
    for (const auto& [number, note] : mine) {
      numbers.push_back(number);
      const std::optional<VersionInfo> v = store_->get_version(kFp, number);
      ASSERT_TRUE(v.has_value());
      EXPECT_EQ(v->note, note);
    }
  }
  std::sort(numbers.begin(), numbers.end());
  std::vector<std::uint64_t> expected(kThreads * kEach);
  for (std::size_t i = 0; i < expected.size(); ++i) expected[i] = i + 1;
  EXPECT_EQ(numbers, expected);
  EXPECT_EQ(store_->list_versions(kFp).size(), expected.size());
  EXPECT_EQ(store_->latest_version(kFp, std::nullopt)->version, expected.size());
}

TEST_P(StoreContract, AVersionRoundTripsWithItsQuantiles) {
  const VersionInfo created = version_of(kFp, "cvar0.30", "first freeze");
  ASSERT_EQ(store_->create_version(created), 1u);
  expect_version(store_->get_version(kFp, 1), created, 1);
  EXPECT_FALSE(store_->get_version(kFp, 2).has_value());
  EXPECT_FALSE(store_->get_version(kOtherFp, 1).has_value());

  // Quantiles: one, none at all, and k absent with q̂ = +inf only.
  VersionInfo single = version_of(kFp, "nominal", "single");
  single.quantiles = {{0.1, 9, -0.25}};
  VersionInfo none = version_of(kFp, "nominal", "no quantiles");
  none.quantiles.clear();
  VersionInfo unbounded = version_of(kFp, "nominal", "k absent");
  unbounded.quantiles = {{0.001, std::nullopt, std::numeric_limits<double>::infinity()}};
  unbounded.n = 0;
  unbounded.windows = 0;
  unbounded.selection = "sessions(2)";
  unbounded.note.clear();
  ASSERT_EQ(store_->create_version(single), 2u);
  ASSERT_EQ(store_->create_version(none), 3u);
  ASSERT_EQ(store_->create_version(unbounded), 4u);
  expect_version(store_->get_version(kFp, 2), single, 2);
  expect_version(store_->get_version(kFp, 3), none, 3);
  expect_version(store_->get_version(kFp, 4), unbounded, 4);
}

TEST_P(StoreContract, LatestVersionOfTheFingerprintOrOfAStatistic) {
  EXPECT_FALSE(store_->latest_version(kFp, std::nullopt).has_value());
  const VersionInfo v1 = version_of(kFp, "nominal", "1");
  const VersionInfo v2 = version_of(kFp, "cvar0.30", "2");
  const VersionInfo v3 = version_of(kFp, "nominal", "3");
  const VersionInfo v4 = version_of(kFp, "cvar0.10", "4");
  for (const VersionInfo* v : {&v1, &v2, &v3, &v4}) store_->create_version(*v);
  store_->create_version(version_of(kOtherFp, "nominal", "other"));

  expect_version(store_->latest_version(kFp, std::nullopt), v4, 4);
  expect_version(store_->latest_version(kFp, std::string("nominal")), v3, 3);
  expect_version(store_->latest_version(kFp, std::string("cvar0.30")), v2, 2);
  EXPECT_FALSE(store_->latest_version(kFp, std::string("cvar0.50")).has_value());
  EXPECT_FALSE(store_->latest_version("0000000000000000", std::nullopt).has_value());
  EXPECT_EQ(store_->latest_version(kOtherFp, std::nullopt)->note, "other");
}

TEST_P(StoreContract, ListVersionsAscendingWithQuantiles) {
  EXPECT_TRUE(store_->list_versions(kFp).empty());
  std::vector<VersionInfo> created;
  for (int i = 0; i < 4; ++i) {
    VersionInfo v = version_of(kFp, i % 2 ? "cvar0.30" : "nominal", "v" + std::to_string(i + 1));
    v.n = static_cast<std::uint64_t>(10 + i);
    v.created_at_unix_ms += i;
    created.push_back(v);
    ASSERT_EQ(store_->create_version(v), static_cast<std::uint64_t>(i + 1));
    store_->create_version(version_of(kOtherFp, "nominal", "other"));
  }
  const std::vector<VersionInfo> listed = store_->list_versions(kFp);
  ASSERT_EQ(listed.size(), created.size());
  for (std::size_t i = 0; i < created.size(); ++i) {
    SCOPED_TRACE(i);
    expect_version(listed[i], created[i], i + 1);
  }
  EXPECT_EQ(store_->list_versions(kOtherFp).size(), 4u);
  EXPECT_TRUE(store_->list_versions("0000000000000000").empty());
}

// The session set of a version is exactly what was given: every id, in order, nothing added,
// and the version of another fingerprint with the same number keeps its own.
TEST_P(StoreContract, VersionSessionsIsTheExactSet) {
  VersionInfo big = version_of(kFp, "nominal", "big");
  for (int i = 0; i < 2000; ++i) {
    big.sessions.push_back("DR_USA_Intersection_EP0/vehicle_tracks_00" + std::to_string(i % 7) +
                           ".csv.gz#" + std::to_string(i));
  }
  big.sessions.push_back("B");
  big.sessions.push_back("a");
  std::sort(big.sessions.begin(), big.sessions.end());
  big.sessions.erase(std::unique(big.sessions.begin(), big.sessions.end()), big.sessions.end());
  big.n = big.sessions.size();
  VersionInfo small = version_of(kOtherFp, "nominal", "small");
  small.sessions = {"only-this-one"};
  small.n = 1;

  ASSERT_EQ(store_->create_version(big), 1u);
  ASSERT_EQ(store_->create_version(small), 1u);
  EXPECT_EQ(store_->version_sessions(kFp, 1), big.sessions);
  EXPECT_EQ(store_->version_sessions(kOtherFp, 1), small.sessions);
  EXPECT_TRUE(store_->get_version(kFp, 1)->sessions.empty());
}

// ---- aliases -----------------------------------------------------------------------------------

TEST_P(StoreContract, SetAliasReturnsThePreviousVersion) {
  for (int i = 0; i < 3; ++i) store_->create_version(version_of(kFp, "nominal", "v"));
  EXPECT_EQ(store_->get_alias(kFp, "production"), std::nullopt);
  EXPECT_EQ(store_->set_alias(kFp, "production", 1), std::nullopt);
  EXPECT_EQ(store_->get_alias(kFp, "production"), std::optional<std::uint64_t>(1));
  EXPECT_EQ(store_->set_alias(kFp, "production", 3), std::optional<std::uint64_t>(1));
  EXPECT_EQ(store_->set_alias(kFp, "production", 3), std::optional<std::uint64_t>(3));
  EXPECT_EQ(store_->set_alias(kFp, "production", 2), std::optional<std::uint64_t>(3));  // back
  EXPECT_EQ(store_->get_alias(kFp, "production"), std::optional<std::uint64_t>(2));
  EXPECT_EQ(store_->get_alias(kFp, "canary"), std::nullopt);
}

TEST_P(StoreContract, AnAliasToAMissingVersionIsNotFoundAndChangesNothing) {
  store_->create_version(version_of(kFp, "nominal", "v1"));
  EXPECT_THROW(store_->set_alias(kFp, "production", 2), NotFound);
  EXPECT_EQ(store_->get_alias(kFp, "production"), std::nullopt);
  EXPECT_EQ(store_->set_alias(kFp, "production", 1), std::nullopt);
  EXPECT_THROW(store_->set_alias(kFp, "production", 7), NotFound);
  EXPECT_EQ(store_->get_alias(kFp, "production"), std::optional<std::uint64_t>(1));
  EXPECT_THROW(store_->set_alias(kOtherFp, "production", 1), NotFound);  // kFp's version 1
  EXPECT_TRUE(store_->list_aliases(kOtherFp).empty());
}

// Aliases in byte order of their names, each with its current version.
TEST_P(StoreContract, ListAliasesInNameOrder) {
  for (int i = 0; i < 4; ++i) store_->create_version(version_of(kFp, "nominal", "v"));
  EXPECT_TRUE(store_->list_aliases(kFp).empty());
  const std::vector<std::pair<std::string, std::uint64_t>> set = {
      {"production", 1}, {"canary", 2}, {"a_b", 3}, {"a-b", 4}, {"ab", 1}, {"a1", 2}};
  for (const auto& [alias, version] : set) store_->set_alias(kFp, alias, version);
  store_->set_alias(kFp, "production", 4);
  std::vector<std::pair<std::string, std::uint64_t>> expected = set;
  expected[0].second = 4;
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(store_->list_aliases(kFp), expected);
}

// The same alias name on two fingerprints is two aliases.
TEST_P(StoreContract, AliasesNeverMixFingerprints) {
  for (int i = 0; i < 3; ++i) store_->create_version(version_of(kFp, "nominal", "v"));
  store_->create_version(version_of(kOtherFp, "nominal", "w"));
  EXPECT_EQ(store_->set_alias(kFp, "production", 3), std::nullopt);
  EXPECT_EQ(store_->set_alias(kOtherFp, "production", 1), std::nullopt);  // not kFp's 3
  EXPECT_EQ(store_->get_alias(kFp, "production"), std::optional<std::uint64_t>(3));
  EXPECT_EQ(store_->get_alias(kOtherFp, "production"), std::optional<std::uint64_t>(1));
  EXPECT_EQ(store_->set_alias(kFp, "production", 2), std::optional<std::uint64_t>(3));
  EXPECT_EQ(store_->get_alias(kOtherFp, "production"), std::optional<std::uint64_t>(1));
  EXPECT_EQ(store_->list_aliases(kOtherFp),
            (std::vector<std::pair<std::string, std::uint64_t>>{{"production", 1}}));
  EXPECT_EQ(store_->get_alias("0000000000000000", "production"), std::nullopt);
}

// ---- durability across a reopen ----------------------------------------------------------------

// A new open of the same database sees every acknowledged write, and carries on from it:
// idempotency against the old records, the next version number, the aliases' history.
TEST_P(StoreContract, AReopenedStoreSeesEverything) {
  std::vector<ResidualRecord> records;
  for (const char* s : {"s2", "s1", "S3"}) {
    for (std::uint32_t w = 0; w < 4; ++w) records.push_back(rec(s, w));
  }
  ResidualRecord cvar = rec("s1", 0, 3);
  cvar.statistic = "cvar0.30";
  records.push_back(cvar);
  ASSERT_EQ(store_->append_residuals(records).stored, records.size());
  VersionInfo v1 = version_of(kFp, "nominal", "before the reopen");
  v1.sessions = {"S3", "s1", "s2"};
  const VersionInfo v2 = version_of(kFp, "cvar0.30", "second");
  ASSERT_EQ(store_->create_version(v1), 1u);
  ASSERT_EQ(store_->create_version(v2), 2u);
  store_->set_alias(kFp, "production", 1);
  store_->set_alias(kFp, "canary", 2);

  reopen();

  expect_windows(store_->list_windows(kFp, "nominal", AllSessions{}),
                 expected_windows(records, kFp, "nominal"));
  expect_windows(store_->list_windows(kFp, "cvar0.30", AllSessions{}),
                 expected_windows(records, kFp, "cvar0.30"));
  expect_version(store_->get_version(kFp, 1), v1, 1);
  expect_version(store_->latest_version(kFp, std::nullopt), v2, 2);
  EXPECT_EQ(store_->list_versions(kFp).size(), 2u);
  EXPECT_EQ(store_->version_sessions(kFp, 1), v1.sessions);
  EXPECT_EQ(store_->list_aliases(kFp),
            (std::vector<std::pair<std::string, std::uint64_t>>{{"canary", 2}, {"production", 1}}));

  const SubmitResult again = store_->append_residuals(std::vector{rec("s1", 0, 9), rec("s1", 4)});
  EXPECT_EQ(again.stored, 1u);
  EXPECT_EQ(again.duplicates, 1u);
  EXPECT_EQ(store_->create_version(version_of(kFp, "nominal", "after")), 3u);
  EXPECT_EQ(store_->set_alias(kFp, "production", 3), std::optional<std::uint64_t>(1));

  reopen();
  records.push_back(rec("s1", 4));
  expect_windows(store_->list_windows(kFp, "nominal", AllSessions{}),
                 expected_windows(records, kFp, "nominal"));
  EXPECT_EQ(store_->get_alias(kFp, "production"), std::optional<std::uint64_t>(3));
  EXPECT_EQ(store_->latest_version(kFp, std::nullopt)->note, "after");
}

std::vector<StoreFactory> back_ends() { return {sqlite_factory(), postgres_factory()}; }

INSTANTIATE_TEST_SUITE_P(BackEnds, StoreContract, ::testing::ValuesIn(back_ends()),
                         [](const ::testing::TestParamInfo<StoreFactory>& info) {
                           return info.param.name;
                         });

}  // namespace
}  // namespace clearcert::calibration
