#include "clearcert/features.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "clearcert/error.hpp"

namespace clearcert {
namespace {

constexpr double kMax = std::numeric_limits<double>::max();

}  // namespace

CandidateFeatures candidate_features(std::span<const Pose> poses, double step_seconds) {
  require(!poses.empty(), "poses", "must not be empty");
  require(std::isfinite(step_seconds) && step_seconds > 0, "step_seconds",
          "must be finite and > 0");
  for (std::size_t k = 0; k < poses.size(); ++k) {
    // Runs for every candidate of every query: the field name is only built for the error.
    if (!is_valid(poses[k])) validate_pose(poses[k], "poses[" + std::to_string(k) + "]");
  }
  double progress = 0;
  for (std::size_t k = 1; k < poses.size(); ++k) {
    // sqrt rather than hypot: steps of metres cannot overflow, and hypot costs 4× as much.
    const double dx = poses[k].x - poses[k - 1].x;
    const double dy = poses[k].y - poses[k - 1].y;
    progress += std::sqrt(dx * dx + dy * dy);
  }
  // Second differences of position are the acceleration vector: lateral offsets and speed
  // changes both cost effort.
  double effort = 0;
  // Finite poses ~1e150 m apart, a step whose square underflows or one whose inverse does
  // would give +inf or NaN (inf · 0), which the selectors reject although the query is valid:
  // the factors and both results are capped at the largest double, so a product is at worst
  // +inf and never NaN. The caps bind for no realistic query.
  const double inv_dt2 = std::min(1.0 / (step_seconds * step_seconds), kMax);
  const auto second_difference = [](double before, double at, double after) {
    return std::clamp(after - 2 * at + before, -kMax, kMax);
  };
  for (std::size_t k = 1; k + 1 < poses.size(); ++k) {
    const double ax = second_difference(poses[k - 1].x, poses[k].x, poses[k + 1].x) * inv_dt2;
    const double ay = second_difference(poses[k - 1].y, poses[k].y, poses[k + 1].y) * inv_dt2;
    effort += ax * ax + ay * ay;
  }
  if (poses.size() > 2) effort /= static_cast<double>(poses.size() - 2);
  return {std::min(progress, kMax), std::min(effort, kMax)};
}

}  // namespace clearcert
