// Lanelet2 maps in their OSM XML form (as the INTERACTION dataset ships them), read into a
// LaneMap with tinyxml2; Lanelet2 itself is not packaged for Debian 12.
//
// Read: nodes (lat/lon, projected by a LocalProjector), ways (point lists), relations of
// type=lanelet (left/right boundary ways, regulatory_element members, tags location, region,
// speed_limit) and regulatory elements of subtype speed_limit (sign_type "15mph", "50kmh", ...).
// A lanelet's boundaries are put in its driving direction: the right way is turned to run like
// the left one, and both are turned when the left one would lie on the right. Everything else
// (line types, right of way, areas) is not needed by the planner and is skipped.
//
// Speed limit of a lanelet: a speed_limit regulatory element it references, else its own
// `speed_limit` tag, else default_speed_limit(location, region) of its tags.
//
// A malformed map throws MapFileError naming the file, the element (`relation 30001`, `way
// 10003`, `node 1000`, or the XML line) and the reason, before any map is returned.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "clearcert/error.hpp"
#include "clearcert/replay/lane_map.hpp"
#include "clearcert/replay/transverse_mercator.hpp"

namespace clearcert::replay {

// An InvalidArgument whose field is "<file>: <element>".
class MapFileError : public InvalidArgument {
 public:
  MapFileError(std::string file, std::string element, std::string reason);
  const std::string& file() const noexcept { return file_; }
  const std::string& element() const noexcept { return element_; }

 private:
  std::string file_;
  std::string element_;
};

LaneMap read_lanelet2_map(const std::filesystem::path& file,
                          const LocalProjector& projector = LocalProjector());
// The same from the XML text; errors name `name`.
LaneMap parse_lanelet2_map(std::string_view xml, const std::string& name,
                           const LocalProjector& projector = LocalProjector());

// The speed limit (m/s) where a map gives none: the statutory default for the lanelet's
// `location` ("urban", "nonurban") and `region` (ISO 3166-2 style, "us-ca", "de"). US regions:
// 25 mph urban (the prima facie limit of business and residential districts, e.g. California
// Vehicle Code § 22352), 55 mph otherwise (§ 22349); elsewhere 50 km/h urban, 100 km/h otherwise.
// A missing or unknown location counts as urban, the lower limit.
double default_speed_limit(std::string_view location, std::string_view region);

// A speed written as a number and a unit ("15mph", "40 mph", "50 km/h", "50kmh", "50" = km/h)
// in m/s, or nullopt when it is not one.
std::optional<double> parse_speed(std::string_view text);

}  // namespace clearcert::replay
