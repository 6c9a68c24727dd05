// The closed-loop ego's mission route: the logged vehicle's own path from the rollout start to
// the end of its track, continued along its last heading. It stands for the navigation route a
// real planner is given (issue 13 replaces it with the map's lanelet route); the simulated ego
// is localized on it at every replanning step and its proposals follow the route ahead.
//
// Localization projects onto the segments within a station window around the previous station,
// never onto the whole route, so a route that passes near itself (a roundabout, a U-turn)
// cannot make the ego jump ahead or back along it.
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "clearcert/geometry.hpp"

namespace clearcert::replay {

class MissionRoute {
 public:
  // `path` is non-empty; consecutive points closer than `min_spacing` are merged.
  explicit MissionRoute(std::span<const Pose> path, double min_spacing = 0.1);

  struct Localization {
    double station;  // arc length of the closest route point (beyond length(): on the ray)
    double lateral;  // signed offset of the position, left of the route positive
  };
  // The closest point among the route (and its continuation ray) within
  // [previous_station − back, previous_station + ahead].
  Localization localize(const Eigen::Vector2d& position, double previous_station, double back,
                        double ahead) const;

  // The route from `station` over `length` metres: the point at `station`, then every route
  // point beyond it up to station + length (the ray continues past the last one; the caller's
  // ReferencePath extends it along final_heading()).
  std::vector<Pose> ahead(double station, double length) const;

  double length() const { return station_.back(); }
  double final_heading() const { return heading_.back(); }

 private:
  Eigen::Vector2d point_at(double station, double* heading) const;

  Eigen::Matrix2Xd points_;
  std::vector<double> station_;
  std::vector<double> heading_;  // heading_[i]: segment i → i+1; the last one is the ray's
};

}  // namespace clearcert::replay
