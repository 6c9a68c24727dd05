// UTM on the WGS84 ellipsoid, and the local projection of the INTERACTION maps.
//
// The dataset's own tools project a Lanelet2 map's lat/lon with UTM zone 31 (WGS84) and subtract
// the projection of lat 0, lon 0; those metres are the x, y of its track files
// (../shared/data/README.md). We compute the Transverse Mercator projection with Krüger's
// series in the third flattening n to order n⁴ (C. F. F. Karney, "Transverse Mercator with an
// accuracy of a few nanometers", J. Geodesy 85 (2011), eqs. 7–11 and 35): its truncation error is
// below 1 mm within 3 900 km of the central meridian, far beyond the ±0.05° the maps span, and it
// is 30 lines with no library. tests/replay/lane_map_test.cpp checks it against PROJ 9.1
// (`proj +proj=utm +zone=31 +ellps=WGS84`).
#pragma once

#include <Eigen/Core>

namespace clearcert::replay {

// UTM easting and northing (metres, no false northing: the southern hemisphere is negative) of
// a WGS84 latitude/longitude in degrees, in `zone` (1…60; central meridian 6·zone − 183°).
Eigen::Vector2d utm_project(double lat_deg, double lon_deg, int zone);

// The INTERACTION map frame: UTM zone `zone` minus the projection of (origin_lat, origin_lon).
class LocalProjector {
 public:
  explicit LocalProjector(double origin_lat_deg = 0, double origin_lon_deg = 0, int zone = 31);
  Eigen::Vector2d operator()(double lat_deg, double lon_deg) const;

 private:
  int zone_;
  Eigen::Vector2d origin_;
};

}  // namespace clearcert::replay
