#include "clearcert/replay/native.hpp"

#include <algorithm>
#include <cmath>
#include <span>

#include "clearcert/error.hpp"
#include "clearcert/features.hpp"
#include "clearcert/geometry.hpp"

namespace clearcert::replay {
namespace {

// Pose k projected `horizon` seconds ahead at the velocity of steps k → k+1 (k−1 → k at the
// end).
Pose project(std::span<const Pose> poses, std::size_t k, double dt, double horizon) {
  const std::size_t a = k + 1 < poses.size() ? k : (k > 0 ? k - 1 : k);
  const std::size_t b = std::min(a + 1, poses.size() - 1);
  if (a == b) return poses[k];
  const double vx = (poses[b].x - poses[a].x) / dt, vy = (poses[b].y - poses[a].y) / dt;
  return {poses[k].x + vx * horizon, poses[k].y + vy * horizon, poses[k].yaw};
}

// False only when the boxes cannot overlap: their centres are farther apart than the sum of
// their circumscribed radii. Skips the exact test for the far pairs, which are nearly all.
bool may_overlap(const Pose& a, const Box& box_a, const Pose& b, const Box& box_b) {
  const double reach =
      0.5 * (std::hypot(box_a.length, box_a.width) + std::hypot(box_b.length, box_b.width));
  const double dx = a.x - b.x, dy = a.y - b.y;
  return dx * dx + dy * dy < reach * reach;
}

bool overlaps(const Pose& a, const Box& box_a, const Pose& b, const Box& box_b) {
  return may_overlap(a, box_a, b, box_b) && signed_distance(a, box_a, b, box_b) < 0;
}

// The plain collision gate, d*(τ, Ô_0) ≥ 0: no overlap with any agent at any step.
bool passes_gate(std::span<const Pose> poses, const Box& box, const AgentFutures& nominal) {
  const std::size_t K = poses.size();
  for (std::size_t j = 0; j < nominal.agents; ++j) {
    for (std::size_t k = 0; k < K; ++k) {
      if (!nominal.valid.empty() && !nominal.valid[j * K + k]) continue;
      if (overlaps(poses[k], box, nominal.poses[j * K + k], nominal.boxes[j])) return false;
    }
  }
  return true;
}

// Speed of the ego at step k, from its displacement.
double speed_at(std::span<const Pose> poses, std::size_t k, double dt) {
  const std::size_t a = k + 1 < poses.size() ? k : (k > 0 ? k - 1 : k);
  const std::size_t b = std::min(a + 1, poses.size() - 1);
  return a == b ? 0.0 : std::hypot(poses[b].x - poses[a].x, poses[b].y - poses[a].y) / dt;
}

// An overlap the ego is to blame for: the ego moves and the agent is not behind it.
bool at_fault(const Pose& ego, double ego_speed, const Pose& agent) {
  constexpr double kStopped = 0.1;  // m/s
  if (ego_speed < kStopped) return false;
  const double ahead =
      (agent.x - ego.x) * std::cos(ego.yaw) + (agent.y - ego.y) * std::sin(ego.yaw);
  return ahead >= 0;
}

// The collision gate with the at-fault rule: no at-fault overlap with any agent at any step.
bool passes_at_fault_gate(std::span<const Pose> poses, const Box& box, const AgentFutures& nominal,
                          double dt) {
  const std::size_t K = poses.size();
  for (std::size_t k = 0; k < K; ++k) {
    for (std::size_t j = 0; j < nominal.agents; ++j) {
      if (!nominal.valid.empty() && !nominal.valid[j * K + k]) continue;
      const Pose& agent = nominal.poses[j * K + k];
      if (overlaps(poses[k], box, agent, nominal.boxes[j]) &&
          at_fault(poses[k], speed_at(poses, k, dt), agent)) {
        return false;
      }
    }
  }
  return true;
}

}  // namespace

bool in_drivable_area(std::span<const Pose> poses, const Box& box, const LaneMap& map) {
  const double hl = 0.5 * box.length, hw = 0.5 * box.width;
  for (const Pose& p : poses) {
    const Eigen::Vector2d c(p.x, p.y), f(std::cos(p.yaw), std::sin(p.yaw)), l(-f.y(), f.x());
    for (const double a : {hl, -hl}) {
      for (const double b : {hw, -hw}) {
        if (!map.drivable(c + a * f + b * l)) return false;
      }
    }
  }
  return true;
}

NativeSelection native_select(const EgoCandidates& candidates, const AgentFutures& nominal,
                              double dt, const NativeConfig& c, const ReferencePath* route,
                              const LaneMap* map) {
  const std::size_t C = candidates.count, K = candidates.steps, J = nominal.agents;
  require(!c.progress_along_route || route != nullptr, "route",
          "is required for progress along the route");
  NativeSelection out;
  out.scores.assign(C, 0.0);
  std::vector<bool> gate(C, false), ttc_ok(C, true);
  std::vector<double> progress(C, 0.0), effort(C, 0.0), off_centre(C, 0.0);
  double best_progress = 0;
  for (std::size_t i = 0; i < C; ++i) {
    const auto poses = candidates.poses.subspan(i * K, K);
    gate[i] = c.at_fault_only ? passes_at_fault_gate(poses, candidates.box, nominal, dt)
                              : passes_gate(poses, candidates.box, nominal);
    if (map && gate[i]) gate[i] = in_drivable_area(poses, candidates.box, *map);
    const auto f = candidate_features(poses, dt);
    progress[i] = f.progress;
    if (c.progress_along_route) {
      const auto end = route->project(poses[K - 1].x, poses[K - 1].y);
      progress[i] = std::max(0.0, end.s - route->project(poses[0].x, poses[0].y).s);
      off_centre[i] = std::abs(end.lateral);
    }
    effort[i] = f.effort;
    if (gate[i]) best_progress = std::max(best_progress, progress[i]);
    for (std::size_t k = 0; k < K && gate[i] && ttc_ok[i];
         k += std::max<std::size_t>(1, c.ttc_stride)) {
      for (const double h : c.ttc_horizons) {
        const Pose ego = project(poses, k, dt, h);
        for (std::size_t j = 0; j < J; ++j) {
          if (!nominal.valid.empty() && !nominal.valid[j * K + k]) continue;
          const Pose agent = project(nominal.poses.subspan(j * K, K), k, dt, h);
          if (overlaps(ego, candidates.box, agent, nominal.boxes[j]) &&
              (!c.at_fault_only || at_fault(ego, speed_at(poses, k, dt), agent))) {
            ttc_ok[i] = false;
            break;
          }
        }
        if (!ttc_ok[i]) break;
      }
    }
  }
  const double w_sum = c.w_progress + c.w_ttc + c.w_comfort;
  for (std::size_t i = 0; i < C; ++i) {
    if (!gate[i]) continue;
    const double p = best_progress > 0 ? progress[i] / best_progress : 1.0;
    out.scores[i] = (c.w_progress * p + c.w_ttc * (ttc_ok[i] ? 1.0 : 0.0) +
                     c.w_comfort * (effort[i] <= c.comfort_effort ? 1.0 : 0.0)) /
                    w_sum;
    if (!c.progress_along_route) {
      if (out.scores[i] > out.scores[out.index]) out.index = i;
    } else {
      // Scores this close are ties: about 0.1 mm of progress over a 40 m horizon.
      constexpr double kTie = 1e-6;
      const double lead = out.scores[i] - out.scores[out.index];
      if (lead > kTie || (lead >= -kTie && off_centre[i] < off_centre[out.index])) out.index = i;
    }
  }
  return out;
}

}  // namespace clearcert::replay
