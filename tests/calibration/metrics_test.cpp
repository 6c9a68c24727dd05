// The calibration service's /metrics (docs/calibration-service.md, "Metrics"), scraped over
// HTTP on 127.0.0.1 from an in-process server and from the real binary: the values move as
// calls are served, and metrics_listen is validated like listen.
#include "metrics.hpp"

#include <gtest/gtest.h>

#include <csignal>
#include <fstream>

#include "clearcert/error.hpp"
#include "http_scrape.hpp"
#include "server_process.hpp"
#include "support.hpp"

namespace clearcert::calibration::testing {
namespace {

using clearcert::testing::http_get;
using clearcert::testing::sample;

constexpr const char* kFp = "a1b2c3d4e5f60718";
constexpr const char* kStat = "cvar0.30";
constexpr const char* kSubmitOk =
    "clearcert_calibration_rpc_seconds_count{code=\"OK\",method=\"SubmitResiduals\"}";
constexpr const char* kSubmitInvalid =
    "clearcert_calibration_rpc_seconds_count{code=\"INVALID_ARGUMENT\",method=\"SubmitResiduals\"}";

double value(int port, const std::string& series) {
  const std::optional<double> v = sample(http_get(port), series);
  return v.value_or(-1);
}

TEST(CalibrationMetrics, ScrapedValuesMoveWithTraffic) {
  TempDir dir;
  ServerConfig config = test_config(dir.path());
  config.metrics_listen = "127.0.0.1:0";
  CalibrationServer server(config);
  const int port = server.metrics_port();
  ASSERT_GT(port, 0);
  Client vehicle = connect_insecure(server.port(), kVehicleToken);
  Client op = connect_insecure(server.port(), kOperatorToken);

  EXPECT_EQ(value(port, "clearcert_calibration_residuals_stored_total"), 0);
  EXPECT_EQ(value(port, "clearcert_calibration_store_up"), 1);
  EXPECT_FALSE(sample(http_get(port), kSubmitOk));  // a {method, code} appears on first use

  const auto records = make_records(kFp, kStat, 6, 5, 3);
  vehicle.submit_residuals(records);
  EXPECT_EQ(value(port, "clearcert_calibration_residuals_stored_total"), 30);
  EXPECT_EQ(value(port, "clearcert_calibration_residual_duplicates_total"), 0);
  EXPECT_EQ(value(port, kSubmitOk), 1);

  vehicle.submit_residuals(records);  // a retry: all duplicates
  EXPECT_EQ(value(port, "clearcert_calibration_residuals_stored_total"), 30);
  EXPECT_EQ(value(port, "clearcert_calibration_residual_duplicates_total"), 30);
  EXPECT_EQ(value(port, kSubmitOk), 2);

  auto bad = make_records(kFp, kStat, 1, 1, 4);
  bad[0].session.clear();
  EXPECT_THROW(vehicle.submit_residuals(bad), RpcError);
  EXPECT_EQ(value(port, kSubmitInvalid), 1);
  EXPECT_EQ(value(port, "clearcert_calibration_residuals_stored_total"), 30);

  EXPECT_EQ(value(port, "clearcert_calibration_versions_frozen_total"), 0);
  op.freeze_version({kFp, kStat, {0.1}, AllSessions{}, "metrics"});
  EXPECT_EQ(value(port, "clearcert_calibration_versions_frozen_total"), 1);
  EXPECT_EQ(value(port,
                  "clearcert_calibration_rpc_seconds_count{code=\"OK\",method="
                  "\"FreezeVersion\"}"),
            1);
  // A vehicle token cannot freeze: the denial is counted under its code too.
  EXPECT_THROW(vehicle.freeze_version({kFp, kStat, {0.1}, AllSessions{}, ""}), RpcError);
  EXPECT_EQ(value(port,
                  "clearcert_calibration_rpc_seconds_count{code=\"PERMISSION_DENIED\","
                  "method=\"FreezeVersion\"}"),
            1);
  EXPECT_EQ(value(port, "clearcert_calibration_watch_streams"), 0);
}

TEST(CalibrationMetrics, CoverageSeriesFollowTheEtasOfTheAliasesVersion) {
  CalibrationMetrics metrics;
  const int port = metrics.serve("127.0.0.1:0");
  MonitorReport r;
  r.fingerprint = kFp;
  r.alias = "production";
  const auto report = [&](std::vector<double> etas, double coverage) {
    r.etas.clear();
    for (double eta : etas) {
      r.etas.push_back({});
      r.etas.back().eta = eta;
      r.etas.back().coverage.value = coverage;
    }
    metrics.monitor_updated(r);
  };
  const auto series = [&](const char* eta) {
    return std::string("clearcert_monitor_coverage{alias=\"production\",eta=\"") + eta +
           "\",fingerprint=\"" + kFp + "\"}";
  };
  report({0.1, 0.05}, 0.9);
  EXPECT_EQ(value(port, series("0.05")), 0.9);
  // The alias moved to a version frozen for 0.1 and 0.1000001: 0.05 had stayed at its last value,
  // and "%g" gave the two new ones one series.
  report({0.1, 0.1000001}, 0.8);
  const std::string text = http_get(port);
  EXPECT_EQ(sample(text, series("0.05")), std::nullopt) << text;
  EXPECT_EQ(sample(text, series("0.1")), 0.8);
  EXPECT_EQ(sample(text, series("0.1000001")), 0.8);
}

TEST(CalibrationMetrics, OffByDefault) {
  TestServer t;
  EXPECT_EQ(t.server->metrics_port(), 0);
}

std::string metrics_listen_error(const std::string& listen) {
  TempDir dir;
  std::ofstream(dir.path() / "c.yaml") << "listen: \"127.0.0.1:0\"\nmetrics_listen: \"" << listen
                                       << "\"\ndatabase: x.db\ninsecure: true\n";
  try {
    load_config(dir.path() / "c.yaml");
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "metrics_listen") << listen;
    return e.reason();
  }
  return "";
}

TEST(CalibrationMetrics, MetricsListenIsValidatedLikeListen) {
  EXPECT_EQ(metrics_listen_error("127.0.0.1:99999"), "port 99999 is out of range [0, 65535]");
  EXPECT_NE(metrics_listen_error("127.0.0.1"), "");
  EXPECT_NE(metrics_listen_error("unix:/tmp/metrics.sock"), "");
  EXPECT_EQ(metrics_listen_error("127.0.0.1:9464"), "");
  EXPECT_EQ(metrics_listen_error(""), "");
}

TEST(CalibrationMetrics, TheRealBinaryServesMetrics) {
  TempDir dir;
  ServerConfig config = test_config(dir.path());
  const int metrics_port = free_port();
  config.metrics_listen = "127.0.0.1:" + std::to_string(metrics_port);
  ServerProcess process(CLEARCERT_CALIBRATION_BINARY,
                        write_config(config, dir.path() / "calibration.yaml"), dir.path() / "port");
  Client vehicle = connect_insecure(process.port(), kVehicleToken);
  EXPECT_EQ(value(metrics_port, "clearcert_calibration_residuals_stored_total"), 0);
  vehicle.submit_residuals(make_records(kFp, kStat, 4, 2, 5));
  EXPECT_EQ(value(metrics_port, "clearcert_calibration_residuals_stored_total"), 8);
  EXPECT_EQ(value(metrics_port, kSubmitOk), 1);
  EXPECT_EQ(process.stop(SIGTERM), 0);
}

}  // namespace
}  // namespace clearcert::calibration::testing
