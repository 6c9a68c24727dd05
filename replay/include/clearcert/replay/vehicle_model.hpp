// The ego's tracking model in a closed-loop simulation: how much of a planned trajectory the
// ego actually executes in one replanning interval.
//
// A plan is K ≥ 1 poses at step_seconds apart, plan[0] at the ego's current time (≈ its pose).
// Its speed profile comes from its displacements: segment i's length / step_seconds is the
// speed at the segment's midpoint, linear in between (and half a step beyond the ends), which
// is exact for the constant-acceleration segments the IDM proposals produce; it is 0 from the
// pose on which the plan stands still.
//
// kExact moves the ego onto the plan: the pose is the plan interpolated at `duration` (yaw the
// short way round), the speed the profile's there, the steering 0.
//
// kKinematicBicycle drives it: the pose moves as a kinematic bicycle with wheelbase
// L = wheelbase_fraction · box length (x' = v cos ψ, y' = v sin ψ, ψ' = v tan δ / L, v' = a;
// the pose is the model's reference point), integrated with `substeps` RK4 steps per interval
// under commands held over each step:
//   δ: pure pursuit toward the plan position lookahead_seconds after the current time, or the
//      first plan pose beyond it at least min_lookahead from the ego (the plan's end at most),
//      clipped to ±max_steering and moved at most max_steering_rate per second; held when the
//      target is not ahead of the ego or within 0.1 m of it (the plan stops or was overshot);
//   a: the constant acceleration that reaches the profile's speed at the end of the interval
//      in the time left, clipped to [−max_deceleration, max_acceleration]; the speed stops at
//      0, never reverses.
// So a feasible plan is followed closely, an infeasible one as closely as the limits allow.
//
// Every function validates its arguments and throws InvalidArgument (error.hpp).
#pragma once

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "clearcert/geometry.hpp"

namespace clearcert::replay {

enum class TrackingModel {
  kExact,             // the ego is where the plan says (open-loop replay)
  kKinematicBicycle,  // the ego tracks the plan under the limits below
};

// "exact" / "kinematic_bicycle".
std::string tracking_model_name(TrackingModel model);
// nullopt for any other name; the caller names the setting in its error.
std::optional<TrackingModel> parse_tracking_model(std::string_view name);

// RK4 steps of 0.1 ms at 10 Hz frames, far past any gain in accuracy: a typo such as 1e8 would
// otherwise run for days, so validate() refuses more.
inline constexpr std::size_t kMaxSubsteps = 1000;

// A passenger car's limits and the tracker's preview and resolution (kKinematicBicycle only).
struct VehicleLimits {
  double wheelbase_fraction = 0.6;  // wheelbase / length: 0.58–0.62 for passenger cars
  double max_acceleration = 3.0;    // m/s²: brisk full throttle, twice the IDM's a_max
  double max_deceleration = 8.0;    // m/s²: tyre-road limit, as ProposalConfig::max_deceleration
  double max_steering = 0.6;        // rad: road-wheel lock (34°): 4 m radius at a 2.7 m base
  double max_steering_rate = 0.7;   // rad/s: lock to centre in < 1 s, a fast power steering
  double lookahead_seconds = 0.5;   // 5 m at 10 m/s, ≈ 2 wheelbases: damped, few corners cut
  double min_lookahead = 3.0;       // m, ≥ a wheelbase: below it pure pursuit weaves when slow
  std::size_t substeps = 10;        // 10 ms steps at 0.1 s intervals: RK4 error ≪ 1 mm
};

// Throws InvalidArgument("tracking.<field>", reason) for a non-finite or non-positive value,
// a wheelbase_fraction above 1 or a max_steering of π/2 or more.
void validate(const VehicleLimits& limits);

struct VehicleState {
  Pose pose{};
  double speed = 0;     // m/s, ≥ 0
  double steering = 0;  // rad, road-wheel angle δ, |δ| ≤ max_steering
};

// The state after executing `plan` for `duration` seconds from `start` (0 ≤ duration ≤ the
// plan's length (K − 1) · step_seconds; one step in a closed loop that replans every step).
// The returned yaw is wrapped to (−π, π]. Throws InvalidArgument for a non-finite or negative
// start speed, a steering beyond max_steering, an empty or non-finite plan, step_seconds ≤ 0,
// a duration outside that range, a bad box or bad limits.
VehicleState execute_plan(const VehicleState& start, std::span<const Pose> plan,
                          double step_seconds, double duration, const Box& box, TrackingModel model,
                          const VehicleLimits& limits = {});

}  // namespace clearcert::replay
