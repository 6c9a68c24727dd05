#include "clearcert/selection.hpp"

#include <cmath>
#include <string>

#include "clearcert/error.hpp"

namespace clearcert {
namespace {

void validate_candidates(std::span<const CandidateEvaluation> candidates) {
  require(!candidates.empty(), "candidates", "must not be empty");
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    const CandidateEvaluation& c = candidates[i];
    const std::string f = "candidates[" + std::to_string(i) + "]";
    require(!std::isnan(c.plan_time_margin), f + ".plan_time_margin", "must not be NaN");
    require(std::isfinite(c.progress), f + ".progress", "must be finite");
    require(std::isfinite(c.effort), f + ".effort", "must be finite");
    require(!std::isnan(c.native_score), f + ".native_score", "must not be NaN");
  }
}

Selection safety_gate(const SelectorConfig& config, std::span<const CandidateEvaluation> cands) {
  std::optional<std::size_t> best;
  for (std::size_t i = 0; i < cands.size(); ++i) {
    if (cands[i].plan_time_margin < config.gate) continue;
    if (!best) {
      best = i;
      continue;
    }
    const CandidateEvaluation& b = cands[*best];
    const double gain = cands[i].progress - b.progress;
    if (gain > config.progress_tolerance ||
        (gain >= -config.progress_tolerance && cands[i].effort < b.effort)) {
      best = i;
    }
  }
  if (best) return {*best, false};
  std::size_t safest = 0;
  for (std::size_t i = 1; i < cands.size(); ++i) {
    if (cands[i].plan_time_margin > cands[safest].plan_time_margin) safest = i;
  }
  return {safest, true};
}

Selection intervention(const SelectorConfig& config, std::span<const CandidateEvaluation> cands,
                       std::size_t native) {
  if (cands[native].plan_time_margin >= config.gate) return {native, false};
  std::optional<std::size_t> best;
  for (std::size_t i = 0; i < cands.size(); ++i) {
    if (cands[i].plan_time_margin < config.gate) continue;
    if (!best || cands[i].native_score > cands[*best].native_score) best = i;
  }
  if (best) return {*best, false};
  return {native, true};
}

}  // namespace

std::string selector_name(SelectorKind kind) {
  return kind == SelectorKind::kSafetyGate ? "safety_gate" : "intervention";
}

SelectorKind parse_selector(const std::string& name) {
  if (name == "safety_gate") return SelectorKind::kSafetyGate;
  if (name == "intervention") return SelectorKind::kIntervention;
  throw InvalidArgument("selector",
                        "must be \"safety_gate\" or \"intervention\", got \"" + name + "\"");
}

void validate(const SelectorConfig& config) {
  require(std::isfinite(config.gate), "selector.gate", "must be finite");
  require(std::isfinite(config.progress_tolerance) && config.progress_tolerance >= 0,
          "selector.progress_tolerance", "must be finite and >= 0");
}

Selection select_trajectory(const SelectorConfig& config,
                            std::span<const CandidateEvaluation> candidates,
                            std::optional<std::size_t> native_index) {
  validate(config);
  validate_candidates(candidates);
  if (native_index) {
    require(*native_index < candidates.size(), "native_index", "must index a candidate");
  }
  if (config.kind == SelectorKind::kSafetyGate) return safety_gate(config, candidates);
  require(native_index.has_value(), "native_index", "is required by the intervention selector");
  return intervention(config, candidates, *native_index);
}

}  // namespace clearcert
