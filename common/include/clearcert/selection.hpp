// The fixed selection pipeline σ of section IV-B, as data.
//
// A selector maps per-candidate evaluations to the index of the trajectory to execute. It is
// part of what is calibrated (Assumption 1), so its settings enter the pipeline fingerprint.
#pragma once

#include <cstddef>
#include <optional>
#include <span>
#include <string>

namespace clearcert {

struct CandidateEvaluation {
  double plan_time_margin;  // m̂
  double progress;          // metres along the route (candidate_features)
  double effort;            // comfort cost (candidate_features)
  double native_score = 0;  // the planner's own score, larger is better
};

enum class SelectorKind {
  // The paper's offline rule: among m̂ ≥ gate, most progress, then least effort; if none
  // passes, the largest m̂ (flagged as fallback).
  kSafetyGate,
  // The closed-loop intervention rule: keep the native choice when its m̂ ≥ gate, else the
  // best native score among m̂ ≥ gate, else keep native (flagged as fallback).
  kIntervention,
};

struct SelectorConfig {
  SelectorKind kind = SelectorKind::kSafetyGate;
  double gate = 0.0;
  // Progress values within this many metres count as equal, so that effort decides between
  // near-identical proposals instead of rounding noise.
  double progress_tolerance = 1e-6;
};

std::string selector_name(SelectorKind kind);  // "safety_gate", "intervention"
SelectorKind parse_selector(const std::string& name);  // throws InvalidArgument
void validate(const SelectorConfig& config);

struct Selection {
  std::size_t index;
  bool fallback;  // no candidate passed the gate
};

// Ties are broken by the lower index, so the result is a pure function of its inputs.
// kIntervention requires native_index. Throws InvalidArgument for an empty candidate set,
// a NaN evaluation, or a native index out of range.
Selection select_trajectory(const SelectorConfig& config,
                            std::span<const CandidateEvaluation> candidates,
                            std::optional<std::size_t> native_index = std::nullopt);

}  // namespace clearcert
