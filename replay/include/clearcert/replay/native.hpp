// A PDM-style native selector, the reference for the disagreement table. PDM-Closed scores a
// proposal as (multiplicative gates) × (weighted average of progress, time-to-collision and
// comfort); here the gates are one collision gate on the nominal prediction (no map, so no
// drivable-area gate):
//   score = [d*(τ, Ô_0) ≥ 0] · (w_p · progress/max progress + w_ttc · ttc_ok + w_c · comfortable)
//           / (w_p + w_ttc + w_c)
// ttc_ok: projecting ego and agents at their current velocities by each ttc horizon from
// every ttc_stride step finds no overlap; comfortable: effort ≤ comfort_effort. The native
// index is the best score, ties to the lower index.
#pragma once

#include <cstddef>
#include <vector>

#include "clearcert/trajectory.hpp"

namespace clearcert::replay {

struct NativeConfig {
  double w_progress = 5.0;
  double w_ttc = 5.0;
  double w_comfort = 2.0;
  std::vector<double> ttc_horizons{0.5, 1.0};  // seconds
  std::size_t ttc_stride = 5;                  // steps between TTC checks
  double comfort_effort = 4.0;                 // m²/s⁴ (RMS acceleration 2 m/s²)
};

struct NativeSelection {
  std::size_t index = 0;
  std::vector<double> scores;  // one per candidate, in [0, 1]
};

// `nominal` must have F = 1 (the nominal prediction).
NativeSelection native_select(const EgoCandidates& candidates, const AgentFutures& nominal,
                              double step_seconds, const NativeConfig& config = {});

}  // namespace clearcert::replay
