// One planning query, end to end in the core: the margins of every candidate under every
// predicted future, the plan-time statistic m̂ of each candidate, the selection, and — once
// the logged future is known — the realized margins and the residual of the selected
// trajectory. The offline replay and the on-vehicle evaluator both call exactly this, so they
// select and certify identically.
#pragma once

#include <cstddef>
#include <optional>
#include <span>
#include <vector>

#include "clearcert/features.hpp"
#include "clearcert/risk.hpp"
#include "clearcert/selection.hpp"
#include "clearcert/trajectory.hpp"

namespace clearcert {

// A planning query in core types. `predicted` holds F = 1 + N futures: index 0 is the
// nominal prediction Ô_0, 1..N are the samples Ô_i.
struct PlanningProblem {
  EgoCandidates candidates;
  AgentFutures predicted;
  double step_seconds = 0.1;
  std::optional<std::size_t> native_index;  // the planner's own choice, if any
  std::span<const double> native_scores;    // one per candidate, or empty (all 0)
};

// The settings of the fixed pipeline that act at evaluation time.
struct EvaluationSettings {
  Statistic statistic{};
  MarginParams margin{};
  SelectorConfig selector{};
};

// margins[c * futures + f] = h_c(candidate c, future f): one batched kernel call serves every
// statistic. Throws what certified_margins throws, checked before the result is allocated, and
// InvalidArgument naming `predicted.futures` when candidates × futures margins are more than a
// std::vector holds (its max_size; futures of no agent are a valid shape of any size).
struct CandidateMargins {
  std::size_t candidates = 0;
  std::size_t futures = 0;
  std::vector<double> margins;
};
CandidateMargins candidate_margins(const PlanningProblem& problem, const MarginParams& margin);

// m̂ of every candidate for one statistic (nominal: future 0; CVaR: futures 1..N, which must
// exist). Throws InvalidArgument unless `margins` holds candidates × futures values, F ≥ 1, and
// for a NaN margin, named by its index (`margins.margins[c * futures + f]`).
std::vector<double> plan_time_margins(const CandidateMargins& margins, const Statistic& statistic);

struct QueryEvaluation {
  std::vector<double> plan_time_margins;       // m̂ per candidate
  std::vector<CandidateFeatures> features;     // progress and effort per candidate
  Selection selection;
};

// Selection from precomputed margins (to share one kernel call across statistics), which must
// be those of `problem`: its candidates (validated) and its futures.
QueryEvaluation select_from_margins(const PlanningProblem& problem, const CandidateMargins& margins,
                                    const EvaluationSettings& settings);

QueryEvaluation evaluate_query(const PlanningProblem& problem, const EvaluationSettings& settings);

// The realized side of a window: h_c and d* of the executed trajectory against every logged
// agent (F = 1), and the residual s = m̂ − h_c (window_residual: it throws when m̂ and h_c are
// the same infinity, no predicted and no realized agent).
struct RealizedMargins {
  double certified_margin;
  double signed_distance;
  double residual;
};
RealizedMargins realized_margins(std::span<const Pose> selected, const Box& ego_box,
                                 const AgentFutures& logged, const MarginParams& margin,
                                 double plan_time_margin);

}  // namespace clearcert
