// A PDM-style native selector, the reference for the disagreement table. PDM-Closed scores a
// proposal as (multiplicative gates) × (weighted average of progress, time-to-collision and
// comfort); here the gates are a collision gate on the nominal prediction (optionally counting
// at-fault collisions only, see NativeConfig) and, with a map, the drivable-area gate:
//   score = [d*(τ, Ô_0) ≥ 0] · (w_p · progress/max progress + w_ttc · ttc_ok + w_c · comfortable)
//           / (w_p + w_ttc + w_c)
// ttc_ok: projecting ego and agents at their current velocities by each ttc horizon from
// every ttc_stride step finds no overlap; comfortable: effort ≤ comfort_effort. The native
// index is the best score, ties to the lower index.
#pragma once

#include <cstddef>
#include <vector>

#include "clearcert/replay/lane_map.hpp"
#include "clearcert/replay/route.hpp"
#include "clearcert/trajectory.hpp"

namespace clearcert::replay {

struct NativeConfig {
  double w_progress = 5.0;
  double w_ttc = 5.0;
  double w_comfort = 2.0;
  std::vector<double> ttc_horizons{0.5, 1.0};  // seconds
  std::size_t ttc_stride = 5;                  // steps between TTC checks
  double comfort_effort = 4.0;                 // m²/s⁴ (RMS acceleration 2 m/s²)
  // nuPlan's at-fault rule, as PDM-Closed applies it: an overlap does not fail the collision
  // gate (nor the TTC check) when the ego is stopped or the agent's centre is behind the ego's
  // (it runs into the ego from behind). Without it a follower predicted at constant velocity
  // fails every proposal, and a closed-loop ego brakes in front of it; the open-loop study
  // keeps the plain gate (its fingerprints predate the rule).
  bool at_fault_only = false;
  // Progress as PDM-Closed measures it, along the route: the station a candidate reaches on the
  // reference path, ties (scores within 1e-6) to the candidate ending closest to the centre line.
  // The plain progress is path length, which a lateral offset lengthens: in closed loop, where
  // every replanning starts off the centre line, it rewards weaving from one offset to the other.
  bool progress_along_route = false;
};

struct NativeSelection {
  std::size_t index = 0;
  std::vector<double> scores;  // one per candidate, in [0, 1]
};

// `nominal` must have F = 1 (the nominal prediction). `route` is the reference path the
// candidates follow; it is read only with progress_along_route (and required then). With a
// `map`, PDM's drivable-area gate multiplies the collision gate: a candidate scores 0 unless
// the four corners of the ego's box lie in the map's drivable area at every step.
NativeSelection native_select(const EgoCandidates& candidates, const AgentFutures& nominal,
                              double step_seconds, const NativeConfig& config = {},
                              const ReferencePath* route = nullptr, const LaneMap* map = nullptr);

// The drivable-area gate alone: every corner of `box` at every pose lies in the map's lanelets.
bool in_drivable_area(std::span<const Pose> poses, const Box& box, const LaneMap& map);

}  // namespace clearcert::replay
