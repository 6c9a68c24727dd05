// The real clearcert-evaluator binary in its own process: DDS across processes, and the
// spool's durability under kill -9.
#include <gtest/gtest.h>

#include <thread>

#include "clearcert/evaluation.hpp"
#include "clearcert/evaluator/pipeline.hpp"
#include "clearcert/evaluator/spool.hpp"
#include "harness.hpp"
#include "synthetic_query.hpp"

namespace clearcert::evaluator {
namespace {

using testing::CalibrationService;
using testing::Planner;
using testing::Process;
using testing::TempDir;

Process start_evaluator(const TempDir& dir, const EvaluatorConfig& config, const char* log) {
  const auto yaml = testing::write_evaluator_yaml(dir.path, config);
  Process p({CLEARCERT_EVALUATOR_BIN, "--config", yaml.string()}, dir.path / log);
  EXPECT_TRUE(p.wait_for_line("ready", std::chrono::seconds(20)));
  return p;
}

TEST(EvaluatorProcess, CertificatesAcrossProcessesEqualTheCoreLibrarys) {
  TempDir dir;
  const EvaluatorConfig config = testing::test_config(dir.path);
  Process evaluator = start_evaluator(dir, config, "evaluator.log");
  Planner planner(testing::test_dds_settings());
  ASSERT_TRUE(planner.wait_matched());

  const QueryData q = synthetic_query(11);
  planner.publish(to_message(q));
  const auto certificates = planner.certificates(3);
  ASSERT_EQ(certificates.size(), 3u);
  const auto pipelines = make_pipelines(q.planner, config.pipeline);
  for (const auto& c : certificates) {
    const Pipeline* p = nullptr;
    for (const auto& candidate : pipelines) {
      if (candidate.statistic_name == c.statistic()) p = &candidate;
    }
    ASSERT_NE(p, nullptr) << c.statistic();
    const QueryEvaluation expected = evaluate_query(testing::problem_of(q), p->settings);
    EXPECT_EQ(c.fingerprint(), p->fingerprint);
    EXPECT_EQ(c.selected_index(), expected.selection.index);
    EXPECT_EQ(c.plan_time_margins(), expected.plan_time_margins);
    EXPECT_EQ(c.status(), v2::NO_CALIBRATION);
    EXPECT_FALSE(c.certified());
  }
}

TEST(EvaluatorProcess, KilledBetweenOutcomeAndShipmentDeliversTheResidualOnce) {
  TempDir dir;
  // Take a port for the calibration service, then leave it down.
  auto server = std::make_unique<CalibrationService>(dir.path / "calibration.sqlite");
  const int port = server->port();
  server->stop();
  server.reset();
  EvaluatorConfig config = testing::test_config(dir.path, port);
  {
    Process evaluator = start_evaluator(dir, config, "evaluator-1.log");
    Planner planner(testing::test_dds_settings());
    ASSERT_TRUE(planner.wait_matched());
    const QueryData q = synthetic_query(12, {6, 21, 4, 16});
    planner.publish(to_message(q));
    ASSERT_EQ(planner.certificates(3).size(), 3u);
    planner.publish(to_message(q.vehicle, q.session, q.window, synthetic_outcome(q, 12)));

    // The residuals are spooled (durably) but cannot be shipped: kill -9 right there.
    ResidualSpool spool(config.spool.path);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (spool.unshipped_count() < 3 && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ASSERT_EQ(spool.unshipped_count(), 3u);
    evaluator.kill_hard();
  }

  server = std::make_unique<CalibrationService>(dir.path / "calibration.sqlite", port);
  Process evaluator = start_evaluator(dir, config, "evaluator-2.log");
  ResidualSpool spool(config.spool.path);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (spool.shipped_count() < 3 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(spool.shipped_count(), 3u);
  EXPECT_EQ(spool.unshipped_count(), 0u);
  auto op = server->operator_client();
  for (const Pipeline& p : make_pipelines(synthetic_planner({6, 21, 4, 16}), config.pipeline)) {
    const auto v =
        op.freeze_version({p.fingerprint, p.statistic_name, {0.1}, calibration::AllSessions{}, ""});
    EXPECT_EQ(v.n, 1u) << p.statistic_name;
    EXPECT_EQ(v.windows, 1u) << p.statistic_name;  // delivered once
  }
}

}  // namespace
}  // namespace clearcert::evaluator
