#include "clearcert/replay/predictor.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>

#include "clearcert/replay/lane_route.hpp"
#include "clearcert/replay/route.hpp"
#include "clearcert/rng.hpp"

namespace clearcert::replay {
namespace {

double wrap_angle(double a) { return std::remainder(a, 2.0 * std::numbers::pi); }

struct Trend {
  double acceleration = 0;
  double yaw_rate = 0;
};

// Acceleration and yaw rate over the agent's history (0 when it spans < 0.3 s).
Trend history_trend(std::span<const TrackState> states) {
  const TrackState& now = states.back();
  const TrackState& then = states.front();
  const double span = now.time - then.time;
  if (span < 0.3) return {};
  const double v_now = std::hypot(now.vx, now.vy);
  const double v_then = std::hypot(then.vx, then.vy);
  return {std::clamp((v_now - v_then) / span, -4.0, 3.0),
          std::clamp(wrap_angle(now.pose.yaw - then.pose.yaw) / span, -0.6, 0.6)};
}

double smoothstep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3.0 - 2.0 * u);
}

constexpr double kLateralSettleSeconds = 2.0;

// A successor chain from `start` drawn uniformly at every fork, `length` metres of centre line
// beyond `station` (or to a dead end), as a path.
ReferencePath draw_lane_path(const LaneMap& map, const LaneletProjection& start, double length,
                             Rng& rng) {
  std::vector<std::size_t> chain{start.lanelet};
  double ahead = map.lanelet(start.lanelet).length() - start.station;
  for (std::size_t guard = 0; ahead < length && guard < 100; ++guard) {
    const auto& next = map.lanelet(chain.back()).successors;
    if (next.empty()) break;
    const auto pick =
        std::min(next.size() - 1,
                 static_cast<std::size_t>(rng.uniform() * static_cast<double>(next.size())));
    chain.push_back(next[pick]);
    ahead += map.lanelet(next[pick]).length();
  }
  const auto centre = chain_centre_line(map, chain, start.station);
  return ReferencePath(centre, centre.back().yaw);
}

}  // namespace

std::vector<Pose> predict(std::span<const AgentHistory> agents, const PredictorConfig& c,
                          std::size_t steps, double dt, std::uint64_t window_seed,
                          const LaneMap* map) {
  const std::size_t J = agents.size(), K = steps, F = 1 + c.samples;
  std::vector<Pose> out(F * J * K);
  const double w_total = c.w_constant_velocity + c.w_history_trend + c.w_brake + c.w_turn;
  for (std::size_t j = 0; j < J; ++j) {
    const TrackState& now = agents[j].states.back();
    for (std::size_t k = 0; k < K; ++k) {
      const double t = k * dt;
      out[j * K + k] = {now.pose.x + now.vx * t, now.pose.y + now.vy * t, now.pose.yaw};
    }
    const Trend trend = history_trend(agents[j].states);
    Rng rng(mix_seed(window_seed, static_cast<std::uint64_t>(agents[j].id)));
    const double speed0 = std::hypot(now.vx, now.vy);
    const auto lane = map ? map->match(now.pose) : std::nullopt;
    // Far enough for any speed a sample is likely to reach (3 m/s² more); beyond, the path's ray.
    const double horizon = dt * static_cast<double>(K);
    const double lane_length = std::min(c.max_speed, speed0 + 3.0 * horizon) * horizon + 10.0;
    for (std::size_t f = 1; f < F; ++f) {
      double a = 0, w = 0;
      std::optional<ReferencePath> path;
      const double u = rng.uniform() * w_total;
      if (u < c.w_constant_velocity) {
      } else if (u < c.w_constant_velocity + c.w_history_trend) {
        a = trend.acceleration;
        w = trend.yaw_rate;
      } else if (u < c.w_constant_velocity + c.w_history_trend + c.w_brake) {
        a = -rng.uniform(c.brake_min, c.brake_max);
      } else if (lane) {
        path = draw_lane_path(*map, *lane, lane_length, rng);
      } else {
        w = rng.uniform(c.turn_min, c.turn_max) * (rng.uniform() < 0.5 ? -1.0 : 1.0);
      }
      a += c.initial_accel_sigma * rng.normal();
      w += c.initial_yaw_rate_sigma * rng.normal();
      double x = now.pose.x, y = now.pose.y, heading = now.pose.yaw, v = speed0;
      Pose* row = &out[(f * J + j) * K];
      row[0] = now.pose;
      const double sq = std::sqrt(dt);
      double s = 0;
      for (std::size_t k = 1; k < K; ++k) {
        const double v_next = std::clamp(v + a * dt, 0.0, c.max_speed);
        const double v_mid = 0.5 * (v + v_next);
        if (path) {  // lane following: along the centre line, the offset settling to 0
          s += v_mid * dt;
          v = v_next;
          const auto p = path->at(s);
          const double d = lane->lateral *
                           (1.0 - smoothstep(static_cast<double>(k) * dt / kLateralSettleSeconds));
          row[k] = {p.x - std::sin(p.heading) * d, p.y + std::cos(p.heading) * d, p.heading};
          a += c.accel_jerk_sigma * sq * rng.normal();
          continue;
        }
        // A vehicle turns only while it moves: the yaw rate fades out below 1 m/s.
        heading += w * dt * std::min(1.0, v_mid);
        x += v_mid * std::cos(heading) * dt;
        y += v_mid * std::sin(heading) * dt;
        v = v_next;
        row[k] = {x, y, heading};
        a += c.accel_jerk_sigma * sq * rng.normal();
        w += c.yaw_accel_sigma * sq * rng.normal();
      }
    }
  }
  return out;
}

}  // namespace clearcert::replay
