// The evaluator's pure parts: config, message boundary, calibration state, pending windows, spool.
#include <gtest/gtest.h>

#include <fstream>
#include <limits>

#include "clearcert/error.hpp"
#include "clearcert/evaluator/calibration_state.hpp"
#include "clearcert/evaluator/certifier.hpp"
#include "clearcert/evaluator/config.hpp"
#include "clearcert/evaluator/pending_windows.hpp"
#include "clearcert/evaluator/pipeline.hpp"
#include "clearcert/evaluator/spool.hpp"
#include "clearcert/evaluator/synthetic.hpp"
#include "clearcert/fingerprint.hpp"
#include "harness.hpp"

namespace clearcert::evaluator {
namespace {

using testing::TempDir;
using namespace std::chrono_literals;

std::string field_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InvalidArgument& e) {
    return e.field();
  }
  return "<no error>";
}

TEST(EvaluatorConfig, DeployedConfigLoadsAndGivesTheReplaysFingerprints) {
  const EvaluatorConfig c =
      load_config(std::filesystem::path(CLEARCERT_SOURCE_DIR) / "deploy/evaluator.yaml");
  EXPECT_EQ(c.calibration.alias, "production");
  EXPECT_EQ(c.dds.qos_file.filename(), "clearcert.xml");
  EXPECT_TRUE(std::filesystem::exists(c.dds.qos_file));
  const auto pipelines = make_pipelines(c.pipeline);
  ASSERT_EQ(pipelines.size(), 3u);
  const replay::ReplayConfig replay_defaults;
  for (std::size_t i = 0; i < pipelines.size(); ++i) {
    EXPECT_EQ(pipelines[i].fingerprint, pipeline_fingerprint(replay::pipeline_config(
                                            replay_defaults, replay_defaults.statistics[i])));
  }
  EXPECT_EQ(pipelines[1].statistic_name, "cvar0.30");
}

TEST(EvaluatorConfig, UnknownKeysAndBadValuesNameTheSetting) {
  TempDir dir;
  auto write = [&](const std::string& text) {
    const auto p = dir.path / "c.yaml";
    std::ofstream(p) << text;
    return p;
  };
  EXPECT_EQ(field_of([&] { load_config(write("calibration: {etaa: 0.1}\n")); }),
            "config.calibration.etaa");
  EXPECT_EQ(field_of([&] { load_config(write("calibration: {eta: 1.5}\n")); }), "eta");
  EXPECT_EQ(field_of([&] { load_config(write("pipeline: {statistics: [nominal, cvarX]}\n")); }),
            "config.pipeline.statistics[1]");
  EXPECT_EQ(field_of([&] { load_config(write("limits: {max_agents: many}\n")); }),
            "config.limits.max_agents");
  EXPECT_EQ(field_of([&] { load_config(write("dds: {security: {enabled: true}}\n")); }),
            "config.dds.security.identity_ca");
  // A different α is a different pipeline.
  const auto changed = load_config(write("pipeline: {alpha: 20}\n"));
  const replay::ReplayConfig defaults;
  EXPECT_NE(make_pipelines(changed.pipeline)[0].fingerprint,
            make_pipelines(defaults).front().fingerprint);
}

TEST(EvaluatorMessages, RoundTripIsExact) {
  const QueryData q = synthetic_query(3, {5, 11, 3, 4});
  const QueryData back = query_from_message(to_message(q), QueryLimits{});
  EXPECT_EQ(back.candidate_count, q.candidate_count);
  EXPECT_EQ(back.futures, q.futures);
  ASSERT_EQ(back.predicted.size(), q.predicted.size());
  for (std::size_t i = 0; i < q.predicted.size(); ++i) {
    EXPECT_EQ(back.predicted[i].x, q.predicted[i].x);
    EXPECT_EQ(back.predicted[i].yaw, q.predicted[i].yaw);
  }
  EXPECT_EQ(back.valid, q.valid);
  EXPECT_EQ(back.native_index, q.native_index);
  EXPECT_EQ(back.native_scores, q.native_scores);
}

TEST(EvaluatorMessages, OutcomeMustMatchTheQuerysSteps) {
  const QueryData q = synthetic_query(3, {5, 11, 3, 4});
  const v1::Outcome m = to_message("v", "s", 0, synthetic_outcome(q, 3));
  EXPECT_EQ(outcome_from_message(m, 11, QueryLimits{}).agent_count, 5u);
  EXPECT_EQ(field_of([&] { outcome_from_message(m, 12, QueryLimits{}); }), "agents[0].poses");
}

TEST(EvaluatorCertifier, UnknownStatisticIsAnInvalidArgument) {
  const replay::ReplayConfig defaults;
  const auto pipelines = make_pipelines(defaults);
  EXPECT_EQ(requested_pipelines("", pipelines).size(), 3u);
  EXPECT_EQ(requested_pipelines("cvar0.10", pipelines), std::vector<std::size_t>{2});
  EXPECT_EQ(field_of([&] { requested_pipelines("cvar0.20", pipelines); }), "statistic");
  EXPECT_EQ(field_of([&] { requested_pipelines("mean", pipelines); }), "statistic");
}

// Found by tests/fuzz/planning_query_fuzz: a query without sampled futures passed the boundary
// and the core then rejected it for CVaR, naming its own field (predicted.futures).
TEST(EvaluatorCertifier, CvarWithoutSampledFuturesNamesTheMessagesField) {
  const replay::ReplayConfig defaults;
  const auto pipelines = make_pipelines(defaults);
  const CalibrationState state({}, 10s, 0.1);
  QueryData q = synthetic_query(4, {5, 11, 3, 0});  // three agents, no samples
  q.statistic = "cvar0.30";
  EXPECT_EQ(field_of([&] { certify_query(q, pipelines, state, {}, Clock::now()); }),
            "agents[0].samples");
  q.statistic = "";  // every pipeline, CVaR among them
  EXPECT_EQ(field_of([&] { certify_query(q, pipelines, state, {}, Clock::now()); }),
            "agents[0].samples");
  q.statistic = "nominal";  // needs no samples
  EXPECT_EQ(certify_query(q, pipelines, state, {}, Clock::now()).certificates.size(), 1u);
  QueryData none = synthetic_query(4, {5, 11, 0, 0});  // no agents at all
  none.statistic = "cvar0.10";
  EXPECT_EQ(field_of([&] { certify_query(none, pipelines, state, {}, Clock::now()); }), "agents");
}

TEST(EvaluatorCalibrationState, FailsClosed) {
  CalibrationState state({{"fpA", "nominal"}, {"fpB", "cvar0.30"}}, 10s, 0.1);
  const auto t0 = Clock::now();
  EXPECT_EQ(state.view("fpA", t0).status, CalibrationStatus::kNoCalibration);
  // Another fingerprint's or statistic's version is refused.
  EXPECT_FALSE(state.apply("fpA", {"fpB", "cvar0.30", 1, 0.5}));
  EXPECT_FALSE(state.apply("fpA", {"fpA", "cvar0.30", 1, 0.5}));
  EXPECT_EQ(state.view("fpA", t0).status, CalibrationStatus::kNoCalibration);
  // A version without q̂ for our η is no calibration either.
  state.stream_up("fpA");
  EXPECT_TRUE(state.apply("fpA", {"fpA", "nominal", 1, std::nullopt}));
  EXPECT_EQ(state.view("fpA", t0).status, CalibrationStatus::kNoCalibration);
  EXPECT_TRUE(state.apply("fpA", {"fpA", "nominal", 2, 0.7}));
  const CalibrationView ok = state.view("fpA", t0 + 1h);  // connected: age does not matter
  EXPECT_EQ(ok.status, CalibrationStatus::kOk);
  EXPECT_EQ(ok.version, 2u);
  EXPECT_EQ(ok.q_hat, 0.7);
  EXPECT_EQ(state.view("fpB", t0).status, CalibrationStatus::kNoCalibration);
  // Stream lost: kept for 10 s, then stale.
  state.stream_lost("fpA", t0);
  EXPECT_EQ(state.view("fpA", t0 + 9s).status, CalibrationStatus::kOk);
  const CalibrationView stale = state.view("fpA", t0 + 11s);
  EXPECT_EQ(stale.status, CalibrationStatus::kStale);
  EXPECT_EQ(stale.q_hat, 0.7);
  // Back: fresh again.
  state.stream_up("fpA");
  EXPECT_EQ(state.view("fpA", t0 + 12s).status, CalibrationStatus::kOk);
}

TEST(EvaluatorPendingWindows, BoundedBySizeAndAge) {
  PendingWindows pending(2, 5s);
  const auto t0 = Clock::now();
  pending.put({"v", "s", 0}, {}, t0);
  pending.put({"v", "s", 1}, {}, t0 + 1s);
  pending.put({"v", "s", 2}, {}, t0 + 2s);  // evicts window 0
  EXPECT_EQ(pending.evicted(), 1u);
  EXPECT_FALSE(pending.take({"v", "s", 0}));
  EXPECT_EQ(pending.expire(t0 + 6500ms), 1u);  // window 1 is 5.5 s old
  EXPECT_EQ(pending.expired(), 1u);
  EXPECT_TRUE(pending.take({"v", "s", 2}));
  EXPECT_EQ(pending.size(), 0u);
}

ResidualRow row(const std::string& session, double m_hat) {
  return {0, "fp", "nominal", "v", session, 0, "site", 3, 1.5, m_hat, 0.5, 0.8, m_hat - 0.5};
}

TEST(EvaluatorSpool, DurableIdempotentAndOrdered) {
  TempDir dir;
  const auto path = dir.path / "spool.sqlite";
  {
    ResidualSpool spool(path);
    const ResidualRow rows[] = {row("a", 1.0), row("b", 2.0), row("a", 9.0)};
    EXPECT_EQ(spool.append(rows), 2u);  // the second "a" is the same key
    EXPECT_EQ(spool.append(std::span(rows, 1)), 0u);
  }
  ResidualSpool spool(path);  // reopened: still there
  auto unshipped = spool.unshipped(10);
  ASSERT_EQ(unshipped.size(), 2u);
  EXPECT_EQ(unshipped[0].session, "a");
  EXPECT_EQ(unshipped[0].plan_time_margin, 1.0);  // first write wins
  EXPECT_EQ(unshipped[0].selected, 3u);
  EXPECT_EQ(unshipped[1].residual, 1.5);
  const std::int64_t first = unshipped[0].id;
  spool.mark_shipped(std::span(&first, 1));
  EXPECT_EQ(spool.unshipped_count(), 1u);
  EXPECT_EQ(spool.shipped_count(), 1u);
  EXPECT_EQ(spool.unshipped(10).front().session, "b");
  spool.prune_shipped(0);
  EXPECT_EQ(spool.shipped_count(), 0u);
  EXPECT_EQ(spool.unshipped_count(), 1u);
}

}  // namespace
}  // namespace clearcert::evaluator
