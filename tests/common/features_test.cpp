// features.hpp: progress and effort of a candidate.
#include "clearcert/features.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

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

TEST(CandidateFeatures, InvalidArguments) {
  EXPECT_INVALID(candidate_features({}, 0.1), "poses");
  EXPECT_INVALID(candidate_features(std::vector<Pose>{{0, 0, 0}}, 0.0), "step_seconds");
  EXPECT_INVALID(candidate_features(std::vector<Pose>{{0, 0, 0}}, NAN), "step_seconds");
  EXPECT_INVALID(candidate_features(std::vector<Pose>{{0, 0, 0}, {1, NAN, 0}}, 0.1), "poses[1].y");
}

}  // namespace
}  // namespace clearcert
