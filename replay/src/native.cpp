#include "clearcert/replay/native.hpp"

#include <algorithm>
#include <cmath>
#include <span>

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

}  // namespace

NativeSelection native_select(const EgoCandidates& candidates, const AgentFutures& nominal,
                              double dt, const NativeConfig& c) {
  const std::size_t C = candidates.count, K = candidates.steps, J = nominal.agents;
  NativeSelection out;
  out.scores.assign(C, 0.0);
  std::vector<bool> gate(C, false), ttc_ok(C, true);
  std::vector<double> progress(C, 0.0), effort(C, 0.0);
  double best_progress = 0;
  for (std::size_t i = 0; i < C; ++i) {
    const auto poses = candidates.poses.subspan(i * K, K);
    gate[i] = trajectory_signed_distance(poses, candidates.box, nominal) >= 0;
    const auto f = candidate_features(poses, dt);
    progress[i] = f.progress;
    effort[i] = f.effort;
    if (gate[i]) best_progress = std::max(best_progress, f.progress);
    for (std::size_t k = 0; k < K && gate[i] && ttc_ok[i];
         k += std::max<std::size_t>(1, c.ttc_stride)) {
      for (const double h : c.ttc_horizons) {
        const Pose ego = project(poses, k, dt, h);
        for (std::size_t j = 0; j < J; ++j) {
          if (!nominal.valid.empty() && !nominal.valid[j * K + k]) continue;
          const Pose agent = project(nominal.poses.subspan(j * K, K), k, dt, h);
          if (signed_distance(ego, candidates.box, agent, nominal.boxes[j]) < 0) {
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
    if (out.scores[i] > out.scores[out.index]) out.index = i;
  }
  return out;
}

}  // namespace clearcert::replay
