// The calibration service end to end: a real server on 127.0.0.1 (ephemeral port), a real
// SQLite file, the client library. q̂ is checked against the core's conformal_quantile over
// unit maxima computed here from the submitted records.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <numeric>
#include <sstream>

#include "clearcert/calibration/residuals_csv.hpp"
#include "clearcert/conformal.hpp"
#include "clearcert/rng.hpp"
#include "clearcert/session_rate.hpp"
#include "support.hpp"

namespace clearcert::calibration::testing {
namespace {

constexpr const char* kFp = "a1b2c3d4e5f60718";
constexpr const char* kStat = "cvar0.30";

// q̂ the core computes from the records of `sessions` (all when empty): unit score = max of
// m̂ − h_c over the session's windows.
double expected_q_hat(const std::vector<ResidualRecord>& records, double eta,
                      const std::vector<std::string>& sessions = {}) {
  std::map<std::string, double> unit_max;
  for (const ResidualRecord& r : records) {
    if (!sessions.empty() &&
        std::find(sessions.begin(), sessions.end(), r.session) == sessions.end()) {
      continue;
    }
    const double s = r.plan_time_margin - r.realized_certified_margin;
    auto [it, inserted] = unit_max.emplace(r.session, s);
    if (!inserted) it->second = std::max(it->second, s);
  }
  std::vector<double> scores;
  for (const auto& [session, score] : unit_max) scores.push_back(score);
  return conformal_quantile(scores, eta);
}

template <typename F>
RpcError expect_error(F&& f, StatusCode code) {
  try {
    f();
  } catch (const RpcError& e) {
    EXPECT_EQ(e.code(), code) << e.what();
    return e;
  }
  ADD_FAILURE() << "no error, expected " << status_code_name(code);
  return RpcError(StatusCode::kOk, "");
}

FreezeRequest freeze_all(std::vector<double> etas = {0.1, 0.05}) {
  return {kFp, kStat, std::move(etas), AllSessions{}, "test"};
}

TEST(CalibrationService, RoundTripQHatEqualsCoreConformalQuantile) {
  TestServer t;
  const auto records = make_records(kFp, kStat, 57, 3, 1);
  const SubmitResult r = t.vehicle.submit_residuals(records);
  EXPECT_EQ(r.stored, records.size());
  EXPECT_EQ(r.duplicates, 0u);
  const VersionInfo v = t.op.freeze_version(freeze_all());
  EXPECT_EQ(v.version, 1u);
  EXPECT_EQ(v.n, 57u);
  EXPECT_EQ(v.windows, 171u);
  for (double eta : {0.1, 0.05}) {
    const Calibration c = t.vehicle.get_calibration(kFp, kStat, eta, std::uint64_t{1});
    EXPECT_EQ(c.q_hat, expected_q_hat(records, eta)) << "eta " << eta;
    EXPECT_EQ(c.k, conformal_rank(57, eta));
    EXPECT_EQ(c.n, 57u);
    const Calibration latest = t.vehicle.get_calibration(kFp, "cvar0.3", eta, Latest{});
    EXPECT_EQ(latest.version, 1u);
    EXPECT_EQ(latest.q_hat, c.q_hat);
  }
  const VersionList list = t.op.list_versions(kFp, /*include_sessions=*/true);
  ASSERT_EQ(list.versions.size(), 1u);
  EXPECT_EQ(list.versions[0].sessions.size(), 57u);
  EXPECT_EQ(list.versions[0].sessions.front(), "s0000");
}

TEST(CalibrationService, ReplayCsvRoundTrip) {
  // The columns `clearcert replay` writes, in its order; fingerprint last.
  std::ostringstream csv;
  csv << "session,site,window,statistic,selected,native,m_hat,realized_hc,d_star,residual,"
         "fingerprint\n";
  const auto records = make_records(kFp, "nominal", 30, 2, 7);
  for (const ResidualRecord& r : records) {
    csv << r.session << "," << r.site << "," << r.window << ",nominal,3,4," << r.plan_time_margin
        << "," << r.realized_certified_margin << "," << r.realized_distance << ","
        << r.plan_time_margin - r.realized_certified_margin << "," << kFp << "\n";
  }
  std::istringstream in(csv.str());
  const std::vector<ResidualRecord> read = read_residuals_csv(in).records;
  ASSERT_EQ(read.size(), records.size());
  TestServer t;
  t.vehicle.submit_residuals(read);
  const VersionInfo v = t.op.freeze_version({kFp, "nominal", {0.1, 0.05}, AllSessions{}, ""});
  for (const Quantile& q : v.quantiles) EXPECT_EQ(q.q_hat, expected_q_hat(read, q.eta));
}

TEST(CalibrationService, ResubmissionIsAcknowledgedAndStoredOnce) {
  TestServer t;
  const auto records = make_records(kFp, kStat, 10, 5, 2);
  t.vehicle.submit_residuals(records);
  const SubmitResult again = t.vehicle.submit_residuals(records);
  EXPECT_EQ(again.stored, 0u);
  EXPECT_EQ(again.duplicates, records.size());
  EXPECT_EQ(t.rows(), 50);
  // "cvar0.3" is the same statistic as "cvar0.30": same key, stored once.
  auto renamed = records;
  for (auto& r : renamed) r.statistic = "cvar0.3";
  EXPECT_EQ(t.vehicle.submit_residuals(renamed).duplicates, records.size());
  EXPECT_EQ(t.rows(), 50);
}

TEST(CalibrationService, OneInvalidRecordRejectsTheWholeBatch) {
  TestServer t;
  auto records = make_records(kFp, kStat, 4, 5, 3);
  records[7].plan_time_margin = std::numeric_limits<double>::quiet_NaN();
  const RpcError e =
      expect_error([&] { t.vehicle.submit_residuals(records); }, StatusCode::kInvalidArgument);
  EXPECT_NE(e.message().find("records[7].plan_time_margin"), std::string::npos) << e.message();
  EXPECT_EQ(t.rows(), 0);
}

struct BadRecord {
  const char* name;
  void (*mutate)(ResidualRecord&);
  const char* field;
};

TEST(CalibrationService, BadRecordsReturnInvalidArgumentNamingTheFieldAndStoreNothing) {
  TestServer t;
  const BadRecord cases[] = {
      {"empty fingerprint", [](ResidualRecord& r) { r.fingerprint.clear(); },
       "records[2].fingerprint"},
      {"empty session", [](ResidualRecord& r) { r.session.clear(); }, "records[2].session"},
      {"empty vehicle", [](ResidualRecord& r) { r.vehicle.clear(); }, "records[2].vehicle"},
      {"unknown statistic", [](ResidualRecord& r) { r.statistic = "median"; },
       "records[2].statistic"},
      {"beta out of range", [](ResidualRecord& r) { r.statistic = "cvar1.5"; },
       "records[2].statistic"},
      {"beta with three decimals", [](ResidualRecord& r) { r.statistic = "cvar0.304"; },
       "records[2].statistic"},
      {"inf realized h_c",
       [](ResidualRecord& r) {
         r.realized_certified_margin = std::numeric_limits<double>::infinity();
       },
       "records[2].realized_certified_margin"},
      {"NaN d*", [](ResidualRecord& r) { r.realized_distance = std::nan(""); },
       "records[2].realized_distance"},
      {"-inf plan time",
       [](ResidualRecord& r) { r.plan_time = -std::numeric_limits<double>::infinity(); },
       "records[2].plan_time"},
      {"session with a space", [](ResidualRecord& r) { r.session = "a b"; }, "records[2].session"},
  };
  for (const BadRecord& c : cases) {
    auto records = make_records(kFp, kStat, 1, 4, 4);
    c.mutate(records[2]);
    const RpcError e =
        expect_error([&] { t.vehicle.submit_residuals(records); }, StatusCode::kInvalidArgument);
    EXPECT_NE(e.message().find(c.field), std::string::npos) << c.name << ": " << e.message();
  }
  expect_error([&] { t.vehicle.submit_residuals({}); }, StatusCode::kInvalidArgument);
  EXPECT_EQ(t.rows(), 0);
}

TEST(CalibrationService, OversizedBatchesAndMessagesAreRejectedAndStoreNothing) {
  TempDir dir;
  ServerConfig config = test_config(dir.path());
  config.max_batch_records = 1000;
  config.max_message_bytes = 256 * 1024;
  CalibrationServer server(config);
  Client vehicle = connect_insecure(server.port(), kVehicleToken);
  const RpcError batch =
      expect_error([&] { vehicle.submit_residuals(make_records(kFp, kStat, 1001, 1, 5)); },
                   StatusCode::kInvalidArgument);
  EXPECT_NE(batch.message().find("records"), std::string::npos);
  // 900 records of long tags: within the batch limit, over 256 KiB.
  auto big = make_records(kFp, kStat, 900, 1, 6);
  for (auto& r : big)
    r.vehicle = std::string(120, 'v'), r.site = std::string(120, 'x'),
    r.city = std::string(120, 'y');
  expect_error([&] { vehicle.submit_residuals(big); }, StatusCode::kResourceExhausted);
  EXPECT_EQ(sql_int(config.database, "SELECT count(*) FROM residuals"), 0);
  EXPECT_EQ(vehicle.submit_residuals(make_records(kFp, kStat, 100, 1, 5)).stored, 100u);
}

TEST(CalibrationService, BadFreezeGetAndAliasRequests) {
  TestServer t;
  t.vehicle.submit_residuals(make_records(kFp, kStat, 20, 2, 8));
  auto freeze_error = [&](FreezeRequest r, StatusCode code, const char* field) {
    const RpcError e = expect_error([&] { t.op.freeze_version(r); }, code);
    EXPECT_NE(e.message().find(field), std::string::npos) << e.message();
  };
  freeze_error(freeze_all({0.0}), StatusCode::kInvalidArgument, "etas[0]");
  freeze_error(freeze_all({0.1, 1.0}), StatusCode::kInvalidArgument, "etas[1]");
  freeze_error(freeze_all({std::nan("")}), StatusCode::kInvalidArgument, "etas[0]");
  freeze_error(freeze_all({0.1, 0.1}), StatusCode::kInvalidArgument, "etas[1]");
  freeze_error(freeze_all({}), StatusCode::kInvalidArgument, "etas");
  freeze_error({kFp, "mean", {0.1}, AllSessions{}, ""}, StatusCode::kInvalidArgument, "statistic");
  freeze_error({"", kStat, {0.1}, AllSessions{}, ""}, StatusCode::kInvalidArgument, "fingerprint");
  freeze_error({kFp, kStat, {0.1}, SessionList{{"s0001", "nope"}}, ""},
               StatusCode::kInvalidArgument, "selection.sessions[1]");
  freeze_error({kFp, kStat, {0.1}, TagSelection{"country", "x"}, ""}, StatusCode::kInvalidArgument,
               "selection.tag.key");
  freeze_error({kFp, kStat, {0.1}, TimeRange{5, 1}, ""}, StatusCode::kInvalidArgument,
               "selection.time_range.end");
  freeze_error({kFp, "nominal", {0.1}, AllSessions{}, ""}, StatusCode::kFailedPrecondition,
               "no residuals");
  EXPECT_EQ(t.versions(), 0);

  t.op.freeze_version(freeze_all());
  expect_error([&] { t.vehicle.get_calibration(kFp, kStat, 0.1, std::uint64_t{9}); },
               StatusCode::kNotFound);
  expect_error([&] { t.vehicle.get_calibration(kFp, kStat, 0.1, AliasName{"production"}); },
               StatusCode::kNotFound);
  expect_error([&] { t.vehicle.get_calibration(kFp, kStat, 0.2, std::uint64_t{1}); },
               StatusCode::kNotFound);
  // η in shortest round-trip form: with six decimals this read "eta 0.100000 (it has 0.100000)".
  EXPECT_EQ(
      expect_error([&] { t.vehicle.get_calibration(kFp, kStat, 0.1000001, std::uint64_t{1}); },
                   StatusCode::kNotFound)
          .message(),
      "version 1 has no q_hat for eta 0.1000001 (it has 0.1, 0.05)");
  expect_error([&] { t.vehicle.get_calibration(kFp, "nominal", 0.1, std::uint64_t{1}); },
               StatusCode::kNotFound);
  expect_error([&] { t.vehicle.get_calibration(kFp, kStat, 1.5, std::uint64_t{1}); },
               StatusCode::kInvalidArgument);
  expect_error([&] { t.vehicle.get_calibration(kFp, "cvarx", 0.1, std::uint64_t{1}); },
               StatusCode::kInvalidArgument);
  expect_error([&] { t.op.set_alias(kFp, "production", 2); }, StatusCode::kNotFound);
  expect_error([&] { t.op.set_alias(kFp, "latest", 1); }, StatusCode::kInvalidArgument);
  expect_error([&] { t.op.set_alias(kFp, "Prod uction", 1); }, StatusCode::kInvalidArgument);
  EXPECT_EQ(sql_int(t.config.database, "SELECT count(*) FROM aliases"), 0);
  EXPECT_EQ(t.versions(), 1);
}

TEST(CalibrationService, NewResidualsNeverChangeAnExistingVersion) {
  TestServer t;
  const auto first = make_records(kFp, kStat, 30, 2, 9);
  t.vehicle.submit_residuals(first);
  t.op.freeze_version(freeze_all());
  const double q1 = t.vehicle.get_calibration(kFp, kStat, 0.1, std::uint64_t{1}).q_hat;
  // Much larger residuals for new sessions: they would move q̂ if they leaked into version 1.
  auto later = make_records(kFp, kStat, 30, 2, 10, "late");
  for (auto& r : later) r.realized_certified_margin -= 10;
  t.vehicle.submit_residuals(later);
  EXPECT_EQ(t.vehicle.get_calibration(kFp, kStat, 0.1, std::uint64_t{1}).q_hat, q1);
  const VersionInfo v2 = t.op.freeze_version(freeze_all());
  EXPECT_EQ(v2.version, 2u);
  EXPECT_EQ(v2.n, 60u);
  EXPECT_GT(t.vehicle.get_calibration(kFp, kStat, 0.1, std::uint64_t{2}).q_hat, q1 + 5);
  EXPECT_EQ(t.vehicle.get_calibration(kFp, kStat, 0.1, std::uint64_t{1}).q_hat, q1);
  // The database refuses to change a version even when asked directly.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(t.config.database.c_str(), &db), SQLITE_OK);
  EXPECT_NE(sqlite3_exec(db, "UPDATE version_quantiles SET q_hat = 0", nullptr, nullptr, nullptr),
            SQLITE_OK);
  EXPECT_NE(sqlite3_exec(db, "DELETE FROM versions", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  // A second server on the same file has no cached versions: it reads version 1 afresh.
  CalibrationServer fresh(t.config);
  EXPECT_EQ(connect_insecure(fresh.port(), kVehicleToken)
                .get_calibration(kFp, kStat, 0.1, std::uint64_t{1})
                .q_hat,
            q1);
}

TEST(CalibrationService, AliasesMoveAndRollBack) {
  TestServer t;
  t.vehicle.submit_residuals(make_records(kFp, kStat, 20, 1, 11));
  const VersionInfo v1 = t.op.freeze_version(freeze_all());
  t.vehicle.submit_residuals(make_records(kFp, kStat, 40, 1, 12, "b"));
  const VersionInfo v2 = t.op.freeze_version(freeze_all());
  ASSERT_NE(v1.quantiles[0].q_hat, v2.quantiles[0].q_hat);
  EXPECT_EQ(t.op.set_alias(kFp, "production", 1), std::nullopt);
  EXPECT_EQ(t.op.set_alias(kFp, "canary", 2), std::nullopt);
  EXPECT_EQ(t.vehicle.get_calibration(kFp, kStat, 0.1, AliasName{"canary"}).version, 2u);
  EXPECT_EQ(t.op.set_alias(kFp, "production", 2), 1u);  // promote
  EXPECT_EQ(t.vehicle.get_calibration(kFp, kStat, 0.1, AliasName{"production"}).q_hat,
            v2.quantiles[0].q_hat);
  EXPECT_EQ(t.op.set_alias(kFp, "production", 1), 2u);  // roll back
  const Calibration back = t.vehicle.get_calibration(kFp, kStat, 0.1, AliasName{"production"});
  EXPECT_EQ(back.version, 1u);
  EXPECT_EQ(back.q_hat, v1.quantiles[0].q_hat);
  const VersionList list = t.vehicle.list_versions(kFp);
  EXPECT_EQ(list.versions.size(), 2u);
  ASSERT_EQ(list.aliases.size(), 2u);
  EXPECT_EQ(list.aliases[0], (std::pair<std::string, std::uint64_t>{"canary", 2}));
  EXPECT_EQ(list.aliases[1], (std::pair<std::string, std::uint64_t>{"production", 1}));
  EXPECT_EQ(sql_int(t.config.database, "SELECT count(*) FROM alias_history"), 4);
}

TEST(CalibrationService, WatchDeliversTheCurrentVersionThenEachChangeWithin100ms) {
  TestServer t;
  t.vehicle.submit_residuals(make_records(kFp, kStat, 20, 1, 13));
  t.op.freeze_version(freeze_all());
  t.op.freeze_version(freeze_all());
  t.op.set_alias(kFp, "production", 1);

  std::mutex m;
  std::condition_variable cv;
  std::vector<std::pair<std::uint64_t, std::chrono::steady_clock::time_point>> seen;
  std::atomic<int> ended{-1};
  auto watch = t.vehicle.watch_calibration(
      kFp, "production",
      [&](const VersionInfo& v) {
        std::lock_guard lock(m);
        seen.emplace_back(v.version, std::chrono::steady_clock::now());
        cv.notify_all();
      },
      [&](StatusCode code, const std::string&) { ended = static_cast<int>(code); });
  auto wait_for = [&](std::size_t count) {
    std::unique_lock lock(m);
    return cv.wait_for(lock, std::chrono::seconds(5), [&] { return seen.size() >= count; });
  };
  ASSERT_TRUE(wait_for(1));
  EXPECT_EQ(seen[0].first, 1u);
  for (std::uint64_t target : {2u, 1u, 2u}) {
    const std::size_t before = seen.size();
    t.op.set_alias(kFp, "production", target);
    const auto changed = std::chrono::steady_clock::now();
    ASSERT_TRUE(wait_for(before + 1));
    std::lock_guard lock(m);
    EXPECT_EQ(seen.back().first, target);
    EXPECT_LE(seen.back().second - changed, std::chrono::milliseconds(100));
  }
  // Another fingerprint's change is not this stream's business.
  t.vehicle.submit_residuals(make_records("ffff000011112222", kStat, 5, 1, 14));
  t.op.freeze_version({"ffff000011112222", kStat, {0.1}, AllSessions{}, ""});
  t.op.set_alias("ffff000011112222", "production", 1);
  watch->cancel();
  watch->wait();
  EXPECT_EQ(ended.load(), static_cast<int>(StatusCode::kCancelled));
  EXPECT_EQ(seen.size(), 4u);
}

TEST(CalibrationService, FingerprintsArePartitioned) {
  TestServer t;
  const std::string other = "0011223344556677";
  t.vehicle.submit_residuals(make_records(kFp, kStat, 20, 1, 15));
  t.op.freeze_version(freeze_all());
  t.op.freeze_version(freeze_all());
  // The other fingerprint sees none of it: nothing to freeze, no versions, no aliases.
  expect_error(
      [&] {
        t.op.freeze_version({other, kStat, {0.1}, AllSessions{}, ""});
      },
      StatusCode::kFailedPrecondition);
  EXPECT_TRUE(t.vehicle.list_versions(other).versions.empty());
  expect_error([&] { t.vehicle.get_calibration(other, kStat, 0.1, std::uint64_t{1}); },
               StatusCode::kNotFound);
  expect_error([&] { t.op.set_alias(other, "production", 1); }, StatusCode::kNotFound);
  // Its own residuals (same session ids) give its own versions, numbered from 1.
  const auto mine = make_records(other, kStat, 10, 1, 16);
  t.vehicle.submit_residuals(mine);
  const VersionInfo v = t.op.freeze_version({other, kStat, {0.1}, AllSessions{}, ""});
  EXPECT_EQ(v.version, 1u);
  EXPECT_EQ(v.n, 10u);
  EXPECT_EQ(v.quantiles[0].q_hat, expected_q_hat(mine, 0.1));
}

TEST(CalibrationService, SessionSelections) {
  TestServer t;
  const auto records = make_records(kFp, kStat, 40, 2, 17);
  t.vehicle.submit_residuals(records);
  const VersionInfo by_site =
      t.op.freeze_version({kFp, kStat, {0.1}, TagSelection{"site", "DR_CHN_Merging_ZS"}, ""});
  EXPECT_EQ(by_site.n, 20u);
  std::vector<std::string> odd;
  for (int s = 1; s < 40; s += 2) odd.push_back(records[2 * s].session);
  EXPECT_EQ(by_site.quantiles[0].q_hat, expected_q_hat(records, 0.1, odd));
  const VersionInfo by_city =
      t.op.freeze_version({kFp, kStat, {0.1}, TagSelection{"city", "Zhangshan"}, ""});
  EXPECT_EQ(by_city.quantiles[0].q_hat, by_site.quantiles[0].q_hat);
  // Sessions s0010..s0019: plan times 10000 .. 19001.
  const VersionInfo by_time = t.op.freeze_version({kFp, kStat, {0.1}, TimeRange{10000, 19002}, ""});
  EXPECT_EQ(by_time.n, 10u);
  const VersionInfo by_list =
      t.op.freeze_version({kFp, kStat, {0.1}, SessionList{{"s0003", "s0001"}}, ""});
  EXPECT_EQ(by_list.n, 2u);
  const VersionList list = t.op.list_versions(kFp, true);
  EXPECT_EQ(list.versions[3].sessions, (std::vector<std::string>{"s0001", "s0003"}));
  EXPECT_EQ(list.versions[3].selection, "sessions(2)");
}

TEST(CalibrationService, EvaluateVersionOnHeldOutSessions) {
  TestServer t;
  const auto records = make_records(kFp, kStat, 60, 3, 18);
  t.vehicle.submit_residuals(records);
  std::vector<std::string> calibration, held_out;
  for (int s = 0; s < 60; ++s) (s < 30 ? calibration : held_out).push_back(records[3 * s].session);
  t.op.freeze_version({kFp, kStat, {0.1}, SessionList{calibration}, ""});
  const double rho = 0.2;
  const HeldOutMetrics m = t.op.evaluate_version({kFp, 1, 0.1, rho, SessionList{held_out}, false});
  // The core's metrics over the same windows.
  std::vector<TestWindow> windows;
  for (const ResidualRecord& r : records) {
    const auto it = std::find(held_out.begin(), held_out.end(), r.session);
    if (it != held_out.end()) {
      windows.push_back({static_cast<std::size_t>(it - held_out.begin()), r.plan_time_margin,
                         r.realized_distance});
    }
  }
  const CertificateMetrics expected =
      evaluate_certificates(windows, expected_q_hat(records, 0.1, calibration), rho);
  EXPECT_EQ(m.units, 30u);
  EXPECT_EQ(m.windows, 90u);
  EXPECT_EQ(m.coverage.successes, expected.coverage.successes);
  EXPECT_EQ(m.coverage.lower, expected.coverage.lower);
  EXPECT_EQ(m.certificate_rate.successes, expected.certificate_rate.successes);
  EXPECT_EQ(m.false_certification.successes, expected.false_certification.successes);
  EXPECT_EQ(m.false_certification.upper, expected.false_certification.upper);
  // Overlap with the calibration set is refused, unless asked to drop it.
  const RpcError e = expect_error(
      [&] {
        t.op.evaluate_version({kFp, 1, 0.1, rho, AllSessions{}, false});
      },
      StatusCode::kInvalidArgument);
  EXPECT_NE(e.message().find("calibration set"), std::string::npos);
  const HeldOutMetrics rest = t.op.evaluate_version({kFp, 1, 0.1, rho, AllSessions{}, true});
  EXPECT_EQ(rest.coverage.successes, m.coverage.successes);
  EXPECT_EQ(rest.units, 30u);
  expect_error(
      [&] {
        t.op.evaluate_version({kFp, 1, 0.1, -1, SessionList{held_out}, false});
      },
      StatusCode::kInvalidArgument);
  expect_error(
      [&] {
        t.op.evaluate_version({kFp, 7, 0.1, 0, SessionList{held_out}, false});
      },
      StatusCode::kNotFound);
}

// 40 held-out sessions of 5..17 windows (434) whose windows agree: every window of every third
// session is certified (m̂ = 4 ≥ q̂ + ρ), no window of the others (m̂ = 0.1 < q̂). The windows carry
// the information of 40 trials, not of 434: the certificate rate's interval is the session
// bootstrap, equal to the core's window_rate on the sessions' counts (in name order) with the
// documented resamples and seed, and far wider than Wilson's over the windows, which the
// service gave before. Coverage and false certification keep Wilson's over the sessions.
TEST(CalibrationService, EvaluateVersionGivesTheSessionBootstrapOfManyCorrelatedWindows) {
  TestServer t;
  const auto calibration_records = make_records(kFp, kStat, 30, 3, 21, "cal");
  t.vehicle.submit_residuals(calibration_records);
  t.op.freeze_version({kFp, kStat, {0.1}, AllSessions{}, ""});
  const double q_hat = expected_q_hat(calibration_records, 0.1);
  ASSERT_LT(q_hat, 1.0);
  ASSERT_GT(q_hat, 0.1);
  std::vector<ResidualRecord> held_out;
  std::vector<std::size_t> certified, windows;  // per session, in name order
  for (int s = 0; s < 40; ++s) {
    const int n = 5 + s % 13;
    const bool all = s % 3 == 0;
    for (int w = 0; w < n; ++w) {
      ResidualRecord r = calibration_records[0];
      char id[16];
      std::snprintf(id, sizeof id, "test%02d", s);
      r.session = id;
      r.window = static_cast<std::uint32_t>(w);
      r.plan_time_margin = all ? 4.0 : 0.1;
      r.realized_certified_margin = r.plan_time_margin - 0.05;
      r.realized_distance = r.realized_certified_margin + 0.1;
      held_out.push_back(r);
    }
    certified.push_back(all ? n : 0);
    windows.push_back(n);
  }
  t.vehicle.submit_residuals(held_out);
  const HeldOutMetrics m = t.op.evaluate_version({kFp, 1, 0.1, 0.0, AllSessions{}, true});
  ASSERT_EQ(m.units, 40u);
  const std::size_t total = std::accumulate(windows.begin(), windows.end(), std::size_t{0});
  ASSERT_EQ(total, 434u);
  ASSERT_EQ(m.windows, total);
  const WindowRate expected =
      window_rate(certified, windows, 2000, stable_hash("clearcert.v1.EvaluateVersion"));
  const Proportion& rate = m.certificate_rate;
  EXPECT_EQ(rate.interval.kind, IntervalKind::kSessionBootstrap);
  EXPECT_EQ(rate.interval.sessions, 40u);
  EXPECT_EQ(rate.interval.resamples, 2000u);
  EXPECT_EQ(rate.successes, expected.rate.successes);
  EXPECT_EQ(rate.trials, total);
  EXPECT_EQ(rate.value, expected.rate.value);
  EXPECT_EQ(rate.lower, expected.rate.lower);
  EXPECT_EQ(rate.upper, expected.rate.upper);
  const clearcert::Proportion over_windows = wilson_interval(rate.successes, rate.trials);
  EXPECT_GT(rate.upper - rate.lower, 2.5 * (over_windows.upper - over_windows.lower));
  EXPECT_LT(rate.lower, over_windows.lower);
  EXPECT_GT(rate.upper, over_windows.upper);
  for (const Proportion* p : {&m.coverage, &m.false_certification}) {
    EXPECT_EQ(p->interval.kind, IntervalKind::kWilson);
    EXPECT_EQ(p->interval.sessions, 40u);
    EXPECT_EQ(p->lower, wilson_interval(p->successes, 40).lower);
  }
  // The same request, the same interval.
  const HeldOutMetrics again = t.op.evaluate_version({kFp, 1, 0.1, 0.0, AllSessions{}, true});
  EXPECT_EQ(again.certificate_rate.lower, rate.lower);
  EXPECT_EQ(again.certificate_rate.upper, rate.upper);
  // No window certified (ρ too large): Wilson's over the 40 sessions, not over 434 windows.
  const HeldOutMetrics none = t.op.evaluate_version({kFp, 1, 0.1, 10.0, AllSessions{}, true});
  EXPECT_EQ(none.certificate_rate.successes, 0u);
  EXPECT_EQ(none.certificate_rate.interval.kind, IntervalKind::kWilsonOverSessions);
  EXPECT_EQ(none.certificate_rate.upper, wilson_interval(0, 40).upper);
}

TEST(CalibrationService, TokensAndRoles) {
  TestServer t;
  const auto records = make_records(kFp, kStat, 5, 1, 19);
  Client anonymous = connect_insecure(t.server->port(), "");
  Client wrong = connect_insecure(t.server->port(), "not-a-token");
  expect_error([&] { anonymous.submit_residuals(records); }, StatusCode::kUnauthenticated);
  expect_error([&] { wrong.submit_residuals(records); }, StatusCode::kUnauthenticated);
  expect_error([&] { anonymous.list_versions(kFp); }, StatusCode::kUnauthenticated);
  EXPECT_EQ(t.rows(), 0);
  t.vehicle.submit_residuals(records);
  expect_error([&] { t.vehicle.freeze_version(freeze_all()); }, StatusCode::kPermissionDenied);
  EXPECT_EQ(t.versions(), 0);
  t.op.freeze_version(freeze_all());
  expect_error([&] { t.vehicle.set_alias(kFp, "production", 1); }, StatusCode::kPermissionDenied);
  expect_error(
      [&] {
        t.vehicle.evaluate_version({kFp, 1, 0.1, 0, AllSessions{}, true});
      },
      StatusCode::kPermissionDenied);
  EXPECT_EQ(t.vehicle.get_calibration(kFp, kStat, 0.1, Latest{}).version, 1u);
  EXPECT_EQ(t.op.submit_residuals(records).duplicates, 5u);  // operators may do what vehicles do
}

}  // namespace
}  // namespace clearcert::calibration::testing
