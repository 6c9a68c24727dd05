// The evaluator's /metrics (docs/evaluator.md, "Metrics"), scraped over HTTP on 127.0.0.1
// while real DDS queries flow: readiness goes 0 → 1 when the calibration arrives, and the query
// and certificate counters follow the certificates the planner receives. Once in-process with
// a real calibration server, once through the real binary.
#include <gtest/gtest.h>

#include <fstream>
#include <thread>

#include "clearcert/error.hpp"
#include "clearcert/evaluator/pipeline.hpp"
#include "clearcert/evaluator/service.hpp"
#include "harness.hpp"
#include "http_scrape.hpp"
#include "synthetic_query.hpp"

namespace clearcert::evaluator {
namespace {

using clearcert::testing::http_get;
using clearcert::testing::sample;
using testing::CalibrationService;
using testing::Planner;
using testing::TempDir;

double value(int port, const std::string& series) {
  return sample(http_get(port), series).value_or(-1);
}

std::string certificates_of(const char* status) {
  return std::string("clearcert_certificates_total{statistic=\"nominal\",status=\"") + status +
         "\"}";
}

// One pipeline (nominal) for one configured planner.
EvaluatorConfig one_pipeline(const std::filesystem::path& dir, int calibration_port,
                             const std::string& planner) {
  EvaluatorConfig config = testing::test_config(dir, calibration_port);
  config.pipeline.statistics = {{StatisticKind::kNominal, 1.0}};
  config.planners = {planner};
  config.metrics_listen = "127.0.0.1:0";
  return config;
}

std::vector<calibration::ResidualRecord> records_for(const Pipeline& p, int sessions) {
  std::vector<calibration::ResidualRecord> out;
  for (int s = 0; s < sessions; ++s) {
    calibration::ResidualRecord r;
    r.fingerprint = p.fingerprint;
    r.statistic = p.statistic_name;
    r.vehicle = "fleet";
    r.session = "calib#" + std::to_string(s);
    r.plan_time_margin = 1.0 + 0.1 * s;
    r.realized_certified_margin = 1.0 - 0.05 * (s % 7);
    r.realized_distance = 2.0;
    out.push_back(r);
  }
  return out;
}

// A version of `p` frozen from 19 sessions, and production pointed at it; its number.
std::uint64_t freeze_production(const CalibrationService& server, const Pipeline& p) {
  auto op = server.operator_client();
  op.submit_residuals(records_for(p, 19));
  const auto v =
      op.freeze_version({p.fingerprint, p.statistic_name, {0.10}, calibration::AllSessions{}, ""});
  op.set_alias(p.fingerprint, "production", v.version);
  return v.version;
}

bool wait_for(int port, const std::string& series, double expected) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < deadline) {
    if (value(port, series) == expected) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

TEST(EvaluatorMetrics, ReadinessAndCountersFollowCalibrationAndQueries) {
  TempDir dir;
  CalibrationService server(dir.path / "calibration.sqlite");
  const QueryData q = synthetic_query(21, {6, 21, 4, 16});
  EvaluatorService service(one_pipeline(dir.path, server.port(), q.planner));
  const int port = service.metrics_port();
  ASSERT_GT(port, 0);
  const Pipeline nominal = service.pipelines_of(q.planner).at(0);
  const std::string version_series = "clearcert_calibration_version{fingerprint=\"" +
                                     nominal.fingerprint + "\",statistic=\"nominal\"}";

  EXPECT_EQ(value(port, "clearcert_evaluator_ready"), 0);  // no calibration yet
  EXPECT_FALSE(service.ready());
  EXPECT_EQ(value(port, version_series), 0);
  EXPECT_EQ(value(port, "clearcert_queries_total"), 0);
  EXPECT_EQ(value(port, "clearcert_spool_oldest_unshipped_age_seconds"), 0);  // nothing waits

  Planner planner(testing::test_dds_settings());
  ASSERT_TRUE(planner.wait_matched());
  planner.publish(to_message(q));
  ASSERT_EQ(planner.certificates(1).at(0).status(), v2::NO_CALIBRATION);
  EXPECT_TRUE(wait_for(port, "clearcert_queries_total", 1));
  EXPECT_TRUE(wait_for(port, certificates_of("no_calibration"), 1));
  EXPECT_TRUE(wait_for(port, "clearcert_query_compute_seconds_count", 1));

  const std::uint64_t version = freeze_production(server, nominal);
  ASSERT_TRUE(wait_for(port, "clearcert_evaluator_ready", 1));
  EXPECT_TRUE(service.ready());
  EXPECT_EQ(value(port, version_series), static_cast<double>(version));
  const double age = value(port, "clearcert_calibration_age_seconds{fingerprint=\"" +
                                     nominal.fingerprint + "\",statistic=\"nominal\"}");
  EXPECT_GE(age, 0);
  EXPECT_LT(age, 60);

  QueryData next = q;
  next.window = 1;
  planner.publish(to_message(next));
  const v2::Certificate c = planner.certificates(2).at(1);
  ASSERT_EQ(c.status(), v2::OK) << c.reason();
  EXPECT_TRUE(wait_for(port, "clearcert_queries_total", 2));
  EXPECT_TRUE(wait_for(port, certificates_of(c.certified() ? "certified" : "not_certified"), 1));
  EXPECT_TRUE(wait_for(port, "clearcert_query_compute_seconds_count", 2));

  QueryData bad = q;
  bad.window = 2;
  bad.statistic = "bogus";
  planner.publish(to_message(bad));
  ASSERT_EQ(planner.certificates(3).at(2).status(), v2::INVALID_QUERY);
  EXPECT_TRUE(wait_for(port, "clearcert_queries_rejected_total", 1));
  // The echoed bad statistic is counted as "other": a planner cannot grow the label set.
  EXPECT_EQ(value(port,
                  "clearcert_certificates_total{statistic=\"other\",status=\"invalid_"
                  "query\"}"),
            1);
}

TEST(EvaluatorMetrics, AnEvaluatorWhoseIdentitiesWereReleasedForIdlenessStaysReady) {
  TempDir dir;
  CalibrationService server(dir.path / "calibration.sqlite");
  const QueryData q = synthetic_query(22, {6, 21, 4, 16});
  EvaluatorConfig config = one_pipeline(dir.path, server.port(), q.planner);
  config.planners.clear();  // served from its first query, released 3 s after its last
  config.limits.planner_idle_seconds = 3;
  EvaluatorService service(config);
  const int port = service.metrics_port();
  const Pipeline nominal = service.pipelines_of(q.planner).at(0);
  freeze_production(server, nominal);
  ASSERT_TRUE(wait_for(port, "clearcert_evaluator_ready", 1));
  const std::string usable = "clearcert_calibration_usable{fingerprint=\"" + nominal.fingerprint +
                             "\",statistic=\"nominal\"}";
  // Released: its pipeline is gone from the metrics. A parked vehicle's evaluator went not
  // ready here, which the shipped alert reads as a pipeline without calibration.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (value(port, usable) == 1 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_NE(value(port, usable), 1);
  EXPECT_EQ(value(port, "clearcert_evaluator_ready"), 1);
  EXPECT_TRUE(service.ready());
}

TEST(EvaluatorMetrics, MetricsListenIsValidated) {
  TempDir dir;
  EvaluatorConfig config = testing::test_config(dir.path);
  for (const char* bad : {"127.0.0.1:99999", "127.0.0.1", "127.0.0.1:x"}) {
    config.metrics_listen = bad;
    try {
      validate(config);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const InvalidArgument& e) {
      EXPECT_EQ(e.field(), "config.metrics_listen") << bad;
    }
  }
  config.metrics_listen = "127.0.0.1:0";
  EXPECT_NO_THROW(validate(config));
}

TEST(EvaluatorMetrics, TheRealBinaryServesMetrics) {
  TempDir dir;
  EvaluatorConfig config = testing::test_config(dir.path);
  config.metrics_listen = "127.0.0.1:0";
  const auto yaml = testing::write_evaluator_yaml(dir.path, config);
  const auto port_file = dir.path / "metrics-port";
  testing::Process evaluator({CLEARCERT_EVALUATOR_BIN, "--config", yaml.string(),
                              "--metrics-port-file", port_file.string()},
                             dir.path / "evaluator.log");
  ASSERT_TRUE(evaluator.wait_for_line("ready", std::chrono::seconds(20)));
  int port = 0;
  std::ifstream(port_file) >> port;
  ASSERT_GT(port, 0);
  EXPECT_EQ(value(port, "clearcert_queries_total"), 0);
  EXPECT_EQ(value(port, "clearcert_evaluator_ready"), 0);  // calibration disabled

  Planner planner(testing::test_dds_settings());
  ASSERT_TRUE(planner.wait_matched());
  planner.publish(to_message(synthetic_query(22, {6, 21, 4, 16})));
  ASSERT_EQ(planner.certificates(3).size(), 3u);
  EXPECT_TRUE(wait_for(port, "clearcert_queries_total", 1));
  EXPECT_EQ(value(port,
                  "clearcert_certificates_total{statistic=\"cvar0.30\",status=\"no_"
                  "calibration\"}"),
            1);
}

}  // namespace
}  // namespace clearcert::evaluator
