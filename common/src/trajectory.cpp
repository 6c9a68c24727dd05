#include "clearcert/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "clearcert/error.hpp"

namespace clearcert {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool present(const AgentFutures& a, std::size_t j, std::size_t k) {
  return a.valid.empty() || a.valid[j * a.steps + k] != 0;
}

void validate_single(std::span<const Pose> ego, const Box& ego_box, const AgentFutures& agents) {
  validate(EgoCandidates{1, ego.size(), ego, ego_box});
  validate(agents);
  require(agents.futures == 1, "agents.futures", "must be 1 for a single trajectory");
  require(agents.steps == ego.size(), "agents.steps", "must equal the ego trajectory's steps");
}

// Structure-of-arrays copy of the agents with the trigonometry done once per pose.
struct AgentLanes {
  std::vector<double> x, y, c, s;
};

AgentLanes lanes_of(const AgentFutures& a) {
  AgentLanes l;
  const std::size_t n = a.poses.size();
  l.x.resize(n);
  l.y.resize(n);
  l.c.resize(n);
  l.s.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    l.x[i] = a.poses[i].x;
    l.y[i] = a.poses[i].y;
    l.c[i] = std::cos(a.poses[i].yaw);
    l.s[i] = std::sin(a.poses[i].yaw);
  }
  return l;
}

}  // namespace

void validate(const EgoCandidates& ego) {
  require(ego.count > 0, "candidates", "must not be empty");
  require(ego.steps > 0, "candidates.steps", "must be > 0");
  require(ego.poses.size() == ego.count * ego.steps, "candidates.poses",
          "must hold count x steps poses");
  validate_box(ego.box, "ego_box");
  for (std::size_t i = 0; i < ego.poses.size(); ++i) {
    validate_pose(ego.poses[i], "candidates[" + std::to_string(i / ego.steps) + "].poses[" +
                                    std::to_string(i % ego.steps) + "]");
  }
}

void validate(const AgentFutures& a) {
  require(a.futures > 0, "futures", "must not be empty");
  require(a.poses.size() == a.futures * a.agents * a.steps, "agents.poses",
          "must hold futures x agents x steps poses");
  require(a.boxes.size() == a.agents, "agents.boxes", "must hold one box per agent");
  require(a.valid.empty() || a.valid.size() == a.agents * a.steps, "agents.valid",
          "must be empty or hold agents x steps flags");
  for (std::size_t j = 0; j < a.agents; ++j) {
    validate_box(a.boxes[j], "agents[" + std::to_string(j) + "].box");
  }
  const std::size_t per_future = a.agents * a.steps;
  for (std::size_t i = 0; i < a.poses.size(); ++i) {
    const std::size_t j = (i % per_future) / a.steps;
    const std::size_t k = i % a.steps;
    if (!present(a, j, k)) continue;  // absent poses carry no meaning and are never read
    validate_pose(a.poses[i], "futures[" + std::to_string(i / per_future) + "].agents[" +
                                  std::to_string(j) + "].poses[" + std::to_string(k) + "]");
  }
}

void validate(const MarginParams& params) {
  validate_padding(params.padding);
  validate_alpha(params.alpha);
}

void certified_margins(const EgoCandidates& ego, const AgentFutures& agents,
                       const MarginParams& params, std::span<double> out) {
  validate(ego);
  validate(agents);
  validate(params);
  require(agents.steps == ego.steps, "agents.steps", "must equal the candidates' steps");
  require(out.size() == ego.count * agents.futures, "out", "must hold candidates x futures values");

  const std::size_t K = ego.steps;
  const std::size_t J = agents.agents;
  const AgentLanes lanes = lanes_of(agents);
  const double slack = std::log(2.0) / params.alpha;  // h_sat − h_c ∈ [0, log2/α]
  const double ego_half_l = 0.5 * ego.box.length + params.padding.longitudinal;
  const double ego_half_w = 0.5 * ego.box.width + params.padding.lateral;

  std::vector<double> ex(K), ey(K), ec(K), es(K);
  std::vector<double> h_s(K), h_d(K);
  for (std::size_t c = 0; c < ego.count; ++c) {
    for (std::size_t k = 0; k < K; ++k) {
      const Pose& p = ego.poses[c * K + k];
      ex[k] = p.x;
      ey[k] = p.y;
      ec[k] = std::cos(p.yaw);
      es[k] = std::sin(p.yaw);
    }
    for (std::size_t f = 0; f < agents.futures; ++f) {
      double best = kInf;  // running min of h_c
      for (std::size_t j = 0; j < J; ++j) {
        const std::size_t base = (f * J + j) * K;
        const double half_l = 0.5 * agents.boxes[j].length;
        const double half_w = 0.5 * agents.boxes[j].width;
        double lowest_sat = kInf;
        for (std::size_t k = 0; k < K; ++k) {
          const double dx = lanes.x[base + k] - ex[k];
          const double dy = lanes.y[base + k] - ey[k];
          const double u_s = dx * ec[k] + dy * es[k];
          const double u_d = -dx * es[k] + dy * ec[k];
          const double cr = std::abs(lanes.c[base + k] * ec[k] + lanes.s[base + k] * es[k]);
          const double sr = std::abs(lanes.s[base + k] * ec[k] - lanes.c[base + k] * es[k]);
          const double gs = std::abs(u_s) - ego_half_l - (half_l * cr + half_w * sr);
          const double gd = std::abs(u_d) - ego_half_w - (half_l * sr + half_w * cr);
          const bool on = present(agents, j, k);
          h_s[k] = on ? gs : kInf;
          h_d[k] = on ? gd : kInf;
          lowest_sat = std::min(lowest_sat, on ? std::max(gs, gd) : kInf);
        }
        if (lowest_sat - slack >= best) continue;  // no step of this agent can lower the min
        for (std::size_t k = 0; k < K; ++k) {
          const double sat = std::max(h_s[k], h_d[k]);
          if (sat == kInf || sat - slack >= best) continue;
          best = std::min(best, smooth_margin(h_s[k], h_d[k], params.alpha));
        }
      }
      out[c * agents.futures + f] = best;
    }
  }
}

double trajectory_certified_margin(std::span<const Pose> ego, const Box& ego_box,
                                   const AgentFutures& agents, const MarginParams& params) {
  validate_single(ego, ego_box, agents);
  double out = kInf;
  certified_margins(EgoCandidates{1, ego.size(), ego, ego_box}, agents, params, {&out, 1});
  return out;
}

double trajectory_sat_margin(std::span<const Pose> ego, const Box& ego_box,
                             const AgentFutures& agents, const Padding& padding) {
  validate_single(ego, ego_box, agents);
  validate_padding(padding);
  double best = kInf;
  for (std::size_t j = 0; j < agents.agents; ++j) {
    for (std::size_t k = 0; k < ego.size(); ++k) {
      if (!present(agents, j, k)) continue;
      best = std::min(best, sat_margin(ego[k], ego_box, agents.poses[j * agents.steps + k],
                                       agents.boxes[j], padding));
    }
  }
  return best;
}

double trajectory_signed_distance(std::span<const Pose> ego, const Box& ego_box,
                                  const AgentFutures& agents) {
  validate_single(ego, ego_box, agents);
  double best = kInf;
  for (std::size_t j = 0; j < agents.agents; ++j) {
    for (std::size_t k = 0; k < ego.size(); ++k) {
      if (!present(agents, j, k)) continue;
      best = std::min(best, signed_distance(ego[k], ego_box, agents.poses[j * agents.steps + k],
                                            agents.boxes[j]));
    }
  }
  return best;
}

}  // namespace clearcert
