#include "clearcert/replay/lanelet2_reader.hpp"

#include <tinyxml2.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <unordered_map>
#include <utility>
#include <vector>

namespace clearcert::replay {
namespace {

constexpr double kMph = 0.44704;    // m/s
constexpr double kKmh = 1.0 / 3.6;  // m/s

using tinyxml2::XMLElement;

std::string id_string(std::string_view kind, std::int64_t id) {
  std::string out(kind);
  out.append(" ").append(std::to_string(id));
  return out;
}

struct Relation {
  std::int64_t id = 0;
  std::unordered_map<std::string, std::string> tags;
  struct Member {
    std::string type, role;
    std::int64_t ref;
  };
  std::vector<Member> members;

  std::string tag(const std::string& key) const {
    const auto it = tags.find(key);
    return it == tags.end() ? std::string() : it->second;
  }
};

class Reader {
 public:
  Reader(const std::string& name, const LocalProjector& projector)
      : name_(name), projector_(projector) {}

  LaneMap read(std::string_view xml) {
    tinyxml2::XMLDocument doc;
    if (doc.Parse(xml.data(), xml.size()) != tinyxml2::XML_SUCCESS) {
      fail("line " + std::to_string(doc.ErrorLineNum()), doc.ErrorStr());
    }
    const XMLElement* root = doc.RootElement();
    if (!root || std::string_view(root->Name()) != "osm")
      fail("document", "root element is not <osm>");
    for (const XMLElement* e = root->FirstChildElement(); e; e = e->NextSiblingElement()) {
      const std::string_view kind = e->Name();
      if (kind == "node")
        read_node(*e);
      else if (kind == "way")
        read_way(*e);
      else if (kind == "relation")
        read_relation(*e);
    }
    std::vector<LaneletSource> sources;
    for (const Relation& r : relations_) {
      if (r.tag("type") == "lanelet") sources.push_back(lanelet(r));
    }
    if (sources.empty()) fail("document", "holds no lanelet");
    return LaneMap(std::move(sources));
  }

 private:
  [[noreturn]] void fail(const std::string& element, const std::string& reason) const {
    throw MapFileError(name_, element, reason);
  }

  std::int64_t element_id(const XMLElement& e) const {
    std::int64_t id = 0;
    if (e.QueryInt64Attribute("id", &id) != tinyxml2::XML_SUCCESS) {
      fail(std::string(e.Name()) + " at line " + std::to_string(e.GetLineNum()),
           "has no integer id");
    }
    return id;
  }

  void read_node(const XMLElement& e) {
    const std::int64_t id = element_id(e);
    double lat = 0, lon = 0;
    if (e.QueryDoubleAttribute("lat", &lat) != tinyxml2::XML_SUCCESS || !std::isfinite(lat) ||
        std::abs(lat) > 90) {
      fail(id_string("node", id), "lat must be a number in [-90, 90]");
    }
    if (e.QueryDoubleAttribute("lon", &lon) != tinyxml2::XML_SUCCESS || !std::isfinite(lon) ||
        std::abs(lon) > 180) {
      fail(id_string("node", id), "lon must be a number in [-180, 180]");
    }
    if (!nodes_.emplace(id, projector_(lat, lon)).second)
      fail(id_string("node", id), "duplicate id");
  }

  void read_way(const XMLElement& e) {
    const std::int64_t id = element_id(e);
    std::vector<BoundaryPoint> points;
    for (const XMLElement* nd = e.FirstChildElement("nd"); nd; nd = nd->NextSiblingElement("nd")) {
      std::int64_t ref = 0;
      if (nd->QueryInt64Attribute("ref", &ref) != tinyxml2::XML_SUCCESS) {
        fail(id_string("way", id), "an <nd> has no integer ref");
      }
      const auto it = nodes_.find(ref);
      // OSM writes nodes before the ways that use them; Lanelet2's writer does too.
      if (it == nodes_.end())
        fail(id_string("way", id), "node " + std::to_string(ref) + " does not exist");
      points.push_back({ref, it->second});
    }
    if (!ways_.emplace(id, std::move(points)).second) fail(id_string("way", id), "duplicate id");
  }

  void read_relation(const XMLElement& e) {
    Relation r;
    r.id = element_id(e);
    for (const XMLElement* c = e.FirstChildElement(); c; c = c->NextSiblingElement()) {
      const std::string_view kind = c->Name();
      if (kind == "tag") {
        const char* k = c->Attribute("k");
        const char* v = c->Attribute("v");
        if (!k || !v) fail(id_string("relation", r.id), "a <tag> lacks k or v");
        r.tags[k] = v;
      } else if (kind == "member") {
        Relation::Member m;
        const char* type = c->Attribute("type");
        const char* role = c->Attribute("role");
        if (!type || !role || c->QueryInt64Attribute("ref", &m.ref) != tinyxml2::XML_SUCCESS) {
          fail(id_string("relation", r.id), "a <member> lacks type, ref or role");
        }
        m.type = type;
        m.role = role;
        r.members.push_back(std::move(m));
      }
    }
    if (!relation_index_.emplace(r.id, relations_.size()).second) {
      fail(id_string("relation", r.id), "duplicate id");
    }
    relations_.push_back(std::move(r));
  }

  std::vector<BoundaryPoint> boundary(const Relation& r, const std::string& role) const {
    const Relation::Member* found = nullptr;
    for (const auto& m : r.members) {
      if (m.role != role) continue;
      if (found) fail(id_string("relation", r.id), "has more than one " + role + " boundary");
      found = &m;
    }
    const std::string element = id_string("relation", r.id);
    if (!found) fail(element, "lanelet has no " + role + " boundary");
    if (found->type != "way") fail(element, role + " boundary is not a way");
    const auto it = ways_.find(found->ref);
    if (it == ways_.end()) {
      fail(element, role + " boundary way " + std::to_string(found->ref) + " does not exist");
    }
    if (it->second.size() < 2) {
      fail(element,
           role + " boundary way " + std::to_string(found->ref) + " has fewer than 2 nodes");
    }
    return it->second;
  }

  // A speed limit the lanelet references, its own tag, or the default of its tags.
  double speed_limit(const Relation& lanelet) const {
    for (const auto& m : lanelet.members) {
      if (m.role != "regulatory_element") continue;
      const auto it = relation_index_.find(m.ref);
      if (m.type != "relation" || it == relation_index_.end()) {
        fail(id_string("relation", lanelet.id),
             "regulatory element " + std::to_string(m.ref) + " does not exist");
      }
      const Relation& reg = relations_[it->second];
      if (reg.tag("subtype") != "speed_limit") continue;
      const std::string text =
          reg.tags.count("sign_type") ? reg.tag("sign_type") : reg.tag("speed_limit");
      const auto speed = parse_speed(text);
      if (!speed) {
        fail(id_string("relation", reg.id),
             "speed limit '" + text + "' is not a speed (e.g. 15mph, 50kmh)");
      }
      return *speed;
    }
    if (lanelet.tags.count("speed_limit")) {
      const auto speed = parse_speed(lanelet.tag("speed_limit"));
      if (!speed) fail(id_string("relation", lanelet.id), "speed_limit tag is not a speed");
      return *speed;
    }
    return default_speed_limit(lanelet.tag("location"), lanelet.tag("region"));
  }

  LaneletSource lanelet(const Relation& r) const {
    LaneletSource s;
    s.id = r.id;
    s.left = boundary(r, "left");
    s.right = boundary(r, "right");
    // Turn the right way to run like the left one (the way whose ends are nearer).
    const auto d = [](const BoundaryPoint& a, const BoundaryPoint& b) {
      return (a.xy - b.xy).norm();
    };
    if (d(s.left.front(), s.right.back()) + d(s.left.back(), s.right.front()) <
        d(s.left.front(), s.right.front()) + d(s.left.back(), s.right.back())) {
      std::reverse(s.right.begin(), s.right.end());
    }
    // Then turn both when the left boundary lies on the right of that direction.
    const Eigen::Vector2d forward =
        (s.left.back().xy + s.right.back().xy) - (s.left.front().xy + s.right.front().xy);
    Eigen::Vector2d across = Eigen::Vector2d::Zero();
    for (const auto& p : s.left) across += p.xy / static_cast<double>(s.left.size());
    for (const auto& p : s.right) across -= p.xy / static_cast<double>(s.right.size());
    if (forward.x() * across.y() - forward.y() * across.x() < 0) {
      std::reverse(s.left.begin(), s.left.end());
      std::reverse(s.right.begin(), s.right.end());
    }
    s.speed_limit = speed_limit(r);
    return s;
  }

  const std::string& name_;
  const LocalProjector& projector_;
  std::unordered_map<std::int64_t, Eigen::Vector2d> nodes_;
  std::unordered_map<std::int64_t, std::vector<BoundaryPoint>> ways_;
  std::vector<Relation> relations_;
  std::unordered_map<std::int64_t, std::size_t> relation_index_;
};

std::string lower(std::string_view text) {
  std::string out;
  for (char c : text) {
    if (c != ' ') out.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  }
  return out;
}

}  // namespace

MapFileError::MapFileError(std::string file, std::string element, std::string reason)
    : InvalidArgument(std::string(file).append(": ").append(element), std::move(reason)),
      file_(std::move(file)),
      element_(std::move(element)) {}

std::optional<double> parse_speed(std::string_view text) {
  const std::string t = lower(text);
  double value = 0;
  const auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), value);
  if (ec != std::errc() || end == t.data() || !std::isfinite(value) || value <= 0)
    return std::nullopt;
  const std::string_view unit(end, static_cast<std::size_t>(t.data() + t.size() - end));
  if (unit == "mph") return value * kMph;
  if (unit.empty() || unit == "kmh" || unit == "km/h" || unit == "kph") return value * kKmh;
  return std::nullopt;
}

double default_speed_limit(std::string_view location, std::string_view region) {
  const bool urban = location != "nonurban";
  if (region.substr(0, 2) == "us") return (urban ? 25.0 : 55.0) * kMph;
  return (urban ? 50.0 : 100.0) * kKmh;
}

LaneMap parse_lanelet2_map(std::string_view xml, const std::string& name,
                           const LocalProjector& projector) {
  return Reader(name, projector).read(xml);
}

LaneMap read_lanelet2_map(const std::filesystem::path& file, const LocalProjector& projector) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw MapFileError(file.string(), "file", "cannot be opened");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_lanelet2_map(text.str(), file.string(), projector);
}

}  // namespace clearcert::replay
