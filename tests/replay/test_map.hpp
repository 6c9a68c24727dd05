// A hand-made Lanelet2 map for the replay tests, written as OSM XML with lat/lon that project
// (LocalProjector) onto round local coordinates.
//
// A two-lane eastbound road in two 50 m sections (A: right lane, centre y = 1.75; B: left lane,
// y = 5.25), from x = 0 to 100; a westbound lane C beyond it (y = 8.75) that shares B's left line
// in the opposite direction; and a right turn T off the end of A1 towards (57, -10). Some ways
// are stored against the driving direction. Lanelet ids: A1 100, A2 101, B1 102, B2 103, C1 104
// (x 100 → 50), C2 105, T 106. A1 and A2 reference a 40 mph speed limit, B1 has a 30 km/h tag,
// T is nonurban "de" (100 km/h), the rest urban us-ca (25 mph).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace clearcert::replay::testing {

struct TestMap {
  std::map<int, std::pair<double, double>> nodes;  // id → x, y
  std::map<int, std::vector<int>> ways;
  std::string extra_relations;
  std::string extra_nodes;

  TestMap();
  static std::string lanelet(int id, int left, int right, const std::string& members,
                             const std::string& tags);
  std::string xml() const;
};

// lat/lon of a point x, y of the local frame (Newton on the projection).
std::pair<double, double> unproject(double x, double y);

// A track file of agents driving east at `speed` m/s for `frames` frames, one per entry of
// `lanes_y` (its y), starting at x = 2 m + 8 m · index; agent i is of type types[i] ("car" when
// types is shorter).
std::string lane_vehicles_csv(std::int64_t frames, const std::vector<double>& lanes_y, double speed,
                              const std::vector<std::string>& types = {});

}  // namespace clearcert::replay::testing
