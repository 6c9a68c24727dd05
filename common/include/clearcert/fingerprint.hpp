// The pipeline fingerprint: Assumption 1 of the paper, made checkable.
//
// A fingerprint has two parts, because two parties own the pipeline. The planner owns what
// builds a query — candidate generator, predictor and sample count, native selector, horizon,
// eligibility — and hashes it into its planner fingerprint, which travels in every query as
// the planner's identity. The evaluator owns what turns the query into m̂ and a selection —
// statistic, α, μ, selector — and combines them with the planner fingerprint into the pipeline
// fingerprint that residuals and q̂ are keyed by. `clearcert replay` computes both the same way.
//
// Each part is a canonical serialization (one "key=value" line per setting, keys sorted,
// numbers in shortest round-trip decimal form) hashed with SHA-256; a fingerprint is the first
// 16 lowercase hex digits. The same settings give the same fingerprint on every machine and
// run; residuals and q̂ of different fingerprints never mix. docs/math.md, "Fingerprints",
// states the canonical forms.
#pragma once

#include <cstddef>
#include <map>
#include <string>
#include <string_view>

#include "clearcert/evaluation.hpp"

namespace clearcert {

// The planner's part: every setting that decides the candidates, the predicted futures and the
// planner's own choice. Strings carry a name and a version ("pdm_closed_idm/v1:...").
struct PlannerConfig {
  std::string proposal_generator;
  std::string predictor;
  std::size_t sample_count = 0;  // N
  std::string native_selector;
  std::string eligibility;  // the rule that decides which queries are asked
  std::size_t horizon_steps = 41;
  double step_seconds = 0.1;
  // Anything else that changes the query (e.g. the predictor's agent limit).
  std::map<std::string, std::string> extra;
};

// Throws InvalidArgument for horizon_steps = 0, a step_seconds that is not finite and > 0, a
// string setting with a newline (named by its key: `predictor`), and an extra setting whose key
// holds '=' or a newline, whose value holds a newline, or whose key is a built-in one
// (`extra.<key>`).
std::string canonical_serialization(const PlannerConfig& planner);
std::string planner_fingerprint(const PlannerConfig& planner);

// The whole pipeline: the planner's identity and the evaluator's settings.
std::string canonical_serialization(std::string_view planner_fingerprint,
                                    const EvaluationSettings& settings);
std::string pipeline_fingerprint(std::string_view planner_fingerprint,
                                 const EvaluationSettings& settings);

// Throws InvalidArgument(field, …) unless `fingerprint` is 16 lowercase hex digits.
void validate_fingerprint(std::string_view fingerprint, const std::string& field);

}  // namespace clearcert
