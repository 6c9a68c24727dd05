#include "clearcert/replay/lane_route.hpp"

#include <cmath>
#include <limits>
#include <numbers>

namespace clearcert::replay {
namespace {

double heading_between(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return std::atan2(b.y() - a.y(), b.x() - a.x());
}

// The successor that turns least: the smallest change from the end heading of `from` to the
// chord of the successor's centre line. Ties to the lower index. nullopt at a dead end.
std::optional<std::size_t> straightest(const LaneMap& map, std::size_t from) {
  const Lanelet& l = map.lanelet(from);
  const auto n = l.centre.cols();
  const double end = heading_between(l.centre.col(n - 2), l.centre.col(n - 1));
  std::optional<std::size_t> best;
  double best_turn = std::numeric_limits<double>::infinity();
  for (std::size_t s : l.successors) {
    const Lanelet& next = map.lanelet(s);
    const double chord =
        heading_between(next.centre.col(0), next.centre.col(next.centre.cols() - 1));
    const double turn = std::abs(std::remainder(chord - end, 2 * std::numbers::pi));
    if (turn < best_turn) {
      best_turn = turn;
      best = s;
    }
  }
  return best;
}

bool is_neighbour(const Lanelet& a, std::size_t b) {
  return a.left_neighbour == b || a.right_neighbour == b;
}

// Centre points of `l` with station in (from, ∞), appended with their headings.
void append(const Lanelet& l, double from, std::vector<Pose>& out) {
  for (Eigen::Index i = 0; i + 1 < l.centre.cols(); ++i) {
    const double h = heading_between(l.centre.col(i), l.centre.col(i + 1));
    if (l.centre_station[static_cast<std::size_t>(i)] > from) {
      out.push_back({l.centre(0, i), l.centre(1, i), h});
    }
  }
  const auto n = l.centre.cols();
  out.push_back({l.centre(0, n - 1), l.centre(1, n - 1),
                 heading_between(l.centre.col(n - 2), l.centre.col(n - 1))});
}

// The centre-line point at `station` of `l`.
Eigen::Vector2d point_at_station(const Lanelet& l, double station) {
  const auto& s = l.centre_station;
  for (std::size_t i = 0; i + 1 < s.size(); ++i) {
    if (station <= s[i + 1]) {
      const double len = s[i + 1] - s[i];
      const double t = len > 0 ? std::max(0.0, station - s[i]) / len : 0.0;
      const auto a = static_cast<Eigen::Index>(i);
      return l.centre.col(a) + t * (l.centre.col(a + 1) - l.centre.col(a));
    }
  }
  return l.centre.col(l.centre.cols() - 1);
}

}  // namespace

std::vector<Pose> chain_centre_line(const LaneMap& map, std::span<const std::size_t> chain,
                                    double station) {
  const Lanelet& first = map.lanelet(chain.front());
  const Eigen::Vector2d foot = point_at_station(first, station);
  std::vector<Pose> out{{foot.x(), foot.y(), 0.0}};
  append(first, station, out);
  for (std::size_t i = 1; i < chain.size(); ++i) append(map.lanelet(chain[i]), 0.0, out);
  return out;
}

const char* route_source_name(RouteSource source) {
  switch (source) {
    case RouteSource::kLoggedPath:
      return "logged_path";
    case RouteSource::kGoal:
      return "goal";
    case RouteSource::kAhead:
      return "ahead";
    case RouteSource::kOffMap:
      return "off_map";
  }
  return "?";
}

LaneRoute lane_route(const LaneMap& map, const Pose& ego, const Pose& goal,
                     const MapConfig& config) {
  LaneRoute out;
  const Eigen::Vector2d p(ego.x, ego.y);
  const auto start = map.match(ego);
  if (!start) {
    out.source = RouteSource::kOffMap;
    out.centre = {ego};
    out.final_heading = ego.yaw;
    double nearest = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < map.lanelets().size(); ++i) {
      const double d = map.project(i, p).distance;
      if (d < nearest) {
        nearest = d;
        out.speed_limit = map.lanelet(i).speed_limit;
      }
    }
    return out;
  }
  out.lateral = start->lateral;
  out.speed_limit = map.lanelet(start->lanelet).speed_limit;
  out.source = RouteSource::kAhead;
  out.lanelets = {start->lanelet};
  if (const auto end = map.match(goal)) {
    if (auto path = map.route(start->lanelet, end->lanelet, config.lane_change_cost)) {
      out.source = RouteSource::kGoal;
      out.lanelets = std::move(*path);
    }
  }
  // The centre line from the ego's foot point on.
  const Eigen::Vector2d foot = point_at_station(map.lanelet(start->lanelet), start->station);
  out.centre.push_back({foot.x(), foot.y(), start->heading});
  // Each lanelet from where the path enters it: the ego's station on the first, 0 after a
  // successor step, a lane-change length beyond the last point after a neighbour step (whose
  // lanelet is then left where the path entered it).
  double ahead = 0;  // metres of centre line ahead of the ego
  auto follow = [&](std::size_t i, double entry) {
    const Lanelet& l = map.lanelet(out.lanelets[i]);
    const bool change_next = i + 1 < out.lanelets.size() && is_neighbour(l, out.lanelets[i + 1]);
    if (!change_next) {
      append(l, entry, out.centre);
      ahead += l.length() - entry;
      return 0.0;
    }
    const Pose& last = out.centre.back();
    const std::size_t next = out.lanelets[i + 1];
    return map.project(next, {last.x, last.y}).station + config.lane_change_length;
  };
  double entry = start->station;
  for (std::size_t i = 0; i < out.lanelets.size(); ++i) entry = follow(i, entry);
  // On beyond the goal (or the ego's lanelet) until route_length lies ahead; a loop (a
  // roundabout) ends there too, since every lanelet adds its length.
  for (std::size_t guard = 0; ahead < config.route_length && guard < 1000; ++guard) {
    const auto next = straightest(map, out.lanelets.back());
    if (!next) break;
    out.lanelets.push_back(*next);
    follow(out.lanelets.size() - 1, 0.0);
  }
  out.final_heading = out.centre.back().yaw;
  return out;
}

}  // namespace clearcert::replay
