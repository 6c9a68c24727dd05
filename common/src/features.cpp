#include "clearcert/features.hpp"

#include <cmath>
#include <string>

#include "clearcert/error.hpp"

namespace clearcert {

CandidateFeatures candidate_features(std::span<const Pose> poses, double step_seconds) {
  require(!poses.empty(), "poses", "must not be empty");
  require(std::isfinite(step_seconds) && step_seconds > 0, "step_seconds",
          "must be finite and > 0");
  for (std::size_t k = 0; k < poses.size(); ++k) {
    // Runs for every candidate of every query: the field name is only built for the error.
    if (!is_finite(poses[k])) validate_pose(poses[k], "poses[" + std::to_string(k) + "]");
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
  const double inv_dt2 = 1.0 / (step_seconds * step_seconds);
  for (std::size_t k = 1; k + 1 < poses.size(); ++k) {
    const double ax = (poses[k + 1].x - 2 * poses[k].x + poses[k - 1].x) * inv_dt2;
    const double ay = (poses[k + 1].y - 2 * poses[k].y + poses[k - 1].y) * inv_dt2;
    effort += ax * ax + ay * ay;
  }
  if (poses.size() > 2) effort /= static_cast<double>(poses.size() - 2);
  return {progress, effort};
}

}  // namespace clearcert
