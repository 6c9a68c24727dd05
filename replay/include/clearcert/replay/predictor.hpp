// The plan-time predictor: the nominal future and N sampled joint futures of the agents the
// planner sees, from their history only (docs/replay.md states the model).
//
// Nominal (future 0): constant velocity (vx, vy), constant heading. Samples (1..N): each agent
// draws a maneuver mode — constant velocity, history trend (the acceleration and yaw rate of
// its last second), braking, or turning left/right — then integrates a unicycle whose
// acceleration and yaw rate follow random walks. Agents are sampled independently; each
// agent's draws come from its own generator seeded by (window seed, agent id), so a sample
// does not depend on which other agents are present or in which order.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "clearcert/geometry.hpp"
#include "clearcert/replay/config.hpp"
#include "clearcert/replay/lane_map.hpp"
#include "clearcert/replay/tracks.hpp"

namespace clearcert::replay {

// What the predictor may read of one agent: its box and its states up to t = 0 (the last).
struct AgentHistory {
  std::int64_t id = 0;
  Box box{};
  std::span<const TrackState> states;  // increasing time, last = t = 0, first ≥ t − history
};

// poses[(f · J + j) · steps + k] for f ∈ [0, 1 + samples), every (j, k) valid.
//
// With a `map` the turn mode becomes lane following for an agent that map.match() places in a
// lanelet: it draws a successor chain (uniformly at each fork, so a path's weight is the product
// of 1/branching) long enough for the horizon, and drives along its centre line — speed from the
// same acceleration process, its lateral offset at t = 0 settling to 0 over 2 s (smoothstep),
// heading that of the centre line. An agent in no lanelet keeps the turn mode.
std::vector<Pose> predict(std::span<const AgentHistory> agents, const PredictorConfig& config,
                          std::size_t steps, double step_seconds, std::uint64_t window_seed,
                          const LaneMap* map = nullptr);

}  // namespace clearcert::replay
