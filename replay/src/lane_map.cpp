#include "clearcert/replay/lane_map.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <numbers>
#include <queue>
#include <string>
#include <utility>

#include "clearcert/error.hpp"

namespace clearcert::replay {
namespace {

using Polyline = Eigen::Matrix2Xd;

double cross(const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
  return u.x() * v.y() - u.y() * v.x();
}

double wrap(double angle) { return std::remainder(angle, 2 * std::numbers::pi); }

Polyline to_polyline(const std::vector<BoundaryPoint>& points) {
  Polyline out(2, static_cast<Eigen::Index>(points.size()));
  for (std::size_t i = 0; i < points.size(); ++i)
    out.col(static_cast<Eigen::Index>(i)) = points[i].xy;
  return out;
}

std::vector<double> stations(const Polyline& line) {
  std::vector<double> s{0.0};
  for (Eigen::Index i = 1; i < line.cols(); ++i) {
    s.push_back(s.back() + (line.col(i) - line.col(i - 1)).norm());
  }
  return s;
}

// The point at arc-length fraction u ∈ [0, 1] of `line` (with its stations `s`).
Eigen::Vector2d at_fraction(const Polyline& line, const std::vector<double>& s, double u) {
  const double target = u * s.back();
  if (s.back() <= 0) return line.col(0);
  const auto it = std::upper_bound(s.begin(), s.end(), target);
  if (it == s.end()) return line.col(line.cols() - 1);
  const auto i = static_cast<Eigen::Index>(it - s.begin()) - 1;
  const double len = s[static_cast<std::size_t>(i) + 1] - s[static_cast<std::size_t>(i)];
  const double t = len > 0 ? (target - s[static_cast<std::size_t>(i)]) / len : 0.0;
  return line.col(i) + t * (line.col(i + 1) - line.col(i));
}

// Midpoints of the two boundaries at equal arc-length fractions, about one per metre.
Polyline centre_line(const Polyline& left, const Polyline& right) {
  const auto sl = stations(left), sr = stations(right);
  const double longest = std::max(sl.back(), sr.back());
  const auto n = std::max<Eigen::Index>(
      {2, left.cols(), right.cols(), static_cast<Eigen::Index>(std::ceil(longest)) + 1});
  Polyline out(2, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double u = static_cast<double>(i) / static_cast<double>(n - 1);
    out.col(i) = 0.5 * (at_fraction(left, sl, u) + at_fraction(right, sr, u));
  }
  return out;
}

std::vector<std::int64_t> ids(const std::vector<BoundaryPoint>& points) {
  std::vector<std::int64_t> out;
  out.reserve(points.size());
  for (const auto& p : points) out.push_back(p.id);
  return out;
}

void validate(const std::vector<LaneletSource>& sources) {
  std::map<std::int64_t, std::size_t> seen;
  for (std::size_t i = 0; i < sources.size(); ++i) {
    const LaneletSource& s = sources[i];
    const std::string field = "lanelets[" + std::to_string(i) + "]";
    require(seen.emplace(s.id, i).second, field + ".id",
            "duplicate lanelet id " + std::to_string(s.id));
    for (const auto* side : {&s.left, &s.right}) {
      const std::string name = field + (side == &s.left ? ".left" : ".right");
      require(side->size() >= 2, name, "needs at least 2 points");
      for (const auto& p : *side) {
        require(std::isfinite(p.xy.x()) && std::isfinite(p.xy.y()), name,
                "point " + std::to_string(p.id) + " is not finite");
      }
    }
    require(std::isfinite(s.speed_limit) && s.speed_limit > 0, field + ".speed_limit",
            "must be positive and finite");
  }
}

}  // namespace

LaneMap::LaneMap(std::vector<LaneletSource> sources) {
  validate(sources);
  lanelets_.reserve(sources.size());
  for (const LaneletSource& s : sources) {
    Lanelet l;
    l.id = s.id;
    l.left = to_polyline(s.left);
    l.right = to_polyline(s.right);
    l.centre = centre_line(l.left, l.right);
    l.centre_station = stations(l.centre);
    l.speed_limit = s.speed_limit;
    for (const Polyline* line : {&l.left, &l.right}) {
      for (Eigen::Index i = 0; i < line->cols(); ++i) l.bounds.extend(line->col(i));
    }
    lanelets_.push_back(std::move(l));
  }
  // Topology from shared points: lanelets by the ids where their boundaries start, and by
  // their right boundary's id sequence.
  std::multimap<std::pair<std::int64_t, std::int64_t>, std::size_t> by_start;
  std::multimap<std::vector<std::int64_t>, std::size_t> by_right;
  for (std::size_t i = 0; i < sources.size(); ++i) {
    by_start.emplace(std::pair{sources[i].left.front().id, sources[i].right.front().id}, i);
    by_right.emplace(ids(sources[i].right), i);
  }
  for (std::size_t i = 0; i < sources.size(); ++i) {
    const auto end = std::pair{sources[i].left.back().id, sources[i].right.back().id};
    for (auto [it, last] = by_start.equal_range(end); it != last; ++it) {
      if (it->second == i) continue;
      lanelets_[i].successors.push_back(it->second);
      lanelets_[it->second].predecessors.push_back(i);
    }
    for (auto [it, last] = by_right.equal_range(ids(sources[i].left)); it != last; ++it) {
      if (it->second == i) continue;
      lanelets_[i].left_neighbour = it->second;
      lanelets_[it->second].right_neighbour = i;
    }
  }
  for (Lanelet& l : lanelets_) {
    std::sort(l.successors.begin(), l.successors.end());
    std::sort(l.predecessors.begin(), l.predecessors.end());
  }
  build_index();
}

std::optional<std::size_t> LaneMap::find(std::int64_t id) const {
  for (std::size_t i = 0; i < lanelets_.size(); ++i) {
    if (lanelets_[i].id == id) return i;
  }
  return std::nullopt;
}

void LaneMap::build_index() {
  Eigen::AlignedBox2d all;
  for (const Lanelet& l : lanelets_) all.extend(l.bounds);
  if (all.isEmpty()) return;
  grid_origin_ = all.min();
  const Eigen::Vector2d size = all.max() - all.min();
  cell_ = std::max(5.0, size.maxCoeff() / 512.0);
  grid_columns_ = static_cast<Eigen::Index>(size.x() / cell_) + 1;
  grid_rows_ = static_cast<Eigen::Index>(size.y() / cell_) + 1;
  grid_.assign(static_cast<std::size_t>(grid_columns_ * grid_rows_), {});
  for (std::size_t i = 0; i < lanelets_.size(); ++i) {
    const Eigen::AlignedBox2d& b = lanelets_[i].bounds;
    const auto c0 = static_cast<Eigen::Index>((b.min().x() - grid_origin_.x()) / cell_);
    const auto c1 = static_cast<Eigen::Index>((b.max().x() - grid_origin_.x()) / cell_);
    const auto r0 = static_cast<Eigen::Index>((b.min().y() - grid_origin_.y()) / cell_);
    const auto r1 = static_cast<Eigen::Index>((b.max().y() - grid_origin_.y()) / cell_);
    for (Eigen::Index r = r0; r <= r1; ++r) {
      for (Eigen::Index c = c0; c <= c1; ++c) {
        grid_[static_cast<std::size_t>(r * grid_columns_ + c)].push_back(i);
      }
    }
  }
}

std::span<const std::size_t> LaneMap::cell_lanelets(const Eigen::Vector2d& p) const {
  const Eigen::Vector2d q = (p - grid_origin_) / cell_;
  // Also false for NaN, and checked before the cast (a far point would overflow it).
  if (!(q.x() >= 0 && q.y() >= 0 && q.x() < static_cast<double>(grid_columns_) &&
        q.y() < static_cast<double>(grid_rows_))) {
    return {};
  }
  const auto c = static_cast<Eigen::Index>(q.x()), r = static_cast<Eigen::Index>(q.y());
  return grid_[static_cast<std::size_t>(r * grid_columns_ + c)];
}

bool lanelet_contains(const Lanelet& l, const Eigen::Vector2d& p) {
  if (!l.bounds.contains(p)) return false;
  // The polygon: the left boundary forwards, then the right one backwards.
  const Eigen::Index nl = l.left.cols(), n = nl + l.right.cols();
  auto vertex = [&](Eigen::Index i) -> Eigen::Vector2d {
    return i < nl ? Eigen::Vector2d(l.left.col(i)) : Eigen::Vector2d(l.right.col(n - 1 - i));
  };
  bool inside = false;
  for (Eigen::Index i = 0, j = n - 1; i < n; j = i++) {
    const Eigen::Vector2d a = vertex(j), b = vertex(i);
    const Eigen::Vector2d ab = b - a, ap = p - a;
    // On an edge: inside (a vehicle on a lane line is on the road).
    if (std::abs(cross(ab, ap)) <= 1e-9 * std::max(1.0, ab.norm()) && ap.dot(p - b) <= 0) {
      return true;
    }
    if ((a.y() > p.y()) != (b.y() > p.y())) {
      const double x = a.x() + (p.y() - a.y()) / (b.y() - a.y()) * (b.x() - a.x());
      if (p.x() < x) inside = !inside;
    }
  }
  return inside;
}

std::vector<std::size_t> LaneMap::containing(const Eigen::Vector2d& p) const {
  std::vector<std::size_t> out;
  for (std::size_t i : cell_lanelets(p)) {
    if (lanelet_contains(lanelets_[i], p)) out.push_back(i);
  }
  return out;
}

bool LaneMap::drivable(const Eigen::Vector2d& p) const {
  for (std::size_t i : cell_lanelets(p)) {
    if (lanelet_contains(lanelets_[i], p)) return true;
  }
  return false;
}

LaneletProjection LaneMap::project(std::size_t index, const Eigen::Vector2d& p) const {
  const Lanelet& l = lanelets_[index];
  LaneletProjection best{index, 0, 0, 0, std::numeric_limits<double>::infinity()};
  for (Eigen::Index i = 0; i + 1 < l.centre.cols(); ++i) {
    const Eigen::Vector2d a = l.centre.col(i), ab = l.centre.col(i + 1) - a;
    const double len = ab.norm();
    if (len <= 0) continue;
    const Eigen::Vector2d u = ab / len;
    const double t = std::clamp((p - a).dot(u), 0.0, len);
    const Eigen::Vector2d foot = a + t * u;
    const double d = (p - foot).norm();
    if (d < best.distance) {
      best = {index, l.centre_station[static_cast<std::size_t>(i)] + t, cross(u, p - foot),
              std::atan2(u.y(), u.x()), d};
    }
  }
  return best;
}

std::optional<LaneletProjection> LaneMap::match(const Pose& pose, double max_distance) const {
  const Eigen::Vector2d p(pose.x, pose.y);
  std::optional<LaneletProjection> best;
  double best_error = std::numeric_limits<double>::infinity();
  auto consider = [&](const LaneletProjection& m) {
    const double error = std::abs(wrap(pose.yaw - m.heading));
    if (!best || error < best_error - 1e-9 ||
        (error <= best_error + 1e-9 && m.distance < best->distance)) {
      best = m;
      best_error = error;
    }
  };
  for (std::size_t i : containing(p)) consider(project(i, p));
  if (best) return best;
  for (std::size_t i = 0; i < lanelets_.size(); ++i) {
    const LaneletProjection m = project(i, p);
    if (m.distance <= max_distance && std::abs(wrap(pose.yaw - m.heading)) < std::numbers::pi / 2) {
      consider(m);
    }
  }
  return best;
}

std::optional<std::vector<std::size_t>> LaneMap::route(std::size_t from, std::size_t to,
                                                       double lane_change_cost) const {
  // Dijkstra; ties broken by lanelet index, so the route is deterministic.
  const std::size_t n = lanelets_.size();
  std::vector<double> cost(n, std::numeric_limits<double>::infinity());
  std::vector<std::size_t> previous(n, n);
  using Entry = std::pair<double, std::size_t>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> queue;
  cost[from] = 0;
  queue.push({0.0, from});
  while (!queue.empty()) {
    // Named copies, not structured bindings: the lambda below captures them (clang 14 refuses
    // to capture a structured binding).
    const double c = queue.top().first;
    const std::size_t i = queue.top().second;
    queue.pop();
    if (c > cost[i]) continue;
    if (i == to) break;
    auto relax = [&](std::size_t j, double step) {
      if (c + step < cost[j]) {
        cost[j] = c + step;
        previous[j] = i;
        queue.push({cost[j], j});
      }
    };
    for (std::size_t j : lanelets_[i].successors) relax(j, lanelets_[i].length());
    if (lanelets_[i].left_neighbour) relax(*lanelets_[i].left_neighbour, lane_change_cost);
    if (lanelets_[i].right_neighbour) relax(*lanelets_[i].right_neighbour, lane_change_cost);
  }
  if (!std::isfinite(cost[to])) return std::nullopt;
  std::vector<std::size_t> path{to};
  while (path.back() != from) path.push_back(previous[path.back()]);
  std::reverse(path.begin(), path.end());
  return path;
}

}  // namespace clearcert::replay
