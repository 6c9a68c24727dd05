// features.hpp: progress and effort of a candidate.
#include "clearcert/features.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "clearcert/geometry.hpp"
#include "test_util.hpp"

namespace clearcert {
namespace {

TEST(CandidateFeatures, ConstantSpeedStraightLine) {
  std::vector<Pose> p;
  for (int k = 0; k < 41; ++k) p.push_back({1.2 * k, 0.5, 0});  // 12 m/s at 0.1 s
  const CandidateFeatures f = candidate_features(p, 0.1);
  EXPECT_NEAR(f.progress, 48.0, 1e-12);
  EXPECT_NEAR(f.effort, 0.0, 1e-9);
}

TEST(CandidateFeatures, ConstantAccelerationCostsItsSquare) {
  // x = a t²/2 with a = 2 m/s²: every second difference is a·dt², so effort = a² = 4.
  std::vector<Pose> p;
  for (int k = 0; k < 11; ++k) {
    const double t = 0.1 * k;
    p.push_back({t * t, 0, 0});
  }
  const CandidateFeatures f = candidate_features(p, 0.1);
  EXPECT_NEAR(f.progress, 1.0, 1e-12);
  EXPECT_NEAR(f.effort, 4.0, 1e-9);
  // A lateral acceleration costs the same.
  for (auto& pose : p) std::swap(pose.x, pose.y);
  EXPECT_NEAR(candidate_features(p, 0.1).effort, 4.0, 1e-9);
}

TEST(CandidateFeatures, PathLengthFollowsTheCurve) {
  // A 3-4-5 dog-leg: 5 m then 5 m.
  const std::vector<Pose> p = {{0, 0, 0}, {3, 4, 0}, {6, 0, 0}};
  const CandidateFeatures f = candidate_features(p, 1.0);
  EXPECT_NEAR(f.progress, 10.0, 1e-12);
  EXPECT_NEAR(f.effort, 64.0, 1e-12);  // second difference (0, −8)
  EXPECT_EQ(candidate_features(std::vector<Pose>{{1, 2, 3}}, 0.1).progress, 0.0);
}

// Found by tests/fuzz/planning_query_fuzz: valid input (finite poses, a finite positive step)
// gave +inf or NaN, which select_trajectory then rejected naming candidates[c].progress or
// .effort, fields no query has. Both features are now capped at the largest double. Poses
// have since been bounded by kMaxCoordinate, so only the step can still make them overflow.
TEST(CandidateFeatures, FiniteForEveryValidInput) {
  constexpr double kMax = std::numeric_limits<double>::max();
  constexpr double kFar = kMaxCoordinate;
  const auto finite = [](const CandidateFeatures& f) {
    return std::isfinite(f.progress) && std::isfinite(f.effort);
  };
  const std::vector<Pose> far = {{kFar, -kFar, -4}, {-kFar, kFar, -4}, {kFar, -kFar, -4}};
  EXPECT_TRUE(finite(candidate_features(far, 0.1)));
  EXPECT_DOUBLE_EQ(candidate_features(far, 0.1).progress, 2 * std::sqrt(8.0) * kFar);
  const std::vector<Pose> extreme = {{0, 0, 0}, {kFar, 0, 0}, {-kFar, 0, 0}, {kFar, 0, 0}};
  // A step whose square underflows to 0 (inf · 0), or whose inverse square does (0 · inf).
  EXPECT_EQ(candidate_features(extreme, 4.9e-324).effort, kMax);
  EXPECT_TRUE(finite(candidate_features(extreme, 1.6e308)));
  const std::vector<Pose> still = {{1, 1, 0}, {1, 1, 0}, {1, 1, 0}, {2, 1, 0}};
  const CandidateFeatures tiny = candidate_features(still, 4.9e-324);
  EXPECT_TRUE(finite(tiny));
  EXPECT_EQ(tiny.effort, kMax);
  // Nothing changes where nothing overflows.
  EXPECT_NEAR(candidate_features(still, 0.1).effort, 5000.0, 1e-9);  // second differences 0 and 1 m
}

TEST(CandidateFeatures, InvalidArguments) {
  EXPECT_INVALID(candidate_features({}, 0.1), "poses");
  EXPECT_INVALID(candidate_features(std::vector<Pose>{{0, 0, 0}}, 0.0), "step_seconds");
  EXPECT_INVALID(candidate_features(std::vector<Pose>{{0, 0, 0}}, NAN), "step_seconds");
  EXPECT_INVALID(candidate_features(std::vector<Pose>{{0, 0, 0}, {1, NAN, 0}}, 0.1), "poses[1].y");
  EXPECT_INVALID(candidate_features(std::vector<Pose>{{0, 0, 0}, {2.5e291, 0, 0}}, 0.1),
                 "poses[1].x");
}

}  // namespace
}  // namespace clearcert
