#include "clearcert/replay/vehicle_model.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "clearcert/error.hpp"

namespace clearcert::replay {
namespace {

using State = Eigen::Vector4d;  // x, y, ψ, v

// A target this close is the end of a stopping plan: the direction to it is rounding noise,
// not a path to steer along.
constexpr double kMinPreview = 0.1;  // m
// Slower than this, a plan or the ego stands still: what remains is rounding, not driving.
constexpr double kStandstill = 1e-3;  // m/s

double wrap_angle(double a) {
  a = std::remainder(a, 2 * std::numbers::pi);  // [−π, π]
  return a <= -std::numbers::pi ? a + 2 * std::numbers::pi : a;
}

// The plan at time t, clamped to [0, (K − 1)·dt]; the yaw turns the short way.
Pose plan_pose(std::span<const Pose> plan, double dt, double t) {
  if (plan.size() == 1) return {plan[0].x, plan[0].y, wrap_angle(plan[0].yaw)};
  const double u = std::clamp(t / dt, 0.0, static_cast<double>(plan.size() - 1));
  const std::size_t i = std::min(static_cast<std::size_t>(u), plan.size() - 2);
  const double f = u - static_cast<double>(i);
  const Pose& p = plan[i];
  const Pose& q = plan[i + 1];
  return {p.x + f * (q.x - p.x), p.y + f * (q.y - p.y),
          wrap_angle(p.yaw + f * wrap_angle(q.yaw - p.yaw))};
}

// The plan's speed at time t (the header's midpoint rule).
double plan_speed(std::span<const Pose> plan, double dt, double t) {
  const auto segment_speed = [&](std::size_t i) {
    return std::hypot(plan[i + 1].x - plan[i].x, plan[i + 1].y - plan[i].y) / dt;
  };
  std::size_t moving = plan.size() - 1;  // the plan stands still from pose `moving` on
  while (moving > 0 && segment_speed(moving - 1) < kStandstill) --moving;
  // Without this the rule would average the last moving segment into the standstill and the
  // ego would creep on for a few intervals after the plan has stopped.
  if (t / dt >= static_cast<double>(moving) - 1e-9) return 0.0;
  if (moving == 1) return segment_speed(0);
  const double u = t / dt - 0.5;  // in segment-midpoint units
  const std::size_t i =
      std::min(static_cast<std::size_t>(std::max(std::floor(u), 0.0)), moving - 2);
  const double v = segment_speed(i);
  return std::max(0.0, v + (segment_speed(i + 1) - v) * (u - static_cast<double>(i)));
}

State derivative(const State& s, double steering, double acceleration, double wheelbase) {
  const double v = s[3];
  return {v * std::cos(s[2]), v * std::sin(s[2]), v * std::tan(steering) / wheelbase, acceleration};
}

State rk4_step(const State& s, double h, double steering, double acceleration, double wheelbase) {
  const auto f = [&](const State& x) { return derivative(x, steering, acceleration, wheelbase); };
  const State k1 = f(s);
  const State k2 = f(s + 0.5 * h * k1);
  const State k3 = f(s + 0.5 * h * k2);
  const State k4 = f(s + h * k3);
  return s + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

// Pure pursuit: the steering whose circle through the reference point, tangent to the heading,
// passes through `target` (curvature 2·y / d² in the vehicle frame).
double pursuit_steering(const State& s, const Eigen::Vector2d& target, double wheelbase,
                        double held) {
  const Eigen::Vector2d local = Eigen::Rotation2Dd(-s[2]) * (target - s.head<2>());
  const double d2 = local.squaredNorm();
  if (local.x() <= 0 || d2 < kMinPreview * kMinPreview) return held;
  return std::atan(wheelbase * 2.0 * local.y() / d2);
}

// The plan lookahead_seconds after time t, or the first plan pose beyond it at least
// min_lookahead from the ego (the last pose if none is): a slow plan's time preview shrinks
// below the wheelbase, where pure pursuit overcorrects and the ego weaves ever wider.
Eigen::Vector2d pursuit_target(std::span<const Pose> plan, double dt, double t,
                               const Eigen::Vector2d& ego, const VehicleLimits& limits) {
  const double preview = t + limits.lookahead_seconds;
  const Pose p = plan_pose(plan, dt, preview);
  Eigen::Vector2d target(p.x, p.y);
  for (auto k = static_cast<std::size_t>(std::ceil(preview / dt));
       k < plan.size() && (target - ego).norm() < limits.min_lookahead; ++k) {
    target = {plan[k].x, plan[k].y};
  }
  return target;
}

VehicleState track(const VehicleState& start, std::span<const Pose> plan, double dt,
                   double duration, double wheelbase, const VehicleLimits& limits) {
  if (duration == 0)
    return {{start.pose.x, start.pose.y, wrap_angle(start.pose.yaw)}, start.speed, start.steering};
  const double h = duration / static_cast<double>(limits.substeps);
  const double max_change = limits.max_steering_rate * h;
  State s(start.pose.x, start.pose.y, start.pose.yaw, start.speed);
  double steering = start.steering;
  const double v_end = plan_speed(plan, dt, duration);
  for (std::size_t i = 0; i < limits.substeps; ++i) {
    const double t = static_cast<double>(i) * h;
    const double command = std::clamp(
        pursuit_steering(s, pursuit_target(plan, dt, t, s.head<2>(), limits), wheelbase, steering),
        -limits.max_steering, limits.max_steering);
    // Both ends lie within ±max_steering, so the rate-limited step does too.
    steering += std::clamp(command - steering, -max_change, max_change);

    // Constant acceleration to the plan's end speed in the time left (P control with gain
    // 1 / time left): a fixed gain such as 2/s would close only a fifth of a 0.1 s interval's
    // speed change, and the ego would lag behind every plan it replans.
    const double a = std::clamp((v_end - s[3]) / (duration - t), -limits.max_deceleration,
                                limits.max_acceleration);
    // Braking ends at standstill: integrate only up to it, so the speed never turns negative
    // and the ego never rolls back. Below kStandstill it has stopped, or rounding would leave
    // it at 1e-17 m/s, still "moving", for ever.
    const bool stops = a < 0 && s[3] + a * h < kStandstill;
    const double moving = stops ? std::min(h, s[3] / -a) : h;
    s = rk4_step(s, moving, steering, a, wheelbase);
    s[3] = stops ? 0.0 : s[3];
  }
  return {{s[0], s[1], wrap_angle(s[2])}, s[3], steering};
}

void validate_positive(double value, std::string_view field) {
  require_finite(value, field);
  require(value > 0, field, "must be positive");
}

}  // namespace

std::string tracking_model_name(TrackingModel model) {
  return model == TrackingModel::kKinematicBicycle ? "kinematic_bicycle" : "exact";
}

std::optional<TrackingModel> parse_tracking_model(std::string_view name) {
  if (name == "exact") return TrackingModel::kExact;
  if (name == "kinematic_bicycle") return TrackingModel::kKinematicBicycle;
  return std::nullopt;
}

void validate(const VehicleLimits& l) {
  validate_positive(l.wheelbase_fraction, "tracking.wheelbase_fraction");
  require(l.wheelbase_fraction <= 1, "tracking.wheelbase_fraction",
          "must be at most 1 (the axles lie within the box)");
  validate_positive(l.max_acceleration, "tracking.max_acceleration");
  validate_positive(l.max_deceleration, "tracking.max_deceleration");
  validate_positive(l.max_steering, "tracking.max_steering");
  require(l.max_steering < std::numbers::pi / 2, "tracking.max_steering", "must be below π/2");
  validate_positive(l.max_steering_rate, "tracking.max_steering_rate");
  validate_positive(l.lookahead_seconds, "tracking.lookahead_seconds");
  validate_positive(l.min_lookahead, "tracking.min_lookahead");
  require(l.substeps >= 1, "tracking.substeps", "must be at least 1");
  require(l.substeps <= kMaxSubsteps, "tracking.substeps",
          "must be at most " + std::to_string(kMaxSubsteps));
}

VehicleState execute_plan(const VehicleState& start, std::span<const Pose> plan,
                          double step_seconds, double duration, const Box& box, TrackingModel model,
                          const VehicleLimits& limits) {
  validate(limits);
  validate_box(box, "box");
  validate_pose(start.pose, "start.pose");
  require_finite(start.speed, "start.speed");
  require(start.speed >= 0, "start.speed", "must be non-negative");
  require_finite(start.steering, "start.steering");
  require(std::abs(start.steering) <= limits.max_steering, "start.steering",
          "must be within ±tracking.max_steering");
  require(!plan.empty(), "plan", "must not be empty");
  for (std::size_t k = 0; k < plan.size(); ++k) {
    if (!is_valid(plan[k])) validate_pose(plan[k], "plan[" + std::to_string(k) + "]");
  }
  validate_positive(step_seconds, "step_seconds");
  require_finite(duration, "duration");
  require(duration >= 0, "duration", "must be non-negative");
  // Tolerance: a duration summed from steps may exceed the plan's length by rounding.
  const double length = static_cast<double>(plan.size() - 1) * step_seconds;
  require(duration <= length + 1e-9 * step_seconds, "duration",
          "must not exceed the plan's length, (poses − 1) · step_seconds");

  if (model == TrackingModel::kExact) {
    return {plan_pose(plan, step_seconds, duration), plan_speed(plan, step_seconds, duration), 0.0};
  }
  return track(start, plan, step_seconds, duration, limits.wheelbase_fraction * box.length, limits);
}

}  // namespace clearcert::replay
