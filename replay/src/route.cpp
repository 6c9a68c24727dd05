#include "clearcert/replay/route.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace clearcert::replay {

ReferencePath::ReferencePath(const std::vector<Pose>& route, double final_heading,
                             double min_spacing) {
  // A route always has its start; an empty input cannot come from a tracked ego.
  x_.push_back(route.front().x);
  y_.push_back(route.front().y);
  s_.push_back(0.0);
  for (std::size_t i = 1; i < route.size(); ++i) {
    const double dx = route[i].x - x_.back();
    const double dy = route[i].y - y_.back();
    const double d = std::hypot(dx, dy);
    if (d < min_spacing) continue;
    heading_.push_back(std::atan2(dy, dx));
    x_.push_back(route[i].x);
    y_.push_back(route[i].y);
    s_.push_back(s_.back() + d);
  }
  // A path that never moved runs along the ego's heading at t = 0.
  heading_.push_back(x_.size() == 1 ? route.front().yaw : final_heading);
}

ReferencePath::Point ReferencePath::at(double s) const {
  if (s <= 0) {
    const double h = heading_.front();
    return {x_[0] + s * std::cos(h), y_[0] + s * std::sin(h), h};
  }
  if (s >= s_.back()) {
    const double h = heading_.back();
    const double r = s - s_.back();
    return {x_.back() + r * std::cos(h), y_.back() + r * std::sin(h), h};
  }
  const auto it = std::upper_bound(s_.begin(), s_.end(), s);
  const std::size_t i = static_cast<std::size_t>(it - s_.begin()) - 1;
  const double r = s - s_[i];
  const double h = heading_[i];
  return {x_[i] + r * std::cos(h), y_[i] + r * std::sin(h), h};
}

ReferencePath::Projection ReferencePath::project(double x, double y) const {
  Projection best{0, 0};
  double best_d2 = std::numeric_limits<double>::infinity();
  auto consider = [&](double s, double px, double py, double h) {
    const double dx = x - px, dy = y - py;
    const double d2 = dx * dx + dy * dy;
    if (d2 < best_d2) {
      best_d2 = d2;
      best = {s, std::cos(h) * dy - std::sin(h) * dx};
    }
  };
  const std::size_t n = x_.size();
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const double ch = std::cos(heading_[i]), sh = std::sin(heading_[i]);
    const double len = s_[i + 1] - s_[i];
    const double t = std::clamp((x - x_[i]) * ch + (y - y_[i]) * sh, 0.0, len);
    consider(s_[i] + t, x_[i] + t * ch, y_[i] + t * sh, heading_[i]);
  }
  {  // The continuation ray beyond the last point.
    const double h = heading_.back();
    const double t = std::max(0.0, (x - x_.back()) * std::cos(h) + (y - y_.back()) * std::sin(h));
    consider(s_.back() + t, x_.back() + t * std::cos(h), y_.back() + t * std::sin(h), h);
  }
  {  // Behind the start (s < 0) along the first heading.
    const double h = heading_.front();
    const double t = std::min(0.0, (x - x_[0]) * std::cos(h) + (y - y_[0]) * std::sin(h));
    consider(t, x_[0] + t * std::cos(h), y_[0] + t * std::sin(h), h);
  }
  return best;
}

}  // namespace clearcert::replay
