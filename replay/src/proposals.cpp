#include "clearcert/replay/proposals.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace clearcert::replay {
namespace {

double smoothstep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3.0 - 2.0 * u);
}

// The lateral offset at u = t / ramp of a candidate moving from (from, rate) to `to`: the cubic
// Hermite curve, exactly to · smoothstep(u) (the open-loop proposals) when it starts at rest.
double blend(double from, double rate_times_ramp, double to, double u) {
  if (from == 0.0 && rate_times_ramp == 0.0) return to * smoothstep(u);
  u = std::clamp(u, 0.0, 1.0);
  const double u2 = u * u, u3 = u2 * u;
  return (2 * u3 - 3 * u2 + 1) * from + (u3 - 2 * u2 + u) * rate_times_ramp +
         (3 * u2 - 2 * u3) * to;
}

// The nominal agents as the IDM sees them: station, lateral offset and along-path speed per
// (agent, step), computed once for all candidates.
struct PathTrack {
  std::vector<double> s, lateral, speed;  // [j][k]
};

PathTrack project_agents(const ReferencePath& path, const AgentFutures& nominal,
                         double step_seconds) {
  const std::size_t J = nominal.agents, K = nominal.steps;
  PathTrack out;
  out.s.resize(J * K);
  out.lateral.resize(J * K);
  out.speed.assign(J * K, 0.0);
  for (std::size_t j = 0; j < J; ++j) {
    for (std::size_t k = 0; k < K; ++k) {
      const Pose& p = nominal.poses[j * K + k];
      const auto proj = path.project(p.x, p.y);
      out.s[j * K + k] = proj.s;
      out.lateral[j * K + k] = proj.lateral;
    }
    for (std::size_t k = 0; k < K; ++k) {
      const std::size_t a = k + 1 < K ? k : (k > 0 ? k - 1 : k);
      const std::size_t b = a + 1 < K ? a + 1 : a;
      out.speed[j * K + k] = b > a ? (out.s[j * K + b] - out.s[j * K + a]) / step_seconds : 0.0;
    }
  }
  return out;
}

}  // namespace

double idm_acceleration(double v, double v_target, double gap, double v_leader,
                        const ProposalConfig& c) {
  double a = 1.0 - std::pow(std::max(v, 0.0) / v_target, c.idm_exponent);
  if (std::isfinite(gap)) {
    const double desired =
        c.idm_min_gap +
        std::max(0.0,
                 v * c.idm_headway + v * (v - v_leader) / (2.0 * std::sqrt(c.idm_a_max * c.idm_b)));
    const double g = std::max(gap, 0.01);
    a -= (desired / g) * (desired / g);
  }
  return c.idm_a_max * a;
}

std::vector<Pose> generate_proposals(const ReferencePath& path, const EgoStart& ego,
                                     double target_speed, const AgentFutures& nominal,
                                     const ProposalConfig& c) {
  const std::size_t K = c.steps;
  const double dt = c.step_seconds;
  const std::size_t J = nominal.agents;
  const PathTrack agents = project_agents(path, nominal, dt);
  const bool have_valid = !nominal.valid.empty();
  std::vector<Pose> out;
  out.reserve(c.lateral_offsets.size() * c.speed_fractions.size() * K);
  std::vector<double> station(K);
  for (const double offset : c.lateral_offsets) {
    for (const double fraction : c.speed_fractions) {
      const double v_target = std::max(fraction * target_speed, 0.1);
      double s = 0, v = ego.speed;
      for (std::size_t k = 0; k < K; ++k) {
        station[k] = s;
        if (k + 1 == K) break;
        const double lateral_now = blend(ego.lateral, ego.lateral_rate * c.offset_ramp_seconds,
                                         offset, k * dt / c.offset_ramp_seconds);
        // Leader: the closest nominal agent ahead in the candidate's corridor at this step.
        double gap = std::numeric_limits<double>::infinity(), v_leader = 0;
        for (std::size_t j = 0; j < J; ++j) {
          if (have_valid && !nominal.valid[j * K + k]) continue;
          const std::size_t i = j * K + k;
          const Box& b = nominal.boxes[j];
          const double corridor = 0.5 * (ego.box.width + b.width) + c.leader_lateral_margin;
          if (std::abs(agents.lateral[i] - lateral_now) >= corridor) continue;
          const double g = agents.s[i] - s - 0.5 * (ego.box.length + b.length);
          if (agents.s[i] <= s || g >= gap) continue;
          gap = g;
          v_leader = agents.speed[i];
        }
        const double a = std::clamp(idm_acceleration(v, v_target, gap, v_leader, c),
                                    -c.max_deceleration, c.idm_a_max);
        const double v_next = std::max(0.0, v + a * dt);
        s += 0.5 * (v + v_next) * dt;
        v = v_next;
      }
      const std::size_t first = out.size();
      for (std::size_t k = 0; k < K; ++k) {
        const auto p = path.at(station[k]);
        const double lateral = blend(ego.lateral, ego.lateral_rate * c.offset_ramp_seconds, offset,
                                     k * dt / c.offset_ramp_seconds);
        const double x = p.x - std::sin(p.heading) * lateral;
        const double y = p.y + std::cos(p.heading) * lateral;
        double yaw = p.heading;
        if (k == 0) {
          yaw = ego.pose.yaw;
        } else {
          const Pose& prev = out[first + k - 1];
          const double dx = x - prev.x, dy = y - prev.y;
          if (dx * dx + dy * dy > 0.05 * 0.05)
            yaw = std::atan2(dy, dx);
          else
            yaw = prev.yaw;
        }
        out.push_back({k == 0 ? ego.pose.x : x, k == 0 ? ego.pose.y : y, yaw});
      }
    }
  }
  return out;
}

}  // namespace clearcert::replay
