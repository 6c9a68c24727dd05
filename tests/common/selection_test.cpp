// selection.hpp: both selectors, ties, fallback and the flags.
#include "clearcert/selection.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "test_util.hpp"

namespace clearcert {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
const SelectorConfig kGate{SelectorKind::kSafetyGate, 0.0, 1e-6};
const SelectorConfig kIntervene{SelectorKind::kIntervention, 0.0, 1e-6};

TEST(SafetyGate, MostProgressAmongThosePassingTheGate) {
  const std::vector<CandidateEvaluation> c = {
      {1.0, 10.0, 0.5}, {-0.1, 30.0, 0.1}, {0.5, 20.0, 0.9}, {2.0, 5.0, 0.0}};
  const Selection s = select_trajectory(kGate, c);
  EXPECT_EQ(s.index, 2u);  // 30 m fails the gate; 20 m is the most of the rest
  EXPECT_FALSE(s.fallback);
}

TEST(SafetyGate, GateIsInclusiveAndConfigurable) {
  const std::vector<CandidateEvaluation> c = {{0.0, 12.0, 1.0}, {0.4, 10.0, 1.0}};
  EXPECT_EQ(select_trajectory(kGate, c).index, 0u);  // m̂ = gate passes
  const SelectorConfig strict{SelectorKind::kSafetyGate, 0.3, 1e-6};
  EXPECT_EQ(select_trajectory(strict, c).index, 1u);
}

TEST(SafetyGate, LeastEffortBreaksProgressTiesWithinTheTolerance) {
  const std::vector<CandidateEvaluation> c = {
      {1.0, 20.0, 0.9}, {1.0, 20.0 + 3e-7, 0.3}, {1.0, 20.0 - 3e-7, 0.3}, {1.0, 19.0, 0.0}};
  EXPECT_EQ(select_trajectory(kGate, c).index, 1u);  // equal progress; lower index among 1, 2
  // Exact ties in progress and effort: the lower index.
  const std::vector<CandidateEvaluation> same = {{1.0, 5.0, 1.0}, {2.0, 5.0, 1.0}};
  EXPECT_EQ(select_trajectory(kGate, same).index, 0u);
  // A wider tolerance lets effort decide between 20 m and 19.5 m.
  const SelectorConfig loose{SelectorKind::kSafetyGate, 0.0, 1.0};
  const std::vector<CandidateEvaluation> near = {{1.0, 20.0, 0.9}, {1.0, 19.5, 0.1}};
  EXPECT_EQ(select_trajectory(loose, near).index, 1u);
  EXPECT_EQ(select_trajectory(kGate, near).index, 0u);
}

TEST(SafetyGate, FallsBackToTheLargestMarginAndFlagsIt) {
  const std::vector<CandidateEvaluation> c = {
      {-3.0, 30.0, 0}, {-0.5, 10.0, 0}, {-0.5, 20.0, 0}, {-2.0, 40.0, 0}};
  const Selection s = select_trajectory(kGate, c);
  EXPECT_EQ(s.index, 1u);  // −0.5 is the largest m̂; the tie goes to the lower index
  EXPECT_TRUE(s.fallback);
}

TEST(SafetyGate, InfiniteMarginMeansNoAgentAndPasses) {
  const std::vector<CandidateEvaluation> c = {{kInf, 10.0, 0}, {-1.0, 50.0, 0}};
  EXPECT_EQ(select_trajectory(kGate, c).index, 0u);
}

TEST(Intervention, KeepsTheNativeChoiceWhenItPasses) {
  const std::vector<CandidateEvaluation> c = {{0.2, 0, 0, 1.0}, {3.0, 0, 0, 9.0}};
  const Selection s = select_trajectory(kIntervene, c, 0);
  EXPECT_EQ(s.index, 0u);
  EXPECT_FALSE(s.fallback);
}

TEST(Intervention, OtherwiseTheBestNativeScoreAmongThosePassing) {
  const std::vector<CandidateEvaluation> c = {
      {-1.0, 0, 0, 9.0}, {0.5, 0, 0, 2.0}, {0.1, 0, 0, 7.0}, {-0.2, 0, 0, 8.0}, {0.3, 0, 0, 7.0}};
  const Selection s = select_trajectory(kIntervene, c, 0);
  EXPECT_EQ(s.index, 2u);  // score 7 (tie with index 4 → lower index); 8 and 9 fail
  EXPECT_FALSE(s.fallback);
}

TEST(Intervention, KeepsNativeAndFlagsWhenNothingPasses) {
  const std::vector<CandidateEvaluation> c = {{-1.0, 0, 0, 1.0}, {-0.5, 0, 0, 2.0}};
  const Selection s = select_trajectory(kIntervene, c, 0);
  EXPECT_EQ(s.index, 0u);
  EXPECT_TRUE(s.fallback);
}

TEST(Selection, InvalidArguments) {
  const std::vector<CandidateEvaluation> ok = {{1.0, 1.0, 1.0}};
  EXPECT_INVALID(select_trajectory(kGate, {}), "candidates");
  EXPECT_INVALID(select_trajectory(kGate, std::vector<CandidateEvaluation>{{1, 1, 1}, {NAN, 1, 1}}),
                 "candidates[1].plan_time_margin");
  EXPECT_INVALID(select_trajectory(kGate, std::vector<CandidateEvaluation>{{1, INFINITY, 1}}),
                 "candidates[0].progress");
  EXPECT_INVALID(select_trajectory(kGate, std::vector<CandidateEvaluation>{{1, 1, NAN}}),
                 "candidates[0].effort");
  EXPECT_INVALID(select_trajectory(kGate, std::vector<CandidateEvaluation>{{1, 1, 1, NAN}}),
                 "candidates[0].native_score");
  EXPECT_INVALID(select_trajectory(kIntervene, ok), "native_index");
  EXPECT_INVALID(select_trajectory(kIntervene, ok, 1), "native_index");
  EXPECT_INVALID(select_trajectory({SelectorKind::kSafetyGate, NAN, 0}, ok), "selector.gate");
  EXPECT_INVALID(select_trajectory({SelectorKind::kSafetyGate, 0, -1}, ok),
                 "selector.progress_tolerance");
}

TEST(Selection, NamesRoundTrip) {
  EXPECT_EQ(selector_name(SelectorKind::kSafetyGate), "safety_gate");
  EXPECT_EQ(selector_name(SelectorKind::kIntervention), "intervention");
  EXPECT_EQ(parse_selector("safety_gate"), SelectorKind::kSafetyGate);
  EXPECT_EQ(parse_selector("intervention"), SelectorKind::kIntervention);
  EXPECT_INVALID(parse_selector("greedy"), "selector");
}

}  // namespace
}  // namespace clearcert
