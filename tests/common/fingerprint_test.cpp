// fingerprint.hpp: a stable hash of every setting that can change the selection or m̂, in two
// parts — the planner's identity and the evaluator's settings.
#include "clearcert/fingerprint.hpp"

#include <gtest/gtest.h>

#include <functional>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "test_util.hpp"

namespace clearcert {
namespace {

PlannerConfig paper_planner() {
  PlannerConfig c;
  c.proposal_generator = "pdm_closed:offsets=-1,0,1;speeds=0.2..1.0";
  c.predictor = "constant_velocity+maneuver_modes/v1";
  c.sample_count = 64;
  c.native_selector = "pdm_style/v1";
  c.eligibility = "one_query_per_session";
  c.horizon_steps = 41;
  c.step_seconds = 0.1;
  c.extra = {{"predictor.max_agents", "12"}};
  return c;
}

EvaluationSettings paper_settings() {
  EvaluationSettings s;
  s.statistic = {StatisticKind::kCvar, 0.3};
  s.margin.alpha = 10.0;
  s.margin.padding = {0.0, 0.0};
  s.selector = {SelectorKind::kSafetyGate, 0.0, 1e-6};
  return s;
}

TEST(Fingerprint, PlannerSerializationIsSortedKeyValueLines) {
  EXPECT_EQ(canonical_serialization(paper_planner()),
            "eligibility=one_query_per_session\n"
            "horizon_steps=41\n"
            "native_selector=pdm_style/v1\n"
            "predictor=constant_velocity+maneuver_modes/v1\n"
            "predictor.max_agents=12\n"
            "proposal_generator=pdm_closed:offsets=-1,0,1;speeds=0.2..1.0\n"
            "sample_count=64\n"
            "step_seconds=0.1\n");
}

TEST(Fingerprint, PipelineSerializationNamesThePlannerAndTheEvaluatorSettings) {
  EXPECT_EQ(canonical_serialization("0123456789abcdef", paper_settings()),
            "alpha=10\n"
            "padding.lateral=0\n"
            "padding.longitudinal=0\n"
            "planner=0123456789abcdef\n"
            "selector.gate=0\n"
            "selector.kind=safety_gate\n"
            "selector.progress_tolerance=1e-06\n"
            "statistic=cvar0.30\n"
            "statistic.beta=0.3\n");
}

TEST(Fingerprint, GoldenValuesAreStableAcrossMachinesAndRuns) {
  // SHA-256 of the serializations above, first 16 hex digits (checked with sha256sum). If these
  // change, every stored residual and q̂ stops matching: change them only with a migration.
  const std::string planner = planner_fingerprint(paper_planner());
  EXPECT_EQ(planner, "7b57c049e2cba7d5");
  EXPECT_EQ(pipeline_fingerprint(planner, paper_settings()), "488f35637351ada0");
  EXPECT_EQ(planner_fingerprint(paper_planner()), planner);
}

TEST(Fingerprint, PlannerFingerprintChangesWhenAnyPlannerSettingChanges) {
  const std::vector<std::function<void(PlannerConfig&)>> edits = {
      [](PlannerConfig& c) { c.proposal_generator = "pdm_closed:offsets=0"; },
      [](PlannerConfig& c) { c.predictor = "other"; },
      [](PlannerConfig& c) { c.sample_count = 63; },
      [](PlannerConfig& c) { c.native_selector = "pdm_style/v2"; },
      [](PlannerConfig& c) { c.eligibility = "every_second"; },
      [](PlannerConfig& c) { c.horizon_steps = 40; },
      [](PlannerConfig& c) { c.step_seconds = 0.2; },
      [](PlannerConfig& c) { c.extra.at("predictor.max_agents").back() = '3'; },
      [](PlannerConfig& c) { c.extra.emplace("map", "v2"); },
  };
  std::set<std::string> seen = {planner_fingerprint(paper_planner())};
  for (std::size_t i = 0; i < edits.size(); ++i) {
    PlannerConfig c = paper_planner();
    edits[i](c);
    EXPECT_TRUE(seen.insert(planner_fingerprint(c)).second) << "edit " << i;
  }
}

TEST(Fingerprint, PipelineFingerprintChangesWithThePlannerAndEveryEvaluatorSetting) {
  const std::string planner = planner_fingerprint(paper_planner());
  const std::vector<std::function<void(EvaluationSettings&)>> edits = {
      [](EvaluationSettings& s) {
        s.statistic = {StatisticKind::kNominal, 1.0};
      },
      [](EvaluationSettings& s) { s.statistic.beta = 0.1; },
      [](EvaluationSettings& s) { s.statistic.beta = 0.30000000000000004; },
      [](EvaluationSettings& s) { s.margin.alpha = 10.5; },
      [](EvaluationSettings& s) { s.margin.padding.longitudinal = 0.1; },
      [](EvaluationSettings& s) { s.margin.padding.lateral = 0.1; },
      [](EvaluationSettings& s) { s.selector.kind = SelectorKind::kIntervention; },
      [](EvaluationSettings& s) { s.selector.gate = 0.5; },
      [](EvaluationSettings& s) { s.selector.progress_tolerance = 0.01; },
  };
  std::set<std::string> seen = {pipeline_fingerprint(planner, paper_settings())};
  for (std::size_t i = 0; i < edits.size(); ++i) {
    EvaluationSettings s = paper_settings();
    edits[i](s);
    EXPECT_TRUE(seen.insert(pipeline_fingerprint(planner, s)).second) << "edit " << i;
  }
  // Another planner with the same evaluator settings: another pipeline.
  PlannerConfig updated = paper_planner();
  updated.predictor = "constant_velocity+maneuver_modes/v2";
  EXPECT_TRUE(
      seen.insert(pipeline_fingerprint(planner_fingerprint(updated), paper_settings())).second);
}

TEST(Fingerprint, NominalIgnoresBeta) {
  EvaluationSettings a = paper_settings(), b = paper_settings();
  a.statistic = {StatisticKind::kNominal, 1.0};
  b.statistic = {StatisticKind::kNominal, 0.5};
  EXPECT_EQ(pipeline_fingerprint("0123456789abcdef", a),
            pipeline_fingerprint("0123456789abcdef", b));
}

TEST(Fingerprint, InvalidPlannerSettings) {
  PlannerConfig c = paper_planner();
  c.extra.emplace("predictor", "3");
  EXPECT_INVALID(planner_fingerprint(c), "extra.predictor");
  c = paper_planner();
  c.extra.emplace("a=b", "1");
  EXPECT_INVALID(planner_fingerprint(c), "extra.a=b");
  c = paper_planner();
  c.predictor = "two\nlines";
  EXPECT_INVALID(planner_fingerprint(c), "predictor");
  // An extra setting's value is named as the field it came from, as its key is: not by the
  // bare key, which no field of PlannerConfig is.
  c = paper_planner();
  c.extra.emplace("map", "two\nlines");
  EXPECT_INVALID(planner_fingerprint(c), "extra.map");
  EXPECT_INVALID(canonical_serialization(c), "extra.map");
  c = paper_planner();
  c.step_seconds = 0;
  EXPECT_INVALID(planner_fingerprint(c), "step_seconds");
  c = paper_planner();
  c.horizon_steps = 0;
  EXPECT_INVALID(planner_fingerprint(c), "horizon_steps");
}

TEST(Fingerprint, InvalidEvaluatorSettingsOrPlanner) {
  const std::string planner = "0123456789abcdef";
  EvaluationSettings s = paper_settings();
  s.margin.alpha = 0;
  EXPECT_INVALID(pipeline_fingerprint(planner, s), "alpha");
  s = paper_settings();
  s.statistic.beta = 2;
  EXPECT_INVALID(pipeline_fingerprint(planner, s), "statistic.beta");
  s = paper_settings();
  s.margin.padding.lateral = -1;
  EXPECT_INVALID(pipeline_fingerprint(planner, s), "padding.lateral");
  s = paper_settings();
  s.selector.gate = std::numeric_limits<double>::quiet_NaN();
  EXPECT_INVALID(pipeline_fingerprint(planner, s), "selector.gate");
  for (const char* bad :
       {"", "0123456789ABCDEF", "0123456789abcde", "0123456789abcdef0", "0123456789abcdeg"}) {
    SCOPED_TRACE(bad);
    EXPECT_INVALID(pipeline_fingerprint(bad, paper_settings()), "planner_fingerprint");
  }
}

}  // namespace
}  // namespace clearcert
