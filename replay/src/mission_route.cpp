#include "clearcert/replay/mission_route.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace clearcert::replay {
namespace {

Eigen::Vector2d direction(double heading) { return {std::cos(heading), std::sin(heading)}; }

// z-component of the 2-D cross product: > 0 when v lies to the left of u.
double cross(const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
  return u.x() * v.y() - u.y() * v.x();
}

}  // namespace

MissionRoute::MissionRoute(std::span<const Pose> path, double min_spacing) {
  std::vector<Eigen::Vector2d> kept{{path.front().x, path.front().y}};
  station_.push_back(0.0);
  for (const Pose& p : path.subspan(1)) {
    const Eigen::Vector2d q(p.x, p.y);
    const Eigen::Vector2d step = q - kept.back();
    const double d = step.norm();
    if (d < min_spacing) continue;
    heading_.push_back(std::atan2(step.y(), step.x()));
    kept.push_back(q);
    station_.push_back(station_.back() + d);
  }
  // A vehicle that never moved leaves a route along its heading at the start.
  heading_.push_back(kept.size() == 1 ? path.front().yaw : path.back().yaw);
  points_.resize(2, static_cast<Eigen::Index>(kept.size()));
  for (std::size_t i = 0; i < kept.size(); ++i) points_.col(static_cast<Eigen::Index>(i)) = kept[i];
}

MissionRoute::Localization MissionRoute::localize(const Eigen::Vector2d& position,
                                                  double previous_station, double back,
                                                  double ahead) const {
  const double lo = previous_station - back, hi = previous_station + ahead;
  Localization best{std::clamp(previous_station, lo, hi), 0.0};
  double best_d2 = std::numeric_limits<double>::infinity();
  auto consider = [&](const Eigen::Vector2d& origin, double s0, double heading, double t_min,
                      double t_max) {
    if (t_min > t_max) return;
    const Eigen::Vector2d u = direction(heading);
    const double t = std::clamp((position - origin).dot(u), t_min, t_max);
    const Eigen::Vector2d foot = origin + t * u;
    const double d2 = (position - foot).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best = {s0 + t, cross(u, position - foot)};
    }
  };
  const std::size_t n = station_.size();
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const double s0 = station_[i], s1 = station_[i + 1];
    if (s1 < lo || s0 > hi) continue;
    consider(points_.col(static_cast<Eigen::Index>(i)), s0, heading_[i], std::max(0.0, lo - s0),
             std::min(s1, hi) - s0);
  }
  // The continuation ray beyond the last point.
  const double end = station_.back();
  consider(points_.col(static_cast<Eigen::Index>(n - 1)), end, heading_.back(),
           std::max(0.0, lo - end), hi - end);
  return best;
}

Eigen::Vector2d MissionRoute::point_at(double station, double* heading) const {
  const std::size_t n = station_.size();
  std::size_t i = n - 1;  // on the ray
  if (station < station_.back()) {
    const auto it = std::upper_bound(station_.begin(), station_.end(), std::max(station, 0.0));
    i = static_cast<std::size_t>(it - station_.begin()) - 1;
  }
  *heading = heading_[i];
  return points_.col(static_cast<Eigen::Index>(i)) + (station - station_[i]) * direction(*heading);
}

std::vector<Pose> MissionRoute::ahead(double station, double length) const {
  double heading = 0;
  const Eigen::Vector2d start = point_at(station, &heading);
  std::vector<Pose> out{{start.x(), start.y(), heading}};
  const auto first = std::upper_bound(station_.begin(), station_.end(), station);
  for (auto it = first; it != station_.end() && *it <= station + length; ++it) {
    const auto i = static_cast<std::size_t>(it - station_.begin());
    out.push_back({points_(0, static_cast<Eigen::Index>(i)),
                   points_(1, static_cast<Eigen::Index>(i)), heading_[i]});
  }
  return out;
}

}  // namespace clearcert::replay
