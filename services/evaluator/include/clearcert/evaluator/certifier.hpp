// One query, certified: the pure part of the evaluator (no DDS, no threads).
//
// Every requested pipeline shares one batched margin kernel call (candidate_margins), then
// selects with the core's select_from_margins — the same calls `clearcert replay` makes — and
// applies its own calibration view: certify(m̂, q̂, ρ) only when the view is OK; otherwise the
// certificate carries NO_CALIBRATION or STALE_CALIBRATION and certified = false.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "clearcert/evaluator/calibration_state.hpp"
#include "clearcert/evaluator/messages.hpp"
#include "clearcert/evaluator/pipeline.hpp"
#include "clearcert/v1/certificate.h"

namespace clearcert::evaluator {

struct PipelineSelection {
  std::size_t pipeline = 0;  // index into the pipelines
  std::size_t selected = 0;
  double plan_time_margin = 0;  // m̂ of the selected candidate
};

struct CertifiedQuery {
  std::vector<v1::Certificate> certificates;  // one per requested pipeline
  std::vector<PipelineSelection> selections;  // same order
};

// Pipelines a query asks for: all for an empty statistic, else the one whose statistic_name
// matches (any decimal β is accepted, "cvar0.3" = "cvar0.30"). Throws InvalidArgument
// ("statistic", ...) for an unknown or unserved statistic.
std::vector<std::size_t> requested_pipelines(const std::string& statistic,
                                             std::span<const Pipeline> pipelines);

// Throws InvalidArgument when the core rejects the query (the caller answers INVALID_QUERY).
CertifiedQuery certify_query(const QueryData& query, std::span<const Pipeline> pipelines,
                             const CalibrationState& calibration,
                             const CalibrationSettings& settings, Clock::time_point now);

// The answer to a rejected query: status INVALID_QUERY, `reason` = "field: why", the
// message's keys echoed back, nothing certified.
v1::Certificate invalid_query_certificate(const v1::PlanningQuery& message,
                                          const std::string& reason);

}  // namespace clearcert::evaluator
