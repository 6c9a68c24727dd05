// fingerprint.hpp: a stable hash of every setting that can change the selection or m̂.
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

PipelineConfig paper_config() {
  PipelineConfig c;
  c.proposal_generator = "pdm_closed:offsets=-1,0,1;speeds=0.2..1.0";
  c.predictor = "constant_velocity+maneuver_modes/v1";
  c.sample_count = 64;
  c.statistic = {StatisticKind::kCvar, 0.3};
  c.alpha = 10.0;
  c.padding = {0.0, 0.0};
  c.selector = {SelectorKind::kSafetyGate, 0.0, 1e-6};
  c.eligibility = "one_query_per_session";
  c.horizon_steps = 41;
  c.step_seconds = 0.1;
  c.extra = {{"predictor.max_agents", "12"}};
  return c;
}

TEST(Fingerprint, CanonicalSerializationIsSortedKeyValueLines) {
  EXPECT_EQ(canonical_serialization(paper_config()),
            "alpha=10\n"
            "eligibility=one_query_per_session\n"
            "horizon_steps=41\n"
            "padding.lateral=0\n"
            "padding.longitudinal=0\n"
            "predictor=constant_velocity+maneuver_modes/v1\n"
            "predictor.max_agents=12\n"
            "proposal_generator=pdm_closed:offsets=-1,0,1;speeds=0.2..1.0\n"
            "sample_count=64\n"
            "selector.gate=0\n"
            "selector.kind=safety_gate\n"
            "selector.progress_tolerance=1e-06\n"
            "statistic=cvar0.30\n"
            "statistic.beta=0.3\n"
            "step_seconds=0.1\n");
}

TEST(Fingerprint, GoldenValueIsStableAcrossMachinesAndRuns) {
  // SHA-256 of the serialization above, first 16 hex digits. If this changes, every stored
  // residual and q̂ stops matching: change it only with a migration.
  EXPECT_EQ(pipeline_fingerprint(paper_config()), "8cc07c00c147c319");
  EXPECT_EQ(pipeline_fingerprint(paper_config()), pipeline_fingerprint(paper_config()));
}

TEST(Fingerprint, ChangesWhenAnySettingChanges) {
  const std::vector<std::function<void(PipelineConfig&)>> edits = {
      [](PipelineConfig& c) { c.proposal_generator = "pdm_closed:offsets=0"; },
      [](PipelineConfig& c) { c.predictor = "other"; },
      [](PipelineConfig& c) { c.sample_count = 63; },
      [](PipelineConfig& c) {
        c.statistic = {StatisticKind::kNominal, 1.0};
      },
      [](PipelineConfig& c) { c.statistic.beta = 0.1; },
      [](PipelineConfig& c) { c.statistic.beta = 0.30000000000000004; },
      [](PipelineConfig& c) { c.alpha = 10.5; },
      [](PipelineConfig& c) { c.padding.longitudinal = 0.1; },
      [](PipelineConfig& c) { c.padding.lateral = 0.1; },
      [](PipelineConfig& c) { c.selector.kind = SelectorKind::kIntervention; },
      [](PipelineConfig& c) { c.selector.gate = 0.5; },
      [](PipelineConfig& c) { c.selector.progress_tolerance = 0.01; },
      [](PipelineConfig& c) { c.eligibility = "every_second"; },
      [](PipelineConfig& c) { c.horizon_steps = 40; },
      [](PipelineConfig& c) { c.step_seconds = 0.2; },
      [](PipelineConfig& c) { c.extra.at("predictor.max_agents").back() = '3'; },
      [](PipelineConfig& c) { c.extra.emplace("map", "v2"); },
  };
  std::set<std::string> seen = {pipeline_fingerprint(paper_config())};
  for (std::size_t i = 0; i < edits.size(); ++i) {
    PipelineConfig c = paper_config();
    edits[i](c);
    EXPECT_TRUE(seen.insert(pipeline_fingerprint(c)).second) << "edit " << i;
  }
}

TEST(Fingerprint, NominalIgnoresBeta) {
  PipelineConfig a = paper_config(), b = paper_config();
  a.statistic = {StatisticKind::kNominal, 1.0};
  b.statistic = {StatisticKind::kNominal, 0.5};
  EXPECT_EQ(pipeline_fingerprint(a), pipeline_fingerprint(b));
}

TEST(Fingerprint, InvalidSettings) {
  PipelineConfig c = paper_config();
  c.extra.emplace("alpha", "3");
  EXPECT_INVALID(pipeline_fingerprint(c), "extra.alpha");
  c = paper_config();
  c.extra.emplace("a=b", "1");
  EXPECT_INVALID(pipeline_fingerprint(c), "extra.a=b");
  c = paper_config();
  c.predictor = "two\nlines";
  EXPECT_INVALID(pipeline_fingerprint(c), "predictor");
  c = paper_config();
  c.alpha = 0;
  EXPECT_INVALID(pipeline_fingerprint(c), "alpha");
  c = paper_config();
  c.statistic.beta = 2;
  EXPECT_INVALID(pipeline_fingerprint(c), "statistic.beta");
  c = paper_config();
  c.padding.lateral = -1;
  EXPECT_INVALID(pipeline_fingerprint(c), "padding.lateral");
  c = paper_config();
  c.step_seconds = 0;
  EXPECT_INVALID(pipeline_fingerprint(c), "step_seconds");
  c = paper_config();
  c.horizon_steps = 0;
  EXPECT_INVALID(pipeline_fingerprint(c), "horizon_steps");
  c = paper_config();
  c.selector.gate = std::numeric_limits<double>::quiet_NaN();
  EXPECT_INVALID(pipeline_fingerprint(c), "selector.gate");
}

}  // namespace
}  // namespace clearcert
