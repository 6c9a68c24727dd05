// PDM-Closed-style proposals: every lateral offset × every IDM speed target, K poses at a fixed
// step from the ego's pose at t = 0. The lateral offset blends in over offset_ramp_seconds
// (smoothstep), the longitudinal motion along the reference path follows IDM towards
// fraction · target speed, behind the leader: the nearest agent of the nominal prediction
// ahead of the ego within its corridor (|lateral − offset| < half widths + margin).
#pragma once

#include <vector>

#include "clearcert/geometry.hpp"
#include "clearcert/replay/config.hpp"
#include "clearcert/replay/route.hpp"
#include "clearcert/trajectory.hpp"

namespace clearcert::replay {

struct EgoStart {
  Pose pose{};
  double speed = 0;
  Box box{};
  // Signed offset of the ego from the path at s = 0 (left positive) and its rate of change
  // (m/s): 0 when the path starts at the ego (the open-loop route); the ego's drift off its route
  // and its lateral velocity in closed loop. A candidate's offset moves from this state to its
  // own offset along a cubic Hermite curve over offset_ramp_seconds, which for a zero state is
  // the smoothstep of the open-loop proposals; starting with the ego's lateral velocity, a
  // candidate replanned every 0.1 s keeps moving instead of restarting from rest each time.
  double lateral = 0;
  double lateral_rate = 0;
};

// Returns offsets.size() · fractions.size() candidates, [c][k] with c = offset index ·
// fractions.size() + fraction index. `nominal` is the F = 1 nominal prediction.
std::vector<Pose> generate_proposals(const ReferencePath& path, const EgoStart& ego,
                                     double target_speed, const AgentFutures& nominal,
                                     const ProposalConfig& config);

// The IDM acceleration (unclipped) for speed v, desired speed v_target and, when gap > 0
// is finite, a leader `gap` metres ahead moving at v_leader.
double idm_acceleration(double v, double v_target, double gap, double v_leader,
                        const ProposalConfig& config);

}  // namespace clearcert::replay
