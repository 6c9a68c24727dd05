// The coverage monitor and its drift alarm (monitor.hpp; docs/calibration-service.md,
// "Coverage monitor"): the store's compare-and-set records on both back ends, the monitor's
// passes with an injected clock, two monitors sharing one database, a restart, and the RPCs,
// metrics and CLI of a real server.
#include "monitor.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <random>
#include <thread>

#include "calibration.hpp"
#include "clearcert/calibration/config.hpp"
#include "clearcert/calibration/postgres_store.hpp"
#include "clearcert/calibration/sqlite_store.hpp"
#include "clearcert/error.hpp"
#include "freeze.hpp"
#include "http_scrape.hpp"
#include "postgres_server.hpp"
#include "retention.hpp"
#include "support.hpp"

namespace clearcert::calibration {
namespace {

using testing::TempDir;

constexpr const char* kFp = "0123456789abcdef";
constexpr const char* kStat = "nominal";
// The version is frozen at this Unix time; sessions after it have plan times after it.
constexpr std::int64_t kFrozenAtMs = 1'700'000'000'000;

// A session of `windows` windows with plan times from `start` (Unix s). Residuals m̂ − h_c are
// 0 in 80 % of the windows and exponential (mean 0.25 m, times `scale`) otherwise; d* = h_c +
// 0.1, so a window is covered when its residual is at most q̂ + 0.1.
std::vector<ResidualRecord> session(const std::string& name, double start, double scale,
                                    std::mt19937_64& rng, int windows = 20) {
  std::vector<ResidualRecord> out;
  for (int w = 0; w < windows; ++w) {
    ResidualRecord r;
    r.fingerprint = kFp;
    r.statistic = kStat;
    r.vehicle = "veh";
    r.session = name;
    r.window = static_cast<std::uint32_t>(w);
    r.plan_time_margin = 3.0;
    const double residual = std::bernoulli_distribution(0.8)(rng)
                                ? 0.0
                                : scale * std::exponential_distribution<double>(4.0)(rng);
    r.realized_certified_margin = r.plan_time_margin - residual;
    r.realized_distance = r.realized_certified_margin + 0.1;
    r.plan_time = start + w;
    r.site = "site";
    r.city = "city";
    out.push_back(std::move(r));
  }
  return out;
}

std::string name(const char* prefix, int i) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%s%04d", prefix, i);
  return buffer;
}

// Sessions "<prefix>NNNN" from index `first`, all begun after the freeze.
void add_sessions(ResidualStore& store, const char* prefix, int first, int count, double scale,
                  std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<ResidualRecord> all;
  for (int i = first; i < first + count; ++i) {
    for (ResidualRecord& r :
         session(name(prefix, i), kFrozenAtMs / 1000.0 + 100.0 * i, scale, rng)) {
      all.push_back(std::move(r));
    }
  }
  store.append_residuals(all);
}

// 100 calibration sessions before the freeze, version 1 over them, production -> 1.
void freeze_production(ResidualStore& store) {
  std::mt19937_64 rng(1);
  std::vector<ResidualRecord> all;
  for (int i = 0; i < 100; ++i) {
    for (ResidualRecord& r : session(name("cal", i), 1000.0 * i, 1, rng)) all.push_back(r);
  }
  store.append_residuals(all);
  const std::vector<double> etas = {0.1, 0.2};
  const VersionInfo v = freeze_version(store, {kFp, kStat, etas, AllSessions{}, "calibration"},
                                       kFrozenAtMs, "selection");
  ASSERT_EQ(v.version, 1u);
  store.set_alias(kFp, "production", 1);
}

MonitorConfig quiet_config(std::uint64_t canary_sessions = 0) {
  MonitorConfig c;
  c.aliases = {"production"};
  c.quiet_seconds = 10;
  c.canary_sessions = canary_sessions;
  return c;
}

// One back end: a way to open the same database again (a restart, or a second replica).
struct Backend {
  std::string name;
  std::function<std::unique_ptr<ResidualStore>()> open;
  std::shared_ptr<void> keep;  // what owns the database
};

testing::PostgresServer& shared_postgres_server() {
  static testing::PostgresServer server;
  return server;
}

class MonitorTest : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    if (GetParam() == "postgres") {
      if (const auto why = testing::PostgresServer::unavailable()) GTEST_SKIP() << *why;
      static int next = 0;
      auto db = std::make_shared<testing::ScratchDatabase>(shared_postgres_server(),
                                                           "monitor_" + std::to_string(next++));
      backend_ = {"postgres", [db] { return open_postgres_store(db->uri()); }, db};
    } else {
      auto dir = std::make_shared<TempDir>();
      backend_ = {"sqlite", [dir] { return open_sqlite_store(dir->path() / "c.db"); }, dir};
    }
    store_ = backend_.open();
  }

  Backend backend_;
  std::unique_ptr<ResidualStore> store_;
  std::int64_t now_ = kFrozenAtMs + 1'000'000;
  CoverageMonitor::Clock clock() {
    return [this] { return now_; };
  }
};

TEST_P(MonitorTest, RecordsAreComparedAndSet) {
  MonitorRecord r;
  r.fingerprint = kFp;
  r.alias = "production";
  r.version = 1;
  r.calibration = "0x1p+0";
  r.state = "first";
  ASSERT_TRUE(store_->save_monitor(r, {}));
  EXPECT_FALSE(store_->save_monitor(r, {})) << "a second start of the same record";
  r.revision = 1;
  r.state = "second";
  const std::vector<MonitorUnit> units = {{"b", 0.5}, {"a", 0.25}};
  ASSERT_TRUE(store_->save_monitor(r, units));
  EXPECT_FALSE(store_->save_monitor(r, units)) << "a stale revision";
  const std::optional<MonitorRecord> loaded = store_->load_monitor(kFp, "production", 1, true);
  ASSERT_TRUE(loaded);
  EXPECT_EQ(loaded->revision, 2u);
  EXPECT_EQ(loaded->state, "second");
  EXPECT_EQ(loaded->calibration, "0x1p+0");
  ASSERT_EQ(loaded->units.size(), 2u);  // once, in the order taken
  EXPECT_EQ(loaded->units[0].session, "b");
  EXPECT_EQ(loaded->units[1].unit_score, 0.25);
  EXPECT_TRUE(store_->load_monitor(kFp, "production", 1, false)->units.empty());
  EXPECT_FALSE(store_->load_monitor(kFp, "production", 2, true));
}

// Sessions become units once quiet; the counts are what EvaluateVersion's computation gives on
// the same sessions; calibration sessions and sessions begun before the freeze are never taken.
TEST_P(MonitorTest, TakesQuietSessionsAfterTheFreezeOnce) {
  freeze_production(*store_);
  std::mt19937_64 rng(2);
  store_->append_residuals(session("before", kFrozenAtMs / 1000.0 - 50, 1, rng));
  add_sessions(*store_, "new", 0, 40, 1, 3);
  CoverageMonitor monitor(*store_, quiet_config(), clock());
  EXPECT_EQ(monitor.run_pass(), 0u) << "just seen: not quiet yet";
  now_ += 5'000;
  store_->append_residuals(session(name("new", 39), kFrozenAtMs / 1000.0 + 3900, 1, rng, 25));
  now_ += 6'000;
  EXPECT_EQ(monitor.run_pass(), 39u) << "new0039 got windows 5 s ago";
  now_ += 10'000;
  EXPECT_EQ(monitor.run_pass(), 1u);
  EXPECT_EQ(monitor.run_pass(), 0u);

  const std::optional<MonitorView> view = read_monitor(*store_, kFp, "production");
  ASSERT_TRUE(view);
  EXPECT_EQ(view->state.units, 40u);
  EXPECT_EQ(view->state.calibration_units, 100u);
  SessionList news;
  for (int i = 0; i < 40; ++i) news.sessions.push_back(name("new", i));
  const WindowSet windows = store_->list_windows(kFp, kStat, news);
  EXPECT_EQ(view->state.windows, windows.windows.size());
  const VersionInfo v = *store_->get_version(kFp, 1);
  ASSERT_EQ(view->state.etas.size(), 2u);
  for (std::size_t e = 0; e < 2; ++e) {
    const HeldOutMetrics m = evaluate_held_out(windows.windows, v.quantiles[e].q_hat, 0);
    EXPECT_EQ(view->state.etas[e].covered_units, m.coverage.successes);
    EXPECT_EQ(view->state.etas[e].certified.successes, m.certificate_rate.successes);
    EXPECT_EQ(view->state.etas[e].falsely_certified_units, m.false_certification.successes);
  }
  EXPECT_FALSE(view->state.alarm) << "M = " << std::exp(view->state.capital.log_value);
  const std::optional<MonitorRecord> record = store_->load_monitor(kFp, "production", 1, true);
  ASSERT_EQ(record->units.size(), 40u);
  for (const MonitorUnit& u : record->units) {
    EXPECT_EQ(u.session.rfind("new", 0), 0u) << u.session << " was taken";
  }
}

// A pass costs what changed: once a minute has passed it reads the sessions made since and the
// pending ones, not every session since the freeze; a pending session is still followed.
TEST_P(MonitorTest, LaterPassesReadOnlyNewAndPendingSessions) {
  freeze_production(*store_);
  add_sessions(*store_, "new", 0, 40, 1, 3);
  CoverageMonitor monitor(*store_, quiet_config(), clock());
  EXPECT_EQ(monitor.run_pass(), 0u);
  EXPECT_EQ(monitor.sessions_read(), 40u) << "the calibration sessions are before the freeze";
  now_ += 11'000;
  EXPECT_EQ(monitor.run_pass(), 40u);
  EXPECT_EQ(monitor.sessions_held(), 40u) << "a pass may read them again for a minute";
  now_ += 61'000;
  EXPECT_EQ(monitor.run_pass(), 0u);
  EXPECT_EQ(monitor.sessions_read(), 0u) << "the 40 taken sessions are not read again";
  EXPECT_EQ(monitor.sessions_held(), 0u) << "so they are not held either";

  add_sessions(*store_, "later", 0, 3, 1, 4);
  std::mt19937_64 rng(5);
  // Begins after the freeze; a window before the freeze arrives while it is pending.
  store_->append_residuals(session("moved", kFrozenAtMs / 1000.0 + 10, 1, rng));
  EXPECT_EQ(monitor.run_pass(), 0u);
  EXPECT_EQ(monitor.sessions_read(), 4u);
  now_ += 5'000;
  store_->append_residuals(session(name("later", 2), kFrozenAtMs / 1000.0 + 200, 1, rng, 30));
  std::vector<ResidualRecord> early = session("moved", kFrozenAtMs / 1000.0 - 100, 1, rng, 21);
  store_->append_residuals(std::span(early).subspan(20));
  now_ += 6'000;
  EXPECT_EQ(monitor.run_pass(), 2u) << "later0002 got windows 6 s ago; moved left the range";
  EXPECT_EQ(monitor.sessions_read(), 3u) << "the 4 sessions of the last minute, less one";
  now_ += 10'000;
  EXPECT_EQ(monitor.run_pass(), 1u);
  EXPECT_EQ(monitor.sessions_read(), 3u) << "a minute's sessions are read again: late commits";
  now_ += 61'000;
  EXPECT_EQ(monitor.run_pass(), 0u);
  EXPECT_EQ(monitor.sessions_read(), 0u);
  EXPECT_EQ(monitor.sessions_held(), 0u);

  // Another replica (or a restart) loads the record: it reads every session for a minute and
  // holds the record's units by name until then.
  CoverageMonitor other(*store_, quiet_config(), clock());
  EXPECT_EQ(other.run_pass(), 0u);
  EXPECT_EQ(other.sessions_read(), 43u);
  EXPECT_EQ(other.sessions_held(), 43u);
  now_ += 61'000;
  EXPECT_EQ(other.run_pass(), 0u) << "no unit taken twice";
  EXPECT_EQ(other.sessions_held(), 0u);

  const std::optional<MonitorRecord> record = store_->load_monitor(kFp, "production", 1, true);
  ASSERT_EQ(record->units.size(), 43u);
  EXPECT_EQ(record->units.back().session, name("later", 2));
  SessionList taken;
  for (const MonitorUnit& u : record->units) taken.sessions.push_back(u.session);
  const std::optional<MonitorView> view = read_monitor(*store_, kFp, "production");
  ASSERT_TRUE(view);
  EXPECT_EQ(view->state.windows, store_->list_windows(kFp, kStat, taken).windows.size());
}

// Sessions whose windows retention removed before they were taken are never units: once seen
// so, they are not pending, so passes a minute later read nothing.
TEST_P(MonitorTest, PendingSessionsWhoseWindowsWereRetiredAreDropped) {
  freeze_production(*store_);
  add_sessions(*store_, "new", 0, 5, 1, 3);
  CoverageMonitor monitor(*store_, quiet_config(), clock());
  EXPECT_EQ(monitor.run_pass(), 0u);
  EXPECT_EQ(monitor.sessions_read(), 5u);
  const std::int64_t today = utc_day(std::chrono::duration_cast<std::chrono::milliseconds>(
                                         std::chrono::system_clock::now().time_since_epoch())
                                         .count());
  ASSERT_GE(store_->retire_windows_before(today + 1).sessions, 5u);  // and the calibration's
  now_ += 11'000;
  EXPECT_EQ(monitor.run_pass(), 0u) << "no windows, no unit";
  now_ += 61'000;
  EXPECT_EQ(monitor.run_pass(), 0u);
  EXPECT_EQ(monitor.sessions_read(), 0u) << "the retired sessions are not pending";
  EXPECT_EQ(read_monitor(*store_, kFp, "production")->state.units, 0u);
}

// Residuals tripled after the freeze: the alarm comes, a candidate is frozen from the latest
// sessions under `canary`, production stays; a restart keeps everything and takes no unit twice.
TEST_P(MonitorTest, AlarmsOnDriftFreezesACanaryAndSurvivesARestart) {
  freeze_production(*store_);
  add_sessions(*store_, "new", 0, 20, 1, 4);
  add_sessions(*store_, "new", 20, 80, 3, 5);
  MonitorView before;
  {
    CoverageMonitor monitor(*store_, quiet_config(/*canary_sessions=*/30), clock());
    monitor.run_pass();
    now_ += 10'000;
    EXPECT_EQ(monitor.run_pass(), 100u);
    before = *read_monitor(*store_, kFp, "production");
  }
  const MonitorState& s = before.state;
  ASSERT_TRUE(s.alarm) << "M max = " << std::exp(s.max_log_value);
  EXPECT_GT(s.alarm_unit, 20u) << "alarm before the drift";
  EXPECT_GE(s.max_log_value, std::log(100.0));
  ASSERT_GT(s.canary_version, 1u);
  EXPECT_EQ(store_->get_alias(kFp, "canary"), s.canary_version);
  EXPECT_EQ(store_->get_alias(kFp, "production"), 1u);
  const VersionInfo canary = *store_->get_version(kFp, s.canary_version);
  EXPECT_EQ(canary.n, 30u);
  EXPECT_GT(canary.quantiles[0].q_hat, store_->get_version(kFp, 1)->quantiles[0].q_hat);

  store_.reset();
  store_ = backend_.open();  // a restart
  add_sessions(*store_, "new", 100, 5, 3, 6);
  CoverageMonitor restarted(*store_, quiet_config(30), clock());
  EXPECT_EQ(restarted.run_pass(), 0u);
  now_ += 10'000;
  EXPECT_EQ(restarted.run_pass(), 5u) << "only the five new sessions";
  const MonitorView after = *read_monitor(*store_, kFp, "production");
  EXPECT_TRUE(after.state.alarm);
  EXPECT_EQ(after.state.alarm_unit, s.alarm_unit);
  EXPECT_EQ(after.state.units, 105u);
  EXPECT_EQ(after.state.canary_version, s.canary_version) << "one candidate per alarm";
}

// Two monitors on one database (replicas): every unit is taken exactly once.
TEST_P(MonitorTest, TwoMonitorsOnOneDatabaseTakeEachUnitOnce) {
  freeze_production(*store_);
  add_sessions(*store_, "new", 0, 60, 1, 7);
  std::unique_ptr<ResidualStore> other = backend_.open();
  CoverageMonitor a(*store_, quiet_config(), clock());
  CoverageMonitor b(*other, quiet_config(), clock());
  a.run_pass();
  b.run_pass();
  now_ += 10'000;
  std::size_t taken_a = 0, taken_b = 0;
  std::thread ta([&] {
    for (int i = 0; i < 5; ++i) taken_a += a.run_pass();
  });
  std::thread tb([&] {
    for (int i = 0; i < 5; ++i) taken_b += b.run_pass();
  });
  ta.join();
  tb.join();
  EXPECT_EQ(taken_a + taken_b, 60u);
  const std::optional<MonitorRecord> r = store_->load_monitor(kFp, "production", 1, true);
  EXPECT_EQ(r->units.size(), 60u);
  EXPECT_EQ(read_monitor(*store_, kFp, "production")->state.units, 60u);
}

// Moving production starts a new record for the new version; the old one stays as it was.
TEST_P(MonitorTest, AMovedAliasIsFollowedAfresh) {
  freeze_production(*store_);
  add_sessions(*store_, "new", 0, 10, 1, 8);
  CoverageMonitor monitor(*store_, quiet_config(), clock());
  monitor.run_pass();
  now_ += 10'000;
  EXPECT_EQ(monitor.run_pass(), 10u);
  const std::vector<double> etas = {0.1};
  const VersionInfo v2 = freeze_version(*store_, {kFp, kStat, etas, AllSessions{}, "all"},
                                        kFrozenAtMs + 5'000'000, "selection");
  store_->set_alias(kFp, "production", v2.version);
  monitor.run_pass();
  const MonitorView view = *read_monitor(*store_, kFp, "production");
  EXPECT_EQ(view.version, v2.version);
  EXPECT_EQ(view.state.units, 0u);
  EXPECT_EQ(view.state.calibration_units, 110u);
  EXPECT_EQ(store_->load_monitor(kFp, "production", 1, false).has_value(), true);
}

// The statistics the metrics export (docs/calibration-service.md, "Metrics").
TEST_P(MonitorTest, StoreStatsCountVersionsAndBytes) {
  EXPECT_TRUE(store_->stats().versions.empty());
  freeze_production(*store_);
  const StoreStats stats = store_->stats();
  EXPECT_EQ(stats.versions, (std::vector<std::pair<std::string, std::uint64_t>>{{kFp, 1}}));
  ASSERT_TRUE(stats.bytes);
  EXPECT_GT(*stats.bytes, 4096u);
}

INSTANTIATE_TEST_SUITE_P(BackEnds, MonitorTest, ::testing::Values("sqlite", "postgres"),
                         [](const auto& info) { return info.param; });

TEST(MonitorState, RoundTripsBitForBit) {
  MonitorState s;
  s.statistic = "cvar0.30";
  s.frozen_at_unix_ms = kFrozenAtMs;
  s.calibration_units = 7;
  s.delta = 0.01;
  s.rho = 0.1;
  s.units = 3;
  s.windows = 60;
  s.etas = {{0.1, 0.1 + 1e-17, 2, {3, 60, 50, 900, 1000, 1300}, 1},
            {0.05, INFINITY, 3, {3, 60, 0, 0, 0, 1300}, 0}};
  s.capital.log_value = -std::log(3.0);
  s.capital.shares = {0.1, 0.2, 0.3, 0.4};
  s.alarm = true;
  s.alarm_unit = 3;
  s.alarm_session = "s \"quoted\" ü";
  const MonitorState back = decode_monitor_state(encode_monitor_state(s), "test");
  EXPECT_EQ(back.etas[0].q_hat, s.etas[0].q_hat);
  EXPECT_EQ(back.etas[1].q_hat, INFINITY);
  EXPECT_EQ(back.capital.log_value, s.capital.log_value);
  EXPECT_EQ(back.capital.shares, s.capital.shares);
  EXPECT_EQ(back.alarm_session, s.alarm_session);
  EXPECT_TRUE(back.session_sums);
  const SessionRateSums& sums = back.etas[0].certified;
  EXPECT_EQ(sums.sessions, 3u);
  EXPECT_EQ(sums.windows, 60u);
  EXPECT_EQ(sums.successes, 50u);
  EXPECT_EQ(sums.successes_squared, 900u);
  EXPECT_EQ(sums.successes_windows, 1000u);
  EXPECT_EQ(sums.windows_squared, 1300u);
  EXPECT_EQ(encode_monitor_state(back), encode_monitor_state(s));
  // Sums no sessions give (Σn_i² < N) are a store error, not a report's InvalidArgument.
  std::string corrupt = encode_monitor_state(s);
  const std::size_t at = corrupt.find("\"windows_squared\":1300");
  ASSERT_NE(at, std::string::npos) << corrupt;
  corrupt.replace(at, 22, "\"windows_squared\":10");
  EXPECT_THROW(decode_monitor_state(corrupt, "test"), StoreError);
  const std::vector<double> scores = {0, -0.0, 1.0 / 3, 1e-300};
  EXPECT_EQ(decode_scores(encode_scores(scores), "test"), scores);
  try {
    decode_monitor_state("{\"format\": 2}", "record x");
    FAIL() << "an unknown format was read";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("record x"), std::string::npos) << e.what();
  }
  EXPECT_THROW(decode_scores("0x1p+0 nope", "test"), StoreError);
}

// A state as the build before the per-session sums wrote it (certified_windows, no
// certified_squared): it decodes, keeps its counts, is written back without sums it does not
// have, and its certificate rate keeps Wilson's interval over the windows.
TEST(MonitorState, AStateWithoutTheSessionSumsStillDecodes) {
  const std::string old_state =
      R"({"format":1,"statistic":"nominal","frozen_at_unix_ms":1700000000000,)"
      R"("calibration_units":100,"delta":"0x1.47ae147ae147bp-7","jump_rate":"0x1.47ae147ae147bp-7",)"
      R"("rho":"0x0p+0","units":40,"windows":800,"etas":[{"eta":"0x1.999999999999ap-4",)"
      R"("q_hat":"0x1p-1","covered_units":38,"certified_windows":600,"falsely_certified_units":0}],)"
      R"("log_value":"0x0p+0","shares":["0x1p-2","0x1p-2","0x1p-2","0x1p-2"],)"
      R"("max_log_value":"0x0p+0","alarm":false,"alarm_unit":0,"alarm_session":"",)"
      R"("alarm_at_unix_ms":0,"canary_version":0})";
  const MonitorState s = decode_monitor_state(old_state, "old record");
  EXPECT_FALSE(s.session_sums);
  ASSERT_EQ(s.etas.size(), 1u);
  EXPECT_EQ(s.etas[0].covered_units, 38u);
  EXPECT_EQ(s.etas[0].certified.successes, 600u);
  EXPECT_EQ(s.etas[0].certified.sessions, 40u);
  EXPECT_EQ(s.etas[0].certified.windows, 800u);
  EXPECT_EQ(encode_monitor_state(s).find("certified_squared"), std::string::npos);
  const MonitorReport r = report_of(kFp, "production", MonitorView{1, 1, 0, s});
  const Proportion& rate = r.etas[0].certificate_rate;
  EXPECT_EQ(rate.interval.kind, IntervalKind::kWilson);
  EXPECT_EQ(rate.lower, wilson_interval(600, 800).lower);
  EXPECT_EQ(rate.upper, wilson_interval(600, 800).upper);
}

// A real server's GetMonitor on 45 sessions of 10..18 windows that agree within the session:
// every window of every third session is certified, none of the others. The certificate rate
// carries the linearized session interval of the core on the sessions' counts, far wider than
// Wilson's over the windows, which the monitor reported before.
TEST(MonitorService, TheCertificateRateOfCorrelatedWindowsHasASessionInterval) {
  TempDir dir;
  ServerConfig config = testing::test_config(dir.path());
  config.monitor = quiet_config();
  config.monitor.quiet_seconds = 0.2;
  config.monitor.interval_seconds = 0.05;
  {
    std::unique_ptr<ResidualStore> store = open_sqlite_store(config.database);
    freeze_production(*store);
  }
  CalibrationServer server(config);
  Client op = testing::connect_insecure(server.port(), testing::kOperatorToken);
  Client vehicle = testing::connect_insecure(server.port(), testing::kVehicleToken);
  std::mt19937_64 rng(4);
  SessionRateSums expected;
  std::uint64_t windows = 0;
  for (int i = 0; i < 45; ++i) {
    const int n = 10 + i % 9;
    std::vector<ResidualRecord> records =
        session(name("veh", i), kFrozenAtMs / 1000.0 + 100.0 * i, 1, rng, n);
    const bool certified = i % 3 == 0;
    for (ResidualRecord& r : records) {
      r.plan_time_margin = certified ? 3.0 : -1.0;  // q̂ ≥ 0: certified, or never
      r.realized_certified_margin = r.plan_time_margin;
      r.realized_distance = r.realized_certified_margin + 0.1;
    }
    vehicle.submit_residuals(records);
    expected.add(certified ? n : 0, n);
    windows += n;
  }
  MonitorReport r;
  for (int attempt = 0; attempt < 200; ++attempt) {
    r = op.get_monitor(kFp, "production");
    if (r.units == 45) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(r.units, 45u);
  ASSERT_EQ(r.windows, windows);
  const WindowRate core = linearized_window_rate(expected);
  for (const MonitorEtaReport& e : r.etas) {
    const Proportion& rate = e.certificate_rate;
    EXPECT_EQ(rate.interval.kind, IntervalKind::kSessionLinearized) << "eta " << e.eta;
    EXPECT_EQ(rate.interval.sessions, 45u);
    EXPECT_EQ(rate.successes, core.rate.successes);
    EXPECT_EQ(rate.trials, windows);
    EXPECT_EQ(rate.lower, core.rate.lower);
    EXPECT_EQ(rate.upper, core.rate.upper);
    const clearcert::Proportion over_windows = wilson_interval(rate.successes, rate.trials);
    EXPECT_GT(rate.upper - rate.lower, 2.5 * (over_windows.upper - over_windows.lower));
    EXPECT_EQ(e.coverage.interval.kind, IntervalKind::kWilson);
  }
}

TEST(MonitorConfig, KeysAreValidated) {
  TempDir dir;
  auto load = [&](const std::string& extra) {
    return testing::load_config_text(dir, "c.db", extra);
  };
  const ServerConfig c = load("monitor:\n  aliases: [production]\n  delta: 0.05\n");
  EXPECT_EQ(c.monitor.aliases, std::vector<std::string>{"production"});
  EXPECT_EQ(c.monitor.delta, 0.05);
  for (const auto& [bad, field] : std::vector<std::pair<std::string, std::string>>{
           {"monitor:\n  delta: 1.5\n", "monitor.delta"},
           {"monitor:\n  delta: 0\n", "monitor.delta"},
           {"monitor:\n  jump_rate: 0\n", "monitor.jump_rate"},
           {"monitor:\n  rho: -1\n", "monitor.rho"},
           {"monitor:\n  quiet_seconds: -1\n", "monitor.quiet_seconds"},
           {"monitor:\n  aliases: [Prod!]\n", "monitor.aliases[0]"},
           {"monitor:\n  aliases: [canary]\n  canary_sessions: 10\n", "monitor.canary_sessions"}}) {
    try {
      load(bad);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const InvalidArgument& e) {
      EXPECT_EQ(e.field(), field) << bad;
    }
  }
}

// A real server: GetMonitor and WatchMonitor, their errors, the metrics, and the CLI.
TEST(MonitorService, ReportsStreamsAndExportsTheAlarm) {
  TempDir dir;
  ServerConfig config = testing::test_config(dir.path());
  config.monitor = quiet_config(/*canary_sessions=*/20);
  config.monitor.quiet_seconds = 0.2;
  config.monitor.interval_seconds = 0.05;
  config.metrics_listen = "127.0.0.1:0";
  {
    std::unique_ptr<ResidualStore> store = open_sqlite_store(config.database);
    freeze_production(*store);
  }
  CalibrationServer server(config);
  Client op = testing::connect_insecure(server.port(), testing::kOperatorToken);
  Client vehicle = testing::connect_insecure(server.port(), testing::kVehicleToken);
  auto code_of = [](auto&& call) {
    try {
      call();
      return StatusCode::kOk;
    } catch (const RpcError& e) {
      return e.code();
    }
  };
  EXPECT_EQ(code_of([&] { op.get_monitor(kFp, "canary"); }), StatusCode::kFailedPrecondition);
  EXPECT_EQ(code_of([&] { op.get_monitor("not hex", "production"); }),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(code_of([&] { vehicle.get_monitor(kFp, "production"); }),
            StatusCode::kPermissionDenied);

  std::mutex m;
  std::vector<MonitorReport> streamed;
  auto watch = op.watch_monitor(kFp, "production", [&](const MonitorReport& r) {
    std::lock_guard lock(m);
    streamed.push_back(r);
  });
  std::mt19937_64 rng(9);
  for (int i = 0; i < 60; ++i) {
    const std::vector<ResidualRecord> records =
        session(name("veh", i), kFrozenAtMs / 1000.0 + 100.0 * i, i < 10 ? 1 : 3, rng);
    vehicle.submit_residuals(records);
  }
  MonitorReport r;
  for (int attempt = 0; attempt < 200; ++attempt) {
    r = op.get_monitor(kFp, "production");
    if (r.units == 60 && r.canary_version > 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(r.units, 60u);
  EXPECT_TRUE(r.alarm);
  EXPECT_EQ(r.etas.size(), 2u);
  EXPECT_EQ(r.etas[0].coverage.trials, 60u);
  EXPECT_GT(r.canary_version, 1u);
  EXPECT_GE(r.max_martingale, 100.0);
  EXPECT_EQ(r.delta, 0.01);
  watch->cancel();
  watch->wait();
  {
    std::lock_guard lock(m);
    ASSERT_FALSE(streamed.empty());
    EXPECT_LE(streamed.front().units, streamed.back().units);
    for (std::size_t i = 1; i < streamed.size(); ++i) {
      EXPECT_GT(streamed[i].revision, streamed[i - 1].revision) << "a repeated report";
    }
  }
  const std::string metrics = clearcert::testing::http_get(server.metrics_port());
  const std::string labels = "{alias=\"production\",fingerprint=\"" + std::string(kFp) + "\"}";
  EXPECT_EQ(clearcert::testing::sample(metrics, "clearcert_coverage_alarm" + labels), 1.0)
      << metrics;
  EXPECT_EQ(clearcert::testing::sample(metrics, "clearcert_monitor_units" + labels), 60.0);
  // The store's statistics, read at start and every 15 s: version 1 at least, a file not empty.
  EXPECT_GE(clearcert::testing::sample(
                metrics, "clearcert_calibration_versions{fingerprint=\"" + std::string(kFp) + "\"}")
                .value_or(0),
            1.0);
  EXPECT_GT(clearcert::testing::sample(metrics, "clearcert_calibration_database_bytes").value_or(0),
            4096.0);
#ifdef CLEARCERT_CLI_BINARY
  const std::string out = (dir.path() / "monitor.txt").string();
  const std::string command =
      std::string(CLEARCERT_CLI_BINARY) +
      " calib --insecure --address 127.0.0.1:" + std::to_string(server.port()) + " --token " +
      testing::kOperatorToken + " monitor --fingerprint " + kFp +
      " --alias production --fail-on-alarm > " + out;
  const int status = std::system(command.c_str());
  EXPECT_EQ(WEXITSTATUS(status), 3) << testing::read_file(out);
  EXPECT_NE(testing::read_file(out).find("ALARM: raised after session"), std::string::npos)
      << testing::read_file(out);
  // --watch prints the report now and ends after --count reports.
  const std::string watched = (dir.path() / "watch.txt").string();
  const std::string watch_command = std::string(CLEARCERT_CLI_BINARY) +
                                    " calib --insecure --address 127.0.0.1:" +
                                    std::to_string(server.port()) + " --token " +
                                    testing::kOperatorToken + " monitor --fingerprint " + kFp +
                                    " --alias production --watch --count 1 > " + watched;
  EXPECT_EQ(WEXITSTATUS(std::system(watch_command.c_str())), 0);
  EXPECT_NE(testing::read_file(watched).find("sessions 60  windows 1200"), std::string::npos)
      << testing::read_file(watched);
#endif
}

}  // namespace
}  // namespace clearcert::calibration
