#include "clearcert/replay/sumo_net_reader.hpp"

#include <tinyxml2.h>

#include <cmath>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>
#include <vector>

namespace clearcert::replay {
namespace {

using tinyxml2::XMLElement;

constexpr double kDefaultWidth = 3.2;  // m, SUMO's default lane width

struct Lane {
  std::string id, edge;
  int index = 0;
  double speed = 0, width = kDefaultWidth;
  std::vector<Eigen::Vector2d> shape;
  std::vector<BoundaryPoint> left, right;
};

// Ids of points: each new point gets the next one; union-find joins points that are the same.
class PointIds {
 public:
  std::int64_t make() {
    parent_.push_back(static_cast<std::int64_t>(parent_.size()));
    return parent_.back();
  }
  std::int64_t find(std::int64_t a) {
    while (parent_[a] != a) a = parent_[a] = parent_[parent_[a]];
    return a;
  }
  void join(std::int64_t a, std::int64_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);
  }

 private:
  std::vector<std::int64_t> parent_;
};

bool usable_by_cars(const XMLElement& lane) {
  const char* allow = lane.Attribute("allow");
  if (allow) {
    const std::string a = allow;
    return a.find("passenger") != std::string::npos || a == "all";
  }
  const char* disallow = lane.Attribute("disallow");
  return !disallow || std::string(disallow).find("passenger") == std::string::npos;
}

// The centre shape offset by `d` to the left: at an interior vertex along the bisector of its
// segments' normals by the miter length d / cos(θ/2) (at most 3·|d|), so that both segments
// stay |d| away.
std::vector<Eigen::Vector2d> offset(const std::vector<Eigen::Vector2d>& shape, double d) {
  const std::size_t n = shape.size();
  std::vector<Eigen::Vector2d> out(n);
  auto normal = [&](std::size_t i) {  // of segment i → i + 1
    const Eigen::Vector2d t = (shape[i + 1] - shape[i]).normalized();
    return Eigen::Vector2d(-t.y(), t.x());
  };
  for (std::size_t i = 0; i < n; ++i) {
    if (i == 0 || i + 1 == n) {
      out[i] = shape[i] + d * normal(i == 0 ? 0 : i - 1);
      continue;
    }
    const Eigen::Vector2d m = normal(i - 1) + normal(i);  // |m| = 2 cos(θ/2)
    const double len = m.norm();
    const double miter = len > 2.0 / 3.0 ? 2.0 / len : 3.0;
    out[i] = shape[i] +
             (len > 0 ? Eigen::Vector2d(d * miter * m / len) : Eigen::Vector2d(d * normal(i)));
  }
  return out;
}

class NetReader {
 public:
  explicit NetReader(const std::string& name) : name_(name) {}

  LaneMap read(std::string_view xml) {
    tinyxml2::XMLDocument doc;
    if (doc.Parse(xml.data(), xml.size()) != tinyxml2::XML_SUCCESS) {
      fail("line " + std::to_string(doc.ErrorLineNum()), doc.ErrorStr());
    }
    const XMLElement* root = doc.RootElement();
    if (!root || std::string_view(root->Name()) != "net")
      fail("document", "root element is not <net>");
    for (const XMLElement* e = root->FirstChildElement("edge"); e;
         e = e->NextSiblingElement("edge")) {
      const char* function = e->Attribute("function");
      if (function && std::string_view(function) != "internal" &&
          std::string_view(function) != "normal") {
        continue;  // walking areas, crossings, connectors
      }
      for (const XMLElement* l = e->FirstChildElement("lane"); l;
           l = l->NextSiblingElement("lane")) {
        if (usable_by_cars(*l)) read_lane(*e, *l);
      }
    }
    if (lanes_.empty()) fail("document", "holds no lane for cars");
    build_boundaries();
    for (const XMLElement* c = root->FirstChildElement("connection"); c;
         c = c->NextSiblingElement("connection")) {
      read_connection(*c);
    }
    std::vector<LaneletSource> sources;
    for (std::size_t i = 0; i < lanes_.size(); ++i) {
      Lane& lane = lanes_[i];
      for (auto* side : {&lane.left, &lane.right}) {
        for (auto& p : *side) p.id = ids_.find(p.id);
      }
      sources.push_back({static_cast<std::int64_t>(i), lane.left, lane.right, lane.speed});
    }
    return LaneMap(std::move(sources));
  }

 private:
  [[noreturn]] void fail(const std::string& element, const std::string& reason) const {
    throw MapFileError(name_, element, reason);
  }

  void read_lane(const XMLElement& edge, const XMLElement& l) {
    Lane lane;
    const char* id = l.Attribute("id");
    if (!id) fail("lane at line " + std::to_string(l.GetLineNum()), "has no id");
    lane.id = id;
    lane.edge = edge.Attribute("id") ? edge.Attribute("id") : "";
    const std::string element = "lane " + lane.id;
    if (l.QueryIntAttribute("index", &lane.index) != tinyxml2::XML_SUCCESS || lane.index < 0) {
      fail(element, "index must be a non-negative integer");
    }
    if (l.QueryDoubleAttribute("speed", &lane.speed) != tinyxml2::XML_SUCCESS ||
        !std::isfinite(lane.speed) || lane.speed <= 0) {
      fail(element, "speed must be a positive number (m/s)");
    }
    if (l.Attribute("width") &&
        (l.QueryDoubleAttribute("width", &lane.width) != tinyxml2::XML_SUCCESS ||
         !std::isfinite(lane.width) || lane.width <= 0)) {
      fail(element, "width must be a positive number (m)");
    }
    const char* shape = l.Attribute("shape");
    if (!shape) fail(element, "has no shape");
    std::istringstream in(shape);
    std::string pair;
    while (in >> pair) {
      const auto comma = pair.find(',');
      double x = 0, y = 0;
      try {
        if (comma == std::string::npos) throw std::invalid_argument("no comma");
        x = std::stod(pair.substr(0, comma));
        y = std::stod(pair.substr(comma + 1));
      } catch (const std::exception&) {
        fail(element, "shape point '" + pair + "' is not x,y");
      }
      if (!std::isfinite(x) || !std::isfinite(y))
        fail(element, "shape point '" + pair + "' is not finite");
      const Eigen::Vector2d p(x, y);
      if (lane.shape.empty() || (p - lane.shape.back()).norm() > 1e-9) lane.shape.push_back(p);
    }
    if (lane.shape.size() < 2) fail(element, "shape needs at least 2 distinct points");
    if (!index_.emplace(lane.id, lanes_.size()).second) fail(element, "duplicate id");
    lanes_.push_back(std::move(lane));
  }

  void build_boundaries() {
    for (Lane& lane : lanes_) {
      for (const auto& p : offset(lane.shape, 0.5 * lane.width))
        lane.left.push_back({ids_.make(), p});
      for (const auto& p : offset(lane.shape, -0.5 * lane.width))
        lane.right.push_back({ids_.make(), p});
    }
    // Lane i + 1 of an edge lies left of lane i: they share that line (its points and ids).
    for (Lane& lane : lanes_) {
      const auto right_of = index_.find(lane.edge + "_" + std::to_string(lane.index - 1));
      if (lane.index == 0 || right_of == index_.end()) continue;
      const Lane& r = lanes_[right_of->second];
      if (r.left.size() == lane.right.size()) lane.right = r.left;
    }
  }

  void read_connection(const XMLElement& c) {
    const char* from = c.Attribute("from");
    const char* to = c.Attribute("to");
    int from_lane = 0, to_lane = 0;
    const std::string element =
        std::string("connection ").append(from ? from : "?").append("→").append(to ? to : "?");
    if (!from || !to || c.QueryIntAttribute("fromLane", &from_lane) != tinyxml2::XML_SUCCESS ||
        c.QueryIntAttribute("toLane", &to_lane) != tinyxml2::XML_SUCCESS) {
      fail(element, "needs from, to, fromLane and toLane");
    }
    const auto a = index_.find(std::string(from) + "_" + std::to_string(from_lane));
    const char* via = c.Attribute("via");
    const auto b =
        index_.find(via ? std::string(via) : std::string(to) + "_" + std::to_string(to_lane));
    // A connection of lanes cars may not use (a footpath, a bike lane) links nothing.
    if (a == index_.end() || b == index_.end()) return;
    const Lane& p = lanes_[a->second];
    const Lane& q = lanes_[b->second];
    ids_.join(p.left.back().id, q.left.front().id);
    ids_.join(p.right.back().id, q.right.front().id);
  }

  const std::string& name_;
  std::vector<Lane> lanes_;
  std::map<std::string, std::size_t> index_;
  PointIds ids_;
};

}  // namespace

LaneMap parse_sumo_net(std::string_view xml, const std::string& name) {
  return NetReader(name).read(xml);
}

LaneMap read_sumo_net(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw MapFileError(file.string(), "file", "cannot be opened");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_sumo_net(text.str(), file.string());
}

}  // namespace clearcert::replay
