// The ego's reference route: its own logged path from t = 0 as a polyline parametrised by arc
// length, continued as a straight ray along its last logged heading (so a candidate faster than
// the logged drive still has path ahead of it).
#pragma once

#include <vector>

#include "clearcert/geometry.hpp"

namespace clearcert::replay {

class ReferencePath {
 public:
  // `route` starts at the ego's pose at t = 0; consecutive points closer than `min_spacing`
  // are merged. `final_heading` is the heading of the continuation ray.
  ReferencePath(const std::vector<Pose>& route, double final_heading, double min_spacing = 0.1);

  struct Point {
    double x, y, heading;
  };
  // The point at arc length s (s < 0 runs backwards along the first heading, s > length()
  // along the continuation ray).
  Point at(double s) const;

  struct Projection {
    double s;        // arc length of the closest point
    double lateral;  // signed distance, left of the path positive
  };
  Projection project(double x, double y) const;

  double length() const { return s_.back(); }

 private:
  std::vector<double> x_, y_, s_, heading_;  // heading_[i]: segment i → i+1 (last: the ray)
};

}  // namespace clearcert::replay
