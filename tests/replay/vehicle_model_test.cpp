// The ego's tracking models: exact replay of the plan, and the kinematic bicycle on straight,
// circular and infeasible plans (acceleration, braking and steering limits), in the closed
// loop the simulation runs (execute one 0.1 s step, replan or shift the plan, repeat).
#include "clearcert/replay/vehicle_model.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "clearcert/error.hpp"

namespace clearcert::replay {
namespace {

constexpr double kDt = 0.1;
constexpr Box kBox{4.5, 1.8};  // wheelbase 2.7 m at the default fraction
constexpr double kPi = std::numbers::pi;

double angle_difference(double a, double b) { return std::remainder(a - b, 2 * kPi); }

// K poses from `from` along its heading, moving s(t) = v·t + a·t²/2 until standstill.
std::vector<Pose> straight_plan(const Pose& from, double v, double a, std::size_t K = 41) {
  const double stop = a < 0 ? v / -a : INFINITY;
  std::vector<Pose> plan;
  for (std::size_t k = 0; k < K; ++k) {
    const double t = std::min(k * kDt, stop);
    const double s = v * t + 0.5 * a * t * t;
    plan.push_back({from.x + s * std::cos(from.yaw), from.y + s * std::sin(from.yaw), from.yaw});
  }
  return plan;
}

// A circle of signed radius R (left for R > 0) driven at v from `from`, K poses.
std::vector<Pose> circle_plan(const Pose& from, double radius, double v, std::size_t K = 41) {
  std::vector<Pose> plan;
  for (std::size_t k = 0; k < K; ++k) {
    const double turn = v * k * kDt / radius;
    const double fwd = radius * std::sin(turn), left = radius * (1 - std::cos(turn));
    const double c = std::cos(from.yaw), s = std::sin(from.yaw);
    plan.push_back({from.x + c * fwd - s * left, from.y + s * fwd + c * left,
                    std::remainder(from.yaw + turn, 2 * kPi)});
  }
  return plan;
}

VehicleState step(const VehicleState& state, const std::vector<Pose>& plan, std::size_t first = 0,
                  const VehicleLimits& limits = {}) {
  return execute_plan(state, std::span(plan).subspan(first), kDt, kDt, kBox,
                      TrackingModel::kKinematicBicycle, limits);
}

TEST(VehicleModel, NamesRoundTrip) {
  for (const auto m : {TrackingModel::kExact, TrackingModel::kKinematicBicycle}) {
    EXPECT_EQ(parse_tracking_model(tracking_model_name(m)), m);
  }
  EXPECT_EQ(tracking_model_name(TrackingModel::kKinematicBicycle), "kinematic_bicycle");
  EXPECT_EQ(parse_tracking_model("bicycle"), std::nullopt);
}

TEST(VehicleModel, ExactReturnsThePlanPoseAtDuration) {
  // 1 m per step (10 m/s) along x, the yaw crossing ±π between poses 1 and 2.
  const std::vector<Pose> plan{{0, 0, 3.0}, {1, 0, 3.1}, {2, 0, -3.1}, {3, 0, -3.0}};
  const VehicleState start{plan[0], 10.0, 0.1};
  const auto exact = [&](double duration) {
    return execute_plan(start, plan, kDt, duration, kBox, TrackingModel::kExact);
  };
  const VehicleState at_step = exact(0.1);
  EXPECT_DOUBLE_EQ(at_step.pose.x, 1.0);
  EXPECT_DOUBLE_EQ(at_step.pose.yaw, 3.1);
  EXPECT_NEAR(at_step.speed, 10.0, 1e-12);
  EXPECT_EQ(at_step.steering, 0.0);

  const VehicleState halfway = exact(0.15);  // the short way round: through π, not through 0
  EXPECT_NEAR(halfway.pose.x, 1.5, 1e-12);
  EXPECT_NEAR(halfway.pose.y, 0.0, 1e-12);
  EXPECT_NEAR(angle_difference(halfway.pose.yaw, kPi), 0.0, 1e-12);
  EXPECT_GT(halfway.pose.yaw, -kPi);
  EXPECT_LE(halfway.pose.yaw, kPi);

  const VehicleState end = exact(0.3);
  EXPECT_DOUBLE_EQ(end.pose.x, 3.0);
  EXPECT_DOUBLE_EQ(end.pose.yaw, -3.0);
  EXPECT_DOUBLE_EQ(exact(0.0).pose.x, 0.0);
}

TEST(VehicleModel, ExactSpeedFollowsAnAcceleratingPlan) {
  // Midpoint speeds are exact for constant acceleration: 5 + 2·t.
  const auto plan = straight_plan({0, 0, 0}, 5.0, 2.0);
  const VehicleState s =
      execute_plan({plan[0], 5.0, 0}, plan, kDt, 0.25, kBox, TrackingModel::kExact);
  EXPECT_NEAR(s.speed, 5.5, 1e-9);
  EXPECT_NEAR(s.pose.x, 0.5 * (1.04 + 1.59), 1e-12);  // halfway between poses 2 and 3
}

TEST(VehicleModel, BicycleStaysOnAStraightPlan) {
  const Pose origin{3.0, -2.0, 0.4};
  const auto plan = straight_plan(origin, 10.0, 0.0, 81);
  VehicleState state{origin, 10.0, 0};
  for (std::size_t k = 0; k < 40; ++k) state = step(state, plan, k);
  const double dx = state.pose.x - origin.x, dy = state.pose.y - origin.y;
  const double along = dx * std::cos(origin.yaw) + dy * std::sin(origin.yaw);
  const double lateral = -dx * std::sin(origin.yaw) + dy * std::cos(origin.yaw);
  EXPECT_LT(std::abs(lateral), 0.01);
  EXPECT_NEAR(along, 40.0, 0.01);
  EXPECT_NEAR(state.speed, 10.0, 1e-6);
  EXPECT_NEAR(angle_difference(state.pose.yaw, origin.yaw), 0.0, 1e-6);
}

TEST(VehicleModel, BicycleReturnsToAStraightPlanFromAnOffset) {
  // 0.5 m to the left of the plan; at 1 m/s the 0.5 s preview alone (0.5 m) would weave.
  for (const double speed : {10.0, 1.0}) {
    SCOPED_TRACE(speed);
    const auto plan = straight_plan({0, 0, 0}, speed, 0.0, 341);
    VehicleState state{{0, 0.5, 0}, speed, 0};
    double late = 0;  // the largest offset in the last 10 of 30 s
    for (std::size_t k = 0; k < 300; ++k) {
      state = step(state, plan, k);
      if (k >= 200) late = std::max(late, std::abs(state.pose.y));
    }
    EXPECT_LT(late, 0.01);
    EXPECT_LT(std::abs(state.pose.yaw), 0.001);
  }
}

TEST(VehicleModel, BicycleTracksAFeasibleCircle) {
  constexpr double kRadius = 30.0, kSpeed = 10.0;
  const auto truth = circle_plan({0, 0, 0}, kRadius, kSpeed, 141);  // 10 s + a 4 s horizon
  VehicleState state{truth[0], kSpeed, 0};
  double worst = 0;
  for (std::size_t k = 0; k < 100; ++k) {
    state = step(state, truth, k);
    const Pose& want = truth[k + 1];
    worst = std::max(worst, std::hypot(state.pose.x - want.x, state.pose.y - want.y));
  }
  EXPECT_LT(worst, 0.3);
  EXPECT_NEAR(state.steering, std::atan(0.6 * kBox.length / kRadius), 0.01);
  EXPECT_NEAR(state.speed, kSpeed, 0.01);
}

TEST(VehicleModel, AccelerationIsClippedToTheLimit) {
  const VehicleLimits limits;
  VehicleState state{{0, 0, 0.3}, 5.0, 0};
  for (int k = 0; k < 10; ++k) {
    const auto next = step(state, straight_plan(state.pose, state.speed, 10.0), 0, limits);
    EXPECT_NEAR(next.speed - state.speed, limits.max_acceleration * kDt, 1e-12);
    state = next;
  }
}

TEST(VehicleModel, HardStopIsClippedToTheLimit) {
  const VehicleLimits limits;
  const Pose here{0, 0, 0};
  for (const double demand : {-10.0, -50.0}) {
    const VehicleState next = step({here, 10.0, 0}, straight_plan(here, 10.0, demand));
    EXPECT_NEAR(10.0 - next.speed, limits.max_deceleration * kDt, 1e-12);
  }
  // A plan that does not move at all demands the same.
  const VehicleState next = step({here, 10.0, 0}, std::vector<Pose>(41, here));
  EXPECT_NEAR(10.0 - next.speed, limits.max_deceleration * kDt, 1e-12);
}

TEST(VehicleModel, SteeringRespectsAngleAndRateLimits) {
  // A 3 m radius needs atan(2.7 / 3) ≈ 0.73 rad; the turn flips side every second.
  const VehicleLimits limits;
  VehicleState state{{0, 0, 0}, 5.0, 0};
  double largest = 0, fastest = 0;
  for (int k = 0; k < 60; ++k) {
    const double radius = (k / 10) % 2 == 0 ? 3.0 : -3.0;
    const auto next = step(state, circle_plan(state.pose, radius, 5.0), 0, limits);
    EXPECT_LE(std::abs(next.steering), limits.max_steering + 1e-12);
    const double change = std::abs(next.steering - state.steering);
    EXPECT_LE(change, limits.max_steering_rate * kDt + 1e-12);
    largest = std::max(largest, std::abs(next.steering));
    fastest = std::max(fastest, change);
    state = next;
  }
  // Both limits were reached, so the checks above bound something.
  EXPECT_NEAR(largest, limits.max_steering, 1e-12);
  EXPECT_NEAR(fastest, limits.max_steering_rate * kDt, 1e-12);
}

TEST(VehicleModel, BrakingToAStopNeverReverses) {
  VehicleState state{{0, 0, 0}, 3.0, 0};
  double x = 0;
  for (int k = 0; k < 20; ++k) {
    state = step(state, straight_plan(state.pose, state.speed, -8.0));
    ASSERT_GE(state.speed, 0.0);
    ASSERT_GE(state.pose.x, x);
    x = state.pose.x;
  }
  EXPECT_EQ(state.speed, 0.0);
  EXPECT_NEAR(state.pose.x, 3.0 * 3.0 / (2 * 8.0), 0.01);
}

TEST(VehicleModel, StandingStartOnAStandingPlanStaysFinite) {
  const Pose here{1, 2, -2.0};
  const std::vector<Pose> plan(41, here);
  for (const auto model : {TrackingModel::kExact, TrackingModel::kKinematicBicycle}) {
    const VehicleState s = execute_plan({here, 0, 0.2}, plan, kDt, kDt, kBox, model);
    EXPECT_EQ(s.pose.x, here.x);
    EXPECT_EQ(s.pose.y, here.y);
    EXPECT_DOUBLE_EQ(s.pose.yaw, here.yaw);
    EXPECT_EQ(s.speed, 0.0);
    EXPECT_TRUE(std::isfinite(s.steering));
  }
}

TEST(VehicleModel, ValidateNamesTheSetting) {
  const auto field_of = [](const VehicleLimits& limits) -> std::string {
    try {
      validate(limits);
    } catch (const InvalidArgument& e) {
      return e.field() + ": " + e.reason();
    }
    return "";
  };
  EXPECT_EQ(field_of({}), "");
  EXPECT_EQ(field_of({.wheelbase_fraction = -0.6}),
            "tracking.wheelbase_fraction: must be positive");
  EXPECT_EQ(field_of({.max_steering_rate = NAN}), "tracking.max_steering_rate: must be finite");
  EXPECT_EQ(field_of({.max_steering = 2.0}), "tracking.max_steering: must be below π/2");
  EXPECT_EQ(field_of({.substeps = 0}), "tracking.substeps: must be at least 1");
}

TEST(VehicleModel, ExecutePlanValidatesItsArguments) {
  const auto plan = straight_plan({0, 0, 0}, 10.0, 0.0, 3);
  const auto field_of = [&](const VehicleState& start, double duration) -> std::string {
    try {
      execute_plan(start, plan, kDt, duration, kBox, TrackingModel::kKinematicBicycle);
    } catch (const InvalidArgument& e) {
      return e.field();
    }
    return "";
  };
  EXPECT_EQ(field_of({plan[0], 10.0, 0}, 0.2), "");
  EXPECT_EQ(field_of({plan[0], 10.0, 0}, 0.3), "duration");
  EXPECT_EQ(field_of({plan[0], -1.0, 0}, 0.1), "start.speed");
  EXPECT_EQ(field_of({plan[0], 10.0, 0.7}, 0.1), "start.steering");
  EXPECT_THROW(execute_plan({}, {}, kDt, 0, kBox, TrackingModel::kExact), InvalidArgument);
}

}  // namespace
}  // namespace clearcert::replay
