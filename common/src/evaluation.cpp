#include "clearcert/evaluation.hpp"

#include <cmath>
#include <optional>
#include <string>

#include "clearcert/conformal.hpp"
#include "clearcert/error.hpp"
#include "field.hpp"
#include "kernel.hpp"
#include "shape.hpp"

namespace clearcert {

CandidateMargins candidate_margins(const PlanningProblem& problem, const MarginParams& margin) {
  CandidateMargins out;
  out.candidates = problem.candidates.count;
  out.futures = problem.predicted.futures;
  // The kernel's checks come before the result is sized, so that a shape it rejects is named
  // rather than allocated for (2^40 futures of one agent and no poses asked for 8 TiB).
  detail::validate_margin_inputs(problem.candidates, problem.predicted, margin);
  // The futures of no agent are a valid shape of any size, which no pose bounds: a result of
  // more margins than a std::vector can hold (max_size, 2^60 − 1 doubles on 64-bit targets)
  // describes no array, like a product that overflows a std::size_t. (Fewer that do not fit in
  // memory are std::bad_alloc, as any allocation; docs/error-model.md.)
  const std::optional<std::size_t> count = detail::product({out.candidates, out.futures});
  if (!count || *count > out.margins.max_size()) {
    throw InvalidArgument("predicted.futures",
                          std::string("too large: candidates x futures margins exceed the ")
                              .append(std::to_string(out.margins.max_size()))
                              .append(" a std::vector holds"));
  }
  out.margins.resize(*count);
  detail::checked_certified_margins(problem.candidates, problem.predicted, margin, out.margins);
  return out;
}

std::vector<double> plan_time_margins(const CandidateMargins& margins, const Statistic& statistic) {
  validate(statistic);
  require(margins.futures >= 1, "margins.futures", "must be >= 1 (future 0 is the nominal one)");
  require(detail::is_product(margins.margins.size(), {margins.candidates, margins.futures}),
          "margins.margins", "must hold candidates x futures values");
  if (statistic.kind == StatisticKind::kCvar) {
    require(margins.futures >= 2, "predicted.futures",
            "a CVaR statistic needs at least one sampled future besides the nominal one");
  }
  // Named here, by the index in `margins.margins`: plan_time_statistic would name its own
  // arguments (`nominal_margin`, `samples[i]` of one candidate's row), which no caller has.
  for (std::size_t i = 0; i < margins.margins.size(); ++i) {
    if (std::isnan(margins.margins[i])) {
      throw InvalidArgument(detail::element("margins.margins", i), "must not be NaN");
    }
  }
  std::vector<double> out(margins.candidates);
  for (std::size_t c = 0; c < margins.candidates; ++c) {
    const double* row = margins.margins.data() + c * margins.futures;
    out[c] = plan_time_statistic(statistic, row[0],
                                 std::span<const double>(row + 1, margins.futures - 1));
  }
  return out;
}

QueryEvaluation select_from_margins(const PlanningProblem& problem, const CandidateMargins& margins,
                                    const EvaluationSettings& settings) {
  // Each candidate's features are read from a subspan of the poses: their shape must be right.
  validate(problem.candidates);
  const std::size_t count = problem.candidates.count;
  require(margins.candidates == count, "margins", "must come from the same candidates");
  require(margins.futures == problem.predicted.futures, "margins",
          "must come from the same futures");
  require(problem.native_scores.empty() || problem.native_scores.size() == count, "native_scores",
          "must be empty or hold one score per candidate");
  QueryEvaluation q;
  q.plan_time_margins = plan_time_margins(margins, settings.statistic);
  q.features.reserve(count);
  std::vector<CandidateEvaluation> evaluations;
  evaluations.reserve(count);
  const std::size_t K = problem.candidates.steps;
  for (std::size_t c = 0; c < count; ++c) {
    q.features.push_back(
        candidate_features(problem.candidates.poses.subspan(c * K, K), problem.step_seconds));
    evaluations.push_back({q.plan_time_margins[c], q.features[c].progress, q.features[c].effort,
                           problem.native_scores.empty() ? 0.0 : problem.native_scores[c]});
  }
  q.selection = select_trajectory(settings.selector, evaluations, problem.native_index);
  return q;
}

QueryEvaluation evaluate_query(const PlanningProblem& problem, const EvaluationSettings& settings) {
  return select_from_margins(problem, candidate_margins(problem, settings.margin), settings);
}

RealizedMargins realized_margins(std::span<const Pose> selected, const Box& ego_box,
                                 const AgentFutures& logged, const MarginParams& margin,
                                 double plan_time_margin) {
  const double h_c = trajectory_certified_margin(selected, ego_box, logged, margin);
  const double d = trajectory_signed_distance(selected, ego_box, logged);
  return {h_c, d, window_residual(plan_time_margin, h_c)};
}

}  // namespace clearcert
