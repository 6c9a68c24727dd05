#include "test_map.hpp"

#include <Eigen/Dense>
#include <sstream>

#include "clearcert/replay/transverse_mercator.hpp"

namespace clearcert::replay::testing {

std::pair<double, double> unproject(double x, double y) {
  const LocalProjector projector;
  double lat = y / 110574.0, lon = x / 111320.0;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector2d f = projector(lat, lon) - Eigen::Vector2d(x, y);
    const double h = 1e-7;
    Eigen::Matrix2d j;
    j.col(0) = (projector(lat + h, lon) - projector(lat, lon)) / h;
    j.col(1) = (projector(lat, lon + h) - projector(lat, lon)) / h;
    const Eigen::Vector2d step = j.inverse() * f;
    lat -= step.x();
    lon -= step.y();
  }
  return {lat, lon};
}

TestMap::TestMap() {
  nodes = {{1, {0, 0}},     {2, {50, 0}},      {3, {100, 0}},     {4, {0, 3.5}},
           {5, {50, 3.5}},  {6, {100, 3.5}},   {7, {0, 7}},       {8, {50, 7}},
           {9, {100, 7}},   {10, {0, 10.5}},   {11, {100, 10.5}}, {16, {50, 10.5}},
           {12, {55, -10}}, {13, {58.5, -10}}, {14, {57, 0}},     {15, {53, -3}}};
  ways = {{1, {1, 2}}, {2, {3, 2}},   {3, {4, 5}},   {4, {5, 6}},       {5, {7, 8}},
          {6, {8, 9}}, {8, {11, 16}}, {9, {10, 16}}, {10, {5, 14, 13}}, {11, {2, 15, 12}}};
}

std::string TestMap::lanelet(int id, int left, int right, const std::string& members,
                             const std::string& tags) {
  std::ostringstream out;
  out << "  <relation id=\"" << id << "\">\n"
      << "    <member type=\"way\" ref=\"" << left << "\" role=\"left\"/>\n"
      << "    <member type=\"way\" ref=\"" << right << "\" role=\"right\"/>\n"
      << members << "    <tag k=\"type\" v=\"lanelet\"/>\n"
      << tags << "  </relation>\n";
  return out.str();
}

std::string TestMap::xml() const {
  std::ostringstream out;
  out.precision(15);
  out << "<?xml version=\"1.0\"?>\n<osm version=\"0.6\" generator=\"lanelet2\">\n";
  for (const auto& [id, xy] : nodes) {
    const auto [lat, lon] = unproject(xy.first, xy.second);
    out << "  <node id=\"" << id << "\" lat=\"" << lat << "\" lon=\"" << lon << "\"/>\n";
  }
  out << extra_nodes;
  for (const auto& [id, refs] : ways) {
    out << "  <way id=\"" << id << "\">\n";
    for (int r : refs) out << "    <nd ref=\"" << r << "\"/>\n";
    out << "    <tag k=\"type\" v=\"line_thin\"/>\n  </way>\n";
  }
  const std::string limit =
      "    <member type=\"relation\" ref=\"500\" role=\"regulatory_element\"/>\n";
  const std::string us =
      "    <tag k=\"location\" v=\"urban\"/>\n    <tag k=\"region\" v=\"us-ca\"/>\n";
  out << lanelet(100, 3, 1, limit, us)  // A1
      << lanelet(101, 4, 2, limit, us)  // A2 (right way stored backwards)
      << lanelet(102, 5, 3, "", "    <tag k=\"speed_limit\" v=\"30 km/h\"/>\n")  // B1
      << lanelet(103, 6, 4, "", us)                                              // B2
      << lanelet(104, 6, 8, "", us)  // C1, westbound: its left way runs east
      << lanelet(105, 5, 9, "", us)  // C2
      << lanelet(106, 10, 11, "",    // T
                 "    <tag k=\"location\" v=\"nonurban\"/>\n    <tag k=\"region\" v=\"de\"/>\n")
      << "  <relation id=\"500\">\n    <tag k=\"type\" v=\"regulatory_element\"/>\n"
      << "    <tag k=\"subtype\" v=\"speed_limit\"/>\n    <tag k=\"sign_type\" v=\"40mph\"/>\n"
      << "  </relation>\n"
      << extra_relations << "</osm>\n";
  return out.str();
}

std::string lane_vehicles_csv(std::int64_t frames, const std::vector<double>& lanes_y, double speed,
                              const std::vector<std::string>& types) {
  std::ostringstream o;
  o << "track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width\n";
  for (std::size_t v = 0; v < lanes_y.size(); ++v) {
    for (std::int64_t f = 1; f <= frames; ++f) {
      o << v + 1 << ',' << f << ',' << 100 * f << ',' << (v < types.size() ? types[v] : "car")
        << ',' << 2.0 + 8.0 * v + speed * 0.1 * f << ',' << lanes_y[v] << ',' << speed
        << ",0,0,4.5,1.8\n";
    }
  }
  return o.str();
}

}  // namespace clearcert::replay::testing
