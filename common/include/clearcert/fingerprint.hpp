// The pipeline fingerprint: Assumption 1 of the paper, made checkable.
//
// Every setting that can change which trajectory is selected or what m̂ is goes into a
// PipelineConfig. Its canonical serialization (one "key=value" line per setting, keys sorted,
// numbers in shortest round-trip decimal form) is hashed with SHA-256; the fingerprint is the
// first 16 hex digits. The same settings give the same fingerprint on every machine and run;
// residuals and q̂ of different fingerprints never mix.
#pragma once

#include <cstddef>
#include <map>
#include <string>

#include "clearcert/geometry.hpp"
#include "clearcert/risk.hpp"
#include "clearcert/selection.hpp"

namespace clearcert {

struct PipelineConfig {
  std::string proposal_generator;  // e.g. "pdm_closed:offsets=-1,0,1;speeds=0.2..1.0"
  std::string predictor;           // e.g. "constant_velocity+maneuver_modes/v1"
  std::size_t sample_count = 0;    // N
  Statistic statistic{};
  double alpha = 10.0;
  Padding padding{};
  SelectorConfig selector{};
  std::string eligibility;  // the rule that decides which queries are evaluated
  std::size_t horizon_steps = 41;
  double step_seconds = 0.1;
  // Anything else that changes selection or m̂ (e.g. the predictor's agent limit).
  std::map<std::string, std::string> extra;
};

std::string canonical_serialization(const PipelineConfig& config);
std::string pipeline_fingerprint(const PipelineConfig& config);

}  // namespace clearcert
