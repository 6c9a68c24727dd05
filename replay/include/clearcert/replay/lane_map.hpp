// A lane map: lanelets and the topology between them, whatever format they came from.
//
// A map format (Lanelet2 OSM, lanelet2_reader.hpp; a SUMO network's lanes could fill the same
// sources) supplies each lanelet's left and right boundary as points with ids, in the driving
// direction, and its speed limit. The topology is derived here from shared points, as Lanelet2
// derives it from shared boundaries:
// - successor: B follows A when A's left and right boundaries end at the points where B's
//   begin (the same point ids);
// - neighbour: B is A's left neighbour when A's left boundary is B's right one, point for point
//   in the same direction (a boundary shared in the opposite direction separates oncoming lanes
//   and makes no neighbour).
// The drivable area is the union of the lanelets' polygons (left boundary, then the right one
// backwards). The centre line joins the boundaries' points at equal arc-length fractions.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "clearcert/geometry.hpp"

namespace clearcert::replay {

struct BoundaryPoint {
  std::int64_t id = 0;  // equal ids are the same point (shared by adjacent lanelets)
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();
};

// What a map format supplies for one lanelet.
struct LaneletSource {
  std::int64_t id = 0;
  std::vector<BoundaryPoint> left, right;  // ≥ 2 points each, in the driving direction
  double speed_limit = 0;                  // m/s, > 0
};

struct Lanelet {
  std::int64_t id = 0;
  Eigen::Matrix2Xd left, right, centre;  // columns are points, in the driving direction
  std::vector<double> centre_station;    // arc length of each centre point
  double speed_limit = 0;                // m/s
  std::vector<std::size_t> successors;   // indices into LaneMap::lanelets()
  std::vector<std::size_t> predecessors;
  std::optional<std::size_t> left_neighbour, right_neighbour;
  Eigen::AlignedBox2d bounds;

  double length() const { return centre_station.back(); }
};

// Where a point lies along a lanelet's centre line.
struct LaneletProjection {
  std::size_t lanelet = 0;
  double station = 0;   // arc length along the centre line (clamped to [0, length])
  double lateral = 0;   // signed offset, left positive
  double heading = 0;   // of the centre line there
  double distance = 0;  // from the point to the centre line
};

class LaneMap {
 public:
  // Validates the sources (InvalidArgument naming `lanelets[i]...`: unique ids, ≥ 2 finite
  // points per boundary, a positive finite speed limit) and derives the topology.
  explicit LaneMap(std::vector<LaneletSource> sources);

  std::span<const Lanelet> lanelets() const { return lanelets_; }
  const Lanelet& lanelet(std::size_t index) const { return lanelets_[index]; }
  std::optional<std::size_t> find(std::int64_t id) const;

  // Indices of the lanelets whose polygon contains `p` (boundary points count as inside).
  std::vector<std::size_t> containing(const Eigen::Vector2d& p) const;
  // Whether `p` lies in the drivable area: inside some lanelet.
  bool drivable(const Eigen::Vector2d& p) const;

  // The closest point of lanelet `index`'s centre line to `p`.
  LaneletProjection project(std::size_t index, const Eigen::Vector2d& p) const;
  // The lanelet a vehicle at `pose` drives in: among the lanelets containing its position the
  // one whose centre line heading is closest to its yaw (then the nearer centre line); when no
  // lanelet contains it, the nearest centre line within `max_distance` whose heading is within
  // 90° of the yaw. nullopt when there is none.
  std::optional<LaneletProjection> match(const Pose& pose, double max_distance = 2.0) const;

  // The cheapest lanelet path from `from` to `to` (both included): following a successor costs
  // the current lanelet's length, a change to a neighbour `lane_change_cost` metres. nullopt
  // when `to` cannot be reached.
  std::optional<std::vector<std::size_t>> route(std::size_t from, std::size_t to,
                                                double lane_change_cost = 10.0) const;

 private:
  void build_index();
  std::span<const std::size_t> cell_lanelets(const Eigen::Vector2d& p) const;

  std::vector<Lanelet> lanelets_;
  // A uniform grid over the map's bounds (cells of 5 m, coarser for maps wider than 2.5 km so
  // that it stays ≤ 512 × 512): each cell lists the lanelets whose bounds touch it.
  Eigen::Vector2d grid_origin_ = Eigen::Vector2d::Zero();
  double cell_ = 5.0;
  Eigen::Index grid_columns_ = 0, grid_rows_ = 0;
  std::vector<std::vector<std::size_t>> grid_;
};

// Whether `p` lies inside lanelet `l`'s polygon (even-odd rule; on an edge counts as inside).
bool lanelet_contains(const Lanelet& l, const Eigen::Vector2d& p);

}  // namespace clearcert::replay
