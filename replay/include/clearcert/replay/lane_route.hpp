// The map-aware planner's route: the lanelet path from the ego's lanelet to its mission goal, as
// a centre line from the ego's station on, and the speed limit the proposals aim at.
//
// The goal stands for the navigation destination a real planner is given; the replay takes it
// from the log (the ego track's last row). Nothing else of the ego's future is read.
// - kGoal: the ego's lanelet (LaneMap::match of its pose) and the goal's are matched and the goal
//   is reachable: the cheapest lanelet path (LaneMap::route), then on along the straightest
//   successors until route_length metres lie ahead of the ego.
// - kAhead: no goal lanelet or no path to it: the straightest successors from the ego's lanelet.
// - kOffMap: the ego is in no lanelet (and none within 2 m): a straight line along its heading,
//   at the speed limit of the nearest centre line.
// A lane change in the path (a neighbour step) moves over to the neighbour's centre line within
// lane_change_length metres.
#pragma once

#include <span>
#include <vector>

#include "clearcert/geometry.hpp"
#include "clearcert/replay/config.hpp"
#include "clearcert/replay/lane_map.hpp"

namespace clearcert::replay {

enum class RouteSource { kLoggedPath, kGoal, kAhead, kOffMap };
const char* route_source_name(RouteSource source);  // "logged_path", "goal", "ahead", "off_map"

struct LaneRoute {
  RouteSource source = RouteSource::kOffMap;
  std::vector<std::size_t> lanelets;  // the path, the ego's lanelet first (empty: off map)
  std::vector<Pose> centre;           // from the ego's foot point on the centre line
  double final_heading = 0;           // of the continuation beyond the last point
  double lateral = 0;                 // the ego's offset from the centre line (left positive)
  double speed_limit = 0;             // m/s, of the ego's lanelet
};

LaneRoute lane_route(const LaneMap& map, const Pose& ego, const Pose& goal,
                     const MapConfig& config);

// The centre line along a successor chain (non-empty) from `station` on its first lanelet: the
// point there, then every centre point beyond it (headings of the segments that follow them).
std::vector<Pose> chain_centre_line(const LaneMap& map, std::span<const std::size_t> chain,
                                    double station);

}  // namespace clearcert::replay
