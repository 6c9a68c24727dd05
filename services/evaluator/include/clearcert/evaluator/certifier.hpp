// One query, certified: the pure part of the evaluator (no DDS, no threads).
//
// Every requested pipeline shares one batched margin kernel call (candidate_margins), then
// selects with the core's select_from_margins — the same calls `clearcert replay` makes — and
// applies its own calibration view: certify(m̂, q̂, ρ), which certifies only when the view is
// OK; otherwise the certificate carries NO_CALIBRATION or STALE_CALIBRATION and certified =
// false. A query with no predicted agent (m̂ = +∞) is never certified either: it keeps its
// status, its lower bound is −∞ and, when OK, its reason names plan_time_margin.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "clearcert/evaluator/calibration_state.hpp"
#include "clearcert/evaluator/messages.hpp"
#include "clearcert/evaluator/pipeline.hpp"
#include "clearcert/v2/certificate.h"

namespace clearcert::evaluator {

struct PipelineSelection {
  std::size_t pipeline = 0;  // index into the pipelines
  std::size_t selected = 0;
  double plan_time_margin = 0;  // m̂ of the selected candidate
};

struct CertifiedQuery {
  std::vector<v2::Certificate> certificates;  // one per requested pipeline
  std::vector<PipelineSelection> selections;  // same order
};

// Pipelines a query asks for: all for an empty statistic, else the one whose statistic_name
// matches (β written otherwise is accepted, "cvar0.3" = "cvar0.30"; one with more than two
// decimals, which the name would only round, is no statistic: parse_statistic). Throws
// InvalidArgument naming
// the message's field `statistic` for a malformed, out-of-range ("cvar1.5") or unserved one.
std::vector<std::size_t> requested_pipelines(const std::string& statistic,
                                             std::span<const Pipeline> pipelines);

// `pipelines` are those of the query's planner identity. Throws InvalidArgument naming the
// message's field when the query cannot be evaluated (the caller answers INVALID_QUERY).
CertifiedQuery certify_query(const QueryView& query, std::span<const Pipeline> pipelines,
                             const CalibrationState& calibration,
                             const CalibrationSettings& settings, Clock::time_point now);

// The answer to a query that was not evaluated (`status` INVALID_QUERY or INTERNAL_ERROR,
// `reason` = "field: why"): the message's keys echoed back and one Certificate per pipeline
// the query asked for, each with its statistic and fingerprint — so an empty `statistic`
// never appears on a Certificate. When `statistic` itself is the bad field, one Certificate
// holding it as sent, with no fingerprint; when the planner identity is, `pipelines` are
// unbound (PlannerRegistry::unbound) and the fingerprints empty. Nothing certified: no margins
// (plan_time_margin NaN), q̂ +∞, lower bound −∞, calibration_version −1; η, ρ and the alias as
// configured.
std::vector<v2::Certificate> rejected_query_certificates(const v2::PlanningQuery& message,
                                                         std::span<const Pipeline> pipelines,
                                                         const CalibrationSettings& settings,
                                                         v2::CertificateStatus status,
                                                         const std::string& reason);

}  // namespace clearcert::evaluator
