// evaluation.hpp: one planning query end to end in the core.
#include "clearcert/evaluation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "clearcert/conformal.hpp"
#include "test_util.hpp"

namespace clearcert {
namespace {

const Box kCar{4.0, 2.0};
constexpr std::size_t kC = 3, kK = 6, kJ = 2, kF = 5;  // F = nominal + 4 samples

// Three candidates at 4, 8 and 12 m/s down the x axis; a slow lead vehicle in the ego lane and
// a car two lanes over; the sampled futures shift the lead vehicle by −1.5 … +1.5 m.
struct Fixture {
  std::vector<Pose> ego, agents;
  std::vector<Box> boxes = {kCar, {4.5, 1.8}};
  std::vector<std::uint8_t> valid = std::vector<std::uint8_t>(kJ * kK, 1);
  std::vector<double> native_scores = {0.1, 0.7, 0.5};
  PlanningProblem problem;

  Fixture() {
    for (std::size_t c = 0; c < kC; ++c) {
      for (std::size_t k = 0; k < kK; ++k) ego.push_back({(4.0 + 4.0 * c) * 0.1 * k, 0, 0});
    }
    const double shifts[kF] = {0.0, -1.5, -0.5, 0.5, 1.5};
    for (double shift : shifts) {
      for (std::size_t k = 0; k < kK; ++k) agents.push_back({9.0 + shift + 0.2 * k, 0.2, 0});
      for (std::size_t k = 0; k < kK; ++k) agents.push_back({-3.0 + 1.0 * k, 8.0, 0});
    }
    valid[1 * kK + 0] = 0;  // the neighbour appears at step 1
    problem.candidates = {kC, kK, ego, kCar};
    problem.predicted = {kF, kJ, kK, agents, boxes, valid};
    problem.step_seconds = 0.1;
    problem.native_index = 2;
    problem.native_scores = native_scores;
  }
};

TEST(CandidateMargins, IsOneKernelCallInCandidateMajorOrder) {
  const Fixture fx;
  const MarginParams m{{0.1, 0.1}, 10.0};
  const CandidateMargins cm = candidate_margins(fx.problem, m);
  ASSERT_EQ(cm.candidates, kC);
  ASSERT_EQ(cm.futures, kF);
  std::vector<double> direct(kC * kF);
  certified_margins(fx.problem.candidates, fx.problem.predicted, m, direct);
  EXPECT_EQ(cm.margins, direct);
  // Faster candidates close in on the lead vehicle: lower margins.
  EXPECT_GT(cm.margins[0 * kF], cm.margins[1 * kF]);
  EXPECT_GT(cm.margins[1 * kF], cm.margins[2 * kF]);
}

TEST(PlanTimeMargins, NominalIsFutureZeroAndCvarUsesTheSamples) {
  const Fixture fx;
  const CandidateMargins cm = candidate_margins(fx.problem, {});
  const std::vector<double> nominal = plan_time_margins(cm, {StatisticKind::kNominal, 1.0});
  const std::vector<double> cvar = plan_time_margins(cm, {StatisticKind::kCvar, 0.5});
  for (std::size_t c = 0; c < kC; ++c) {
    EXPECT_EQ(nominal[c], cm.margins[c * kF]);
    const std::vector<double> samples(cm.margins.begin() + c * kF + 1,
                                      cm.margins.begin() + (c + 1) * kF);
    EXPECT_EQ(cvar[c], lower_cvar(samples, 0.5));
    EXPECT_LT(cvar[c], nominal[c]);  // the two samples that pull the lead vehicle closer
  }
  CandidateMargins nominal_only = cm;
  nominal_only.futures = 1;
  nominal_only.margins.resize(kC);
  EXPECT_INVALID(plan_time_margins(nominal_only, {StatisticKind::kCvar, 0.5}), "predicted.futures");
}

TEST(SelectFromMargins, FeedsMarginsAndFeaturesToTheSelector) {
  const Fixture fx;
  const CandidateMargins cm = candidate_margins(fx.problem, {});
  EvaluationSettings settings;
  settings.statistic = {StatisticKind::kCvar, 0.5};
  const QueryEvaluation q = select_from_margins(fx.problem, cm, settings);
  ASSERT_EQ(q.features.size(), kC);
  std::vector<CandidateEvaluation> evaluations;
  for (std::size_t c = 0; c < kC; ++c) {
    const CandidateFeatures f =
        candidate_features(std::span(fx.ego).subspan(c * kK, kK), fx.problem.step_seconds);
    EXPECT_EQ(q.features[c].progress, f.progress);
    EXPECT_EQ(q.features[c].effort, f.effort);
    evaluations.push_back({q.plan_time_margins[c], f.progress, f.effort, fx.native_scores[c]});
  }
  const Selection expected = select_trajectory(settings.selector, evaluations);
  EXPECT_EQ(q.selection.index, expected.index);
  EXPECT_EQ(q.selection.fallback, expected.fallback);

  // evaluate_query is exactly candidate_margins + select_from_margins.
  settings.margin = {};
  const QueryEvaluation whole = evaluate_query(fx.problem, settings);
  EXPECT_EQ(whole.plan_time_margins, q.plan_time_margins);
  EXPECT_EQ(whole.selection.index, q.selection.index);
}

TEST(SelectFromMargins, GateDecidesBetweenProgressAndSafety) {
  const Fixture fx;
  const CandidateMargins cm = candidate_margins(fx.problem, {});
  EvaluationSettings settings;
  // Gate between the margins of candidates 1 and 2: the fastest fails, the middle one wins.
  settings.selector.gate = 0.5 * (cm.margins[1 * kF] + cm.margins[2 * kF]);
  EXPECT_EQ(select_from_margins(fx.problem, cm, settings).selection.index, 1u);
  settings.selector.gate = -100;
  EXPECT_EQ(select_from_margins(fx.problem, cm, settings).selection.index, 2u);
  // The intervention selector keeps the native choice (2) when it passes.
  settings.selector = {SelectorKind::kIntervention, -100, 0};
  EXPECT_EQ(select_from_margins(fx.problem, cm, settings).selection.index, 2u);
  settings.selector.gate = 0.5 * (cm.margins[1 * kF] + cm.margins[2 * kF]);
  EXPECT_EQ(select_from_margins(fx.problem, cm, settings).selection.index, 1u);  // best score
}

TEST(SelectFromMargins, InvalidArguments) {
  Fixture fx;
  const CandidateMargins cm = candidate_margins(fx.problem, {});
  const std::vector<double> two_scores = {1, 2};
  PlanningProblem bad = fx.problem;
  bad.native_scores = two_scores;
  EXPECT_INVALID(select_from_margins(bad, cm, {}), "native_scores");
  CandidateMargins other = cm;
  other.candidates = 2;
  EXPECT_INVALID(select_from_margins(fx.problem, other, {}), "margins");
  EvaluationSettings s;
  s.margin.alpha = -1;
  EXPECT_INVALID(evaluate_query(fx.problem, s), "alpha");
}

// Audit3 D2: margins of another shape than they claim were read past their end, and the
// garbage became m̂ (which drives the selection and the certificate).
TEST(PlanTimeMargins, MarginsOfAnotherShapeAreRejected) {
  const CandidateMargins short_rows{2, 3, {1.0, 2.0}};
  EXPECT_INVALID(plan_time_margins(short_rows, {StatisticKind::kCvar, 0.5}), "margins.margins");
  EXPECT_INVALID(plan_time_margins(short_rows, {}), "margins.margins");
  const CandidateMargins no_futures{2, 0, {1.0, 2.0}};  // the nominal m̂ would be row[0]
  EXPECT_INVALID(plan_time_margins(no_futures, {}), "margins.futures");
}

// Audit3 D2: select_from_margins checked the margins' candidates only; it took each
// candidate's poses as a subspan of whatever span it was given, and margins of other futures.
TEST(SelectFromMargins, ProblemAndMarginsOfAnotherShapeAreRejected) {
  const Fixture fx;
  const CandidateMargins cm = candidate_margins(fx.problem, {});
  PlanningProblem one_pose = fx.problem;
  one_pose.candidates.poses = std::span(fx.ego).first(1);
  EXPECT_INVALID(select_from_margins(one_pose, cm, {}), "candidates.poses");
  CandidateMargins fewer_futures = cm;
  fewer_futures.futures = kF - 1;
  fewer_futures.margins.resize(kC * (kF - 1));
  EXPECT_INVALID(select_from_margins(fx.problem, fewer_futures, {}), "margins");
}

// Audit3 D3: candidate_margins sized its result as candidates × futures before any check, so
// 2 × 2^63 wrapped to an empty vector that the kernel's own check then accepted.
TEST(CandidateMargins, MoreMarginsThanASizeTHoldsAreRejected) {
  const std::vector<Pose> ego(4, Pose{0, 0, 0});
  PlanningProblem p;
  p.candidates = {2, 2, ego, kCar};
  p.predicted = {std::size_t{1} << 63, 0, 2, {}, {}, {}};  // no agents: a valid shape
  EXPECT_INVALID(candidate_margins(p, {}), "predicted.futures");
  p.candidates.count = std::size_t{1} << 63;  // the candidates are the first thing wrong
  EXPECT_INVALID(candidate_margins(p, {}), "candidates.poses");
}

// A NaN margin was named by plan_time_statistic's own arguments: `samples[0]` (its index in one
// candidate's samples) or `nominal_margin`, neither of them a field of the caller's input.
TEST(PlanTimeMargins, ANaNMarginIsNamedByItsIndexInTheMargins) {
  const double nan = std::nan("");
  const CandidateMargins sample_nan{2, 3, {1, 2, 3, 4, nan, 6}};  // candidate 1, future 1
  EXPECT_INVALID(plan_time_margins(sample_nan, {StatisticKind::kCvar, 0.5}), "margins.margins[4]");
  const CandidateMargins nominal_nan{2, 3, {1, 2, 3, nan, 5, 6}};  // candidate 1, future 0
  EXPECT_INVALID(plan_time_margins(nominal_nan, {}), "margins.margins[3]");
  // Every margin is checked, not only those the statistic reads: margins with a NaN came from
  // no kernel call.
  EXPECT_INVALID(plan_time_margins(nominal_nan, {StatisticKind::kCvar, 0.5}), "margins.margins[3]");
}

// Fewer margins than a size_t overflows, but more than a std::vector holds: resize threw
// std::length_error (2^62 futures of no agent), or std::bad_alloc below max_size.
TEST(CandidateMargins, MoreMarginsThanAVectorHoldsAreRejected) {
  const std::vector<Pose> ego(2, Pose{0, 0, 0});
  PlanningProblem p;
  p.candidates = {1, 2, ego, kCar};
  const std::size_t max = std::vector<double>().max_size();
  for (const std::size_t futures : {std::size_t{1} << 62, max + 1}) {
    p.predicted = {futures, 0, 2, {}, {}, {}};  // no agents: a valid shape
    EXPECT_INVALID(candidate_margins(p, {}), "predicted.futures");
    EXPECT_INVALID(evaluate_query(p, {}), "predicted.futures");
  }
  p.candidates = {2, 1, ego, kCar};  // 2 × (max / 2 + 1) margins
  p.predicted = {max / 2 + 1, 0, 1, {}, {}, {}};
  EXPECT_INVALID(candidate_margins(p, {}), "predicted.futures");
}

// The result was sized before the kernel checked anything, so an input it rejects asked for
// terabytes first (std::bad_alloc) instead of being named: 2^40 futures of an agent with no
// poses, a bad α, or steps that differ from the candidates'.
TEST(CandidateMargins, TheKernelsChecksComeBeforeTheResultIsAllocated) {
  const std::vector<Pose> ego(2, Pose{0, 0, 0});
  const std::vector<Box> boxes = {kCar};
  PlanningProblem p;
  p.candidates = {1, 2, ego, kCar};
  constexpr std::size_t kMany = std::size_t{1} << 40;
  p.predicted = {kMany, 1, 2, {}, boxes, {}};
  EXPECT_INVALID(candidate_margins(p, {}), "agents.poses");
  p.predicted = {kMany, 0, 2, {}, {}, {}};
  EXPECT_INVALID(candidate_margins(p, {{}, std::nan("")}), "alpha");
  EXPECT_INVALID(candidate_margins(p, {{-1, 0}, 10}), "padding.longitudinal");
  p.predicted = {kMany, 0, 3, {}, {}, {}};
  EXPECT_INVALID(candidate_margins(p, {}), "agents.steps");
}

TEST(RealizedMargins, CertifiedMarginDistanceAndResidual) {
  const Fixture fx;
  const std::span<const Pose> selected = std::span(fx.ego).subspan(1 * kK, kK);
  const AgentFutures logged{1, kJ, kK, std::span(fx.agents).first(kJ * kK), fx.boxes, fx.valid};
  const MarginParams m{{}, 10.0};
  const RealizedMargins r = realized_margins(selected, kCar, logged, m, 5.0);
  EXPECT_EQ(r.certified_margin, trajectory_certified_margin(selected, kCar, logged, m));
  EXPECT_EQ(r.signed_distance, trajectory_signed_distance(selected, kCar, logged));
  EXPECT_EQ(r.residual, window_residual(5.0, r.certified_margin));
  EXPECT_LE(r.certified_margin, r.signed_distance);  // Lemma 1
  EXPECT_INVALID(realized_margins(selected, kCar, fx.problem.predicted, m, 5.0), "agents.futures");
}

}  // namespace
}  // namespace clearcert
