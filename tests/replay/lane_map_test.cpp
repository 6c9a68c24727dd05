// The map model: the UTM projection against PROJ, a hand-made Lanelet2 map (successors,
// neighbours, routes, the drivable area, speed limits, malformed maps), and the projection check
// on the recorded sites: logged vehicles sit inside the site's lanelets.
#include "clearcert/replay/lane_map.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "clearcert/replay/lanelet2_reader.hpp"
#include "clearcert/replay/map_lookup.hpp"
#include "clearcert/replay/sumo_net_reader.hpp"
#include "clearcert/replay/tracks.hpp"
#include "clearcert/replay/transverse_mercator.hpp"
#include "test_data.hpp"
#include "test_map.hpp"

namespace clearcert::replay {
namespace {

using testing::interaction_dir;
using testing::TempDir;
using testing::TestMap;

// Reference values: PROJ 9.1, `proj +proj=utm +zone=31 +ellps=WGS84 +datum=WGS84 -f %.6f`.
TEST(TransverseMercator, MatchesProjToAMillimetre) {
  struct Case {
    double lat, lon, easting, northing;
  };
  const Case cases[] = {
      {0, 0, 166021.443081, 0},
      {0.00911042581, 0.00903120257, 167027.778269, 1008.358663},  // a node of the FT map
      {0.01, 0.01, 167135.730021, 1106.817385},
      {0, 3, 500000, 0},
      {45, 1.5, 381777.034112, 4984044.798476},
      {-10, -3, -158712.847698, -1111418.032884},
  };
  for (const Case& c : cases) {
    const Eigen::Vector2d p = utm_project(c.lat, c.lon, 31);
    EXPECT_NEAR(p.x(), c.easting, 1e-3) << c.lat << ", " << c.lon;
    EXPECT_NEAR(p.y(), c.northing, 1e-3) << c.lat << ", " << c.lon;
  }
  const Eigen::Vector2d local = LocalProjector()(0.00911042581, 0.00903120257);
  EXPECT_NEAR(local.x(), 167027.778269 - 166021.443081, 1e-3);
  EXPECT_NEAR(local.y(), 1008.358663, 1e-3);
}

class HandMadeMap : public ::testing::Test {
 protected:
  HandMadeMap() : map_(parse_lanelet2_map(TestMap().xml(), "test.osm")) {}
  std::size_t at(std::int64_t id) const { return *map_.find(id); }
  std::vector<std::int64_t> ids(const std::vector<std::size_t>& indices) const {
    std::vector<std::int64_t> out;
    for (std::size_t i : indices) out.push_back(map_.lanelet(i).id);
    return out;
  }
  LaneMap map_;
};

TEST_F(HandMadeMap, BoundariesRunInTheDrivingDirection) {
  ASSERT_EQ(map_.lanelets().size(), 7u);
  const Lanelet& a2 = map_.lanelet(at(101));  // its right way is stored from x = 100 to 50
  EXPECT_NEAR(a2.right(0, 0), 50, 1e-6);
  EXPECT_NEAR(a2.right(0, a2.right.cols() - 1), 100, 1e-6);
  const Lanelet& c1 = map_.lanelet(at(104));  // westbound: from x = 100 to 50, left at y = 7
  EXPECT_NEAR(c1.left(0, 0), 100, 1e-6);
  EXPECT_NEAR(c1.left(1, 0), 7, 1e-6);
  EXPECT_NEAR(c1.centre(1, 0), 8.75, 1e-6);
  EXPECT_NEAR(c1.length(), 50, 1e-6);
  const Lanelet& a1 = map_.lanelet(at(100));
  for (Eigen::Index i = 0; i < a1.centre.cols(); ++i) EXPECT_NEAR(a1.centre(1, i), 1.75, 1e-6);
}

TEST_F(HandMadeMap, SuccessorsAndNeighboursFromSharedPoints) {
  EXPECT_EQ(ids(map_.lanelet(at(100)).successors), (std::vector<std::int64_t>{101, 106}));
  EXPECT_EQ(ids(map_.lanelet(at(102)).successors), (std::vector<std::int64_t>{103}));
  EXPECT_EQ(ids(map_.lanelet(at(104)).successors), (std::vector<std::int64_t>{105}));
  EXPECT_TRUE(map_.lanelet(at(101)).successors.empty());
  EXPECT_EQ(ids(map_.lanelet(at(106)).predecessors), (std::vector<std::int64_t>{100}));

  EXPECT_EQ(map_.lanelet(at(100)).left_neighbour, at(102));
  EXPECT_EQ(map_.lanelet(at(102)).right_neighbour, at(100));
  EXPECT_EQ(map_.lanelet(at(101)).left_neighbour, at(103));
  EXPECT_EQ(map_.lanelet(at(103)).right_neighbour, at(101));
  // B and C share a line in opposite directions: oncoming lanes, not neighbours.
  EXPECT_FALSE(map_.lanelet(at(102)).left_neighbour);
  EXPECT_FALSE(map_.lanelet(at(103)).left_neighbour);
  EXPECT_FALSE(map_.lanelet(at(104)).left_neighbour);
  EXPECT_FALSE(map_.lanelet(at(105)).left_neighbour);
  EXPECT_FALSE(map_.lanelet(at(100)).right_neighbour);
}

TEST_F(HandMadeMap, RoutesFollowSuccessorsAndLaneChanges) {
  EXPECT_EQ(ids(*map_.route(at(100), at(101))), (std::vector<std::int64_t>{100, 101}));
  EXPECT_EQ(ids(*map_.route(at(100), at(106))), (std::vector<std::int64_t>{100, 106}));
  // From the left lane to the turn: change lanes, then turn.
  EXPECT_EQ(ids(*map_.route(at(102), at(106))), (std::vector<std::int64_t>{102, 100, 106}));
  EXPECT_EQ(ids(*map_.route(at(104), at(105))), (std::vector<std::int64_t>{104, 105}));
  EXPECT_FALSE(map_.route(at(100), at(105)));  // the oncoming lane is not reachable
  EXPECT_FALSE(map_.route(at(101), at(100)));  // no driving backwards
  EXPECT_EQ(ids(*map_.route(at(103), at(103))), (std::vector<std::int64_t>{103}));
}

TEST_F(HandMadeMap, DrivableAreaAndMatching) {
  EXPECT_EQ(ids(map_.containing({25, 1.75})), (std::vector<std::int64_t>{100}));
  EXPECT_EQ(ids(map_.containing({25, 5})), (std::vector<std::int64_t>{102}));
  EXPECT_EQ(ids(map_.containing({75, 9})), (std::vector<std::int64_t>{104}));
  // On the line A and B share: in both.
  const Lanelet& a1 = map_.lanelet(at(100));
  const Eigen::Vector2d on_ab = 0.5 * (a1.left.col(0) + a1.left.col(1));
  EXPECT_EQ(ids(map_.containing(on_ab)), (std::vector<std::int64_t>{100, 102}));
  EXPECT_TRUE(map_.drivable({54, -5}));  // in the turn
  EXPECT_FALSE(map_.drivable({25, 11}));
  EXPECT_FALSE(map_.drivable({25, -0.5}));
  EXPECT_FALSE(map_.drivable({-1, 1.75}));
  EXPECT_FALSE(map_.drivable({40, -5}));
  EXPECT_FALSE(map_.drivable({1e300, 1.75}));  // far outside the grid
  EXPECT_FALSE(map_.drivable({std::nan(""), 1.75}));

  const auto m = map_.match({25, 4, 0.1});
  ASSERT_TRUE(m);
  EXPECT_EQ(map_.lanelet(m->lanelet).id, 102);
  EXPECT_NEAR(m->station, 25, 1e-6);
  EXPECT_NEAR(m->lateral, 4 - 5.25, 1e-6);
  // On the line between two lanes: the lanelet whose heading matches.
  const Lanelet& b2 = map_.lanelet(at(103));
  const Eigen::Vector2d on_bc = 0.5 * (b2.left.col(0) + b2.left.col(1));
  const auto on_line = map_.match({on_bc.x(), on_bc.y(), std::numbers::pi});
  ASSERT_TRUE(on_line);
  EXPECT_EQ(map_.lanelet(on_line->lanelet).id, 104);
  // Just off the road: the nearest centre line in the driving direction, within 2 m.
  const auto off = map_.match({25, -0.2, 0});
  ASSERT_TRUE(off);
  EXPECT_EQ(map_.lanelet(off->lanelet).id, 100);
  EXPECT_FALSE(map_.match({25, -5, 0}));
}

TEST_F(HandMadeMap, SpeedLimits) {
  constexpr double kMph = 0.44704;
  EXPECT_NEAR(map_.lanelet(at(100)).speed_limit, 40 * kMph, 1e-12);  // the regulatory element
  EXPECT_NEAR(map_.lanelet(at(101)).speed_limit, 40 * kMph, 1e-12);
  EXPECT_NEAR(map_.lanelet(at(102)).speed_limit, 30 / 3.6, 1e-12);   // its own tag
  EXPECT_NEAR(map_.lanelet(at(103)).speed_limit, 25 * kMph, 1e-12);  // urban us-ca default
  EXPECT_NEAR(map_.lanelet(at(106)).speed_limit, 100 / 3.6, 1e-12);  // nonurban de default
  EXPECT_NEAR(default_speed_limit("", ""), 50 / 3.6, 1e-12);
  EXPECT_NEAR(*parse_speed("15mph"), 15 * kMph, 1e-12);
  EXPECT_NEAR(*parse_speed("50 km/h"), 50 / 3.6, 1e-12);
  EXPECT_FALSE(parse_speed("fast"));
  EXPECT_FALSE(parse_speed("-5mph"));
  EXPECT_FALSE(parse_speed("15 furlongs"));
}

// The error names the file, the element and the reason.
void expect_map_error(const std::string& xml, const std::string& element,
                      const std::string& reason) {
  try {
    parse_lanelet2_map(xml, "bad.osm");
    ADD_FAILURE() << "no error for " << element;
  } catch (const MapFileError& e) {
    EXPECT_EQ(e.file(), "bad.osm");
    EXPECT_EQ(e.element(), element);
    EXPECT_NE(e.reason().find(reason), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()), "bad.osm: " + element + ": " + e.reason());
  }
}

TEST(Lanelet2Reader, MalformedMapsNameFileElementAndReason) {
  {
    TestMap m;
    m.ways[3] = {4, 99};
    expect_map_error(m.xml(), "way 3", "node 99 does not exist");
  }
  {
    TestMap m;
    m.extra_relations = TestMap::lanelet(107, 3, 77, "", "");
    expect_map_error(m.xml(), "relation 107", "right boundary way 77 does not exist");
  }
  {
    TestMap m;
    m.extra_relations =
        "  <relation id=\"108\">\n    <member type=\"way\" ref=\"1\" role=\"left\"/>\n"
        "    <tag k=\"type\" v=\"lanelet\"/>\n  </relation>\n";
    expect_map_error(m.xml(), "relation 108", "lanelet has no right boundary");
  }
  {
    TestMap m;
    m.ways[20] = {1};
    m.extra_relations = TestMap::lanelet(109, 20, 1, "", "");
    expect_map_error(m.xml(), "relation 109", "left boundary way 20 has fewer than 2 nodes");
  }
  {
    TestMap m;
    m.extra_nodes = "  <node id=\"90\" lat=\"north\" lon=\"0\"/>\n";
    expect_map_error(m.xml(), "node 90", "lat must be a number");
  }
  {
    TestMap m;
    m.extra_nodes = "  <node id=\"1\" lat=\"0\" lon=\"0\"/>\n";
    expect_map_error(m.xml(), "node 1", "duplicate id");
  }
  {
    TestMap m;
    m.extra_relations = TestMap::lanelet(
        110, 3, 1, "    <member type=\"relation\" ref=\"501\" role=\"regulatory_element\"/>\n", "");
    m.extra_relations +=
        "  <relation id=\"501\">\n    <tag k=\"type\" v=\"regulatory_element\"/>\n"
        "    <tag k=\"subtype\" v=\"speed_limit\"/>\n    <tag k=\"sign_type\" v=\"fast\"/>\n"
        "  </relation>\n";
    expect_map_error(m.xml(), "relation 501", "speed limit 'fast' is not a speed");
  }
  {
    TestMap m;
    m.extra_relations = TestMap::lanelet(
        111, 3, 1, "    <member type=\"relation\" ref=\"999\" role=\"regulatory_element\"/>\n", "");
    expect_map_error(m.xml(), "relation 111", "regulatory element 999 does not exist");
  }
  expect_map_error("<?xml version=\"1.0\"?>\n<osm>\n  <node id=\"1\" lat=\"0\"\n</osm>\n", "line 3",
                   "");
  expect_map_error("<?xml version=\"1.0\"?>\n<map/>\n", "document", "root element is not <osm>");
  expect_map_error("<?xml version=\"1.0\"?>\n<osm/>\n", "document", "holds no lanelet");

  TempDir dir;
  EXPECT_THROW(read_lanelet2_map(dir.path() / "missing.osm"), MapFileError);
}

TEST(MapLookup, BesideTheSitesInTheDatasetLayoutOrGiven) {
  TempDir dir;
  const std::string map = TestMap().xml();
  // ../shared/data/interaction: maps/ beside the site folders.
  const auto ours = dir.write("interaction/S1/vehicle_tracks_000.csv", "");
  const auto ours_map = dir.write("interaction/maps/S1.osm", map);
  EXPECT_EQ(find_site_map(ours, "S1"), ours_map);
  // The dataset's layout: recorded_trackfiles/<SITE>/ next to maps/.
  const auto official = dir.write("INTERACTION/recorded_trackfiles/S2/vehicle_tracks_000.csv", "");
  const auto official_map = dir.write("INTERACTION/maps/S2.osm", map);
  EXPECT_EQ(find_site_map(official, "S2"), official_map);
  // --maps DIR: there and nowhere else.
  const auto given = dir.write("elsewhere/S1.osm", map);
  EXPECT_EQ(find_site_map(ours, "S1", dir.path() / "elsewhere"), given);
  EXPECT_FALSE(find_site_map(official, "S2", dir.path() / "elsewhere"));
  EXPECT_FALSE(find_site_map(ours, "S3"));

  SiteMaps maps;
  const auto first = maps.get(ours, "S1");
  ASSERT_TRUE(first);
  EXPECT_EQ(first->lanelets().size(), 7u);
  EXPECT_EQ(maps.get(ours, "S1"), first);  // read once
  EXPECT_FALSE(maps.get(ours, "S3"));
  dir.write("interaction/maps/S4.osm", "<osm/>");
  EXPECT_THROW(maps.get(dir.path() / "interaction/S4/x.csv", "S4"), MapFileError);
}

// The projection check on every recorded site: the share of logged vehicle rows inside some
// lanelet of the site's map.
TEST(RecordedMaps, LoggedVehiclesLieInsideLanelets) {
  CLEARCERT_SKIP_WITHOUT_RECORDINGS();
  const auto maps = interaction_dir() / "maps";
  if (!std::filesystem::is_directory(maps)) {
    GTEST_SKIP() << "no maps at " << maps << " (the dataset's maps/ folder)";
  }
  std::map<std::string, std::vector<std::filesystem::path>> sites;
  for (const auto& file : find_track_files(interaction_dir())) {
    sites[file.parent_path().filename().string()].push_back(file);
  }
  ASSERT_FALSE(sites.empty());
  // Three recordings per site keep the test at ≈ 1 s (≈ 4 s under ASan);
  // CLEARCERT_MAP_CHECK_ALL=1 checks all 97 (docs/replay.md quotes that run).
  const char* all = std::getenv("CLEARCERT_MAP_CHECK_ALL");
  const bool every_recording = all && std::string(all) == "1";
  for (auto& [site, files] : sites) {
    const LaneMap map = read_lanelet2_map(maps / (site + ".osm"));
    if (!every_recording && files.size() > 3) files.resize(3);
    std::size_t rows = 0, inside = 0;
    for (const auto& file : files) {
      const Recording recording = load_recording(file);
      for (const Track& track : recording.tracks) {
        for (const TrackState& s : track.states) {
          ++rows;
          inside += map.drivable({s.pose.x, s.pose.y}) ? 1 : 0;
        }
      }
    }
    const double share = static_cast<double>(inside) / static_cast<double>(rows);
    std::cout << site << ": " << inside << " of " << rows << " rows inside a lanelet ("
              << 100 * share << " %)\n";
    EXPECT_GE(share, 0.95) << site;
  }
}

// Boundaries put in the driving direction: the lanelet a moving vehicle is matched to runs
// its way (heading within 35°) for ≥ 90 % of its rows, on the first recording of each site.
TEST(RecordedMaps, MatchedLaneletsRunWithTheTraffic) {
  CLEARCERT_SKIP_WITHOUT_RECORDINGS();
  const auto maps = interaction_dir() / "maps";
  if (!std::filesystem::is_directory(maps)) GTEST_SKIP() << "no maps at " << maps;
  std::map<std::string, std::filesystem::path> first;
  for (const auto& file : find_track_files(interaction_dir())) {
    first.emplace(file.parent_path().filename().string(), file);
  }
  for (const auto& [site, file] : first) {
    const LaneMap map = read_lanelet2_map(maps / (site + ".osm"));
    const Recording recording = load_recording(file);
    std::size_t moving = 0, agree = 0;
    for (const Track& track : recording.tracks) {
      for (const TrackState& s : track.states) {
        if (std::hypot(s.vx, s.vy) < 2) continue;
        ++moving;
        const auto m = map.match(s.pose);
        if (m && std::abs(std::remainder(s.pose.yaw - m->heading, 2 * std::numbers::pi)) < 0.6) {
          ++agree;
        }
      }
    }
    EXPECT_GE(static_cast<double>(agree), 0.9 * static_cast<double>(moving)) << site;
  }
}

// The SUMO world's networks fill the same LaneMap: its vehicles drive inside its lanes, the
// lanes are connected, and the multi-lane edges have neighbours.
TEST(SumoNets, SimulatedVehiclesLieInsideTheNetworksLanes) {
  const auto world = testing::sumo_world_dir();
  if (!std::filesystem::exists(world / "world.json")) {
    FAIL() << "no SUMO world at " << world << ": run the tests with ctest (its fixture makes it)";
  }
  std::map<std::string, std::filesystem::path> first;
  for (const auto& file : find_track_files(world)) {
    first.emplace(file.parent_path().filename().string(), file);
  }
  ASSERT_EQ(first.size(), 3u);
  std::size_t neighbours = 0;
  for (const auto& [site, file] : first) {
    const auto map_file = find_site_map(file, site);
    ASSERT_TRUE(map_file) << site;
    EXPECT_EQ(map_file->filename().string(), site + ".net.xml");
    const LaneMap map = read_sumo_net(*map_file);
    std::size_t linked = 0;
    for (const Lanelet& l : map.lanelets()) {
      linked += !l.successors.empty() || !l.predecessors.empty();
      neighbours += l.left_neighbour.has_value();
      EXPECT_GT(l.speed_limit, 0);
    }
    EXPECT_EQ(linked, map.lanelets().size()) << site;  // no lane is an island
    const Recording recording = load_recording(file);
    std::size_t rows = 0, inside = 0;
    for (const Track& track : recording.tracks) {
      for (const TrackState& s : track.states) {
        ++rows;
        inside += map.drivable({s.pose.x, s.pose.y}) ? 1 : 0;
      }
    }
    const double share = static_cast<double>(inside) / static_cast<double>(rows);
    std::cout << site << ": " << map.lanelets().size() << " lanes, " << inside << " of " << rows
              << " rows inside (" << 100 * share << " %)\n";
    EXPECT_GE(share, 0.95) << site;
  }
  EXPECT_GT(neighbours, 0u);  // the highway's three lanes
}

TEST(SumoNets, MalformedNetworksNameFileElementAndReason) {
  const std::string head = "<?xml version=\"1.0\"?>\n<net>\n  <edge id=\"E\">\n";
  const std::string tail = "  </edge>\n</net>\n";
  auto expect_error = [&](const std::string& lanes, const std::string& element,
                          const std::string& reason) {
    try {
      parse_sumo_net(head + lanes + tail, "bad.net.xml");
      ADD_FAILURE() << "no error for " << element;
    } catch (const MapFileError& e) {
      EXPECT_EQ(e.element(), element);
      EXPECT_NE(e.reason().find(reason), std::string::npos) << e.what();
    }
  };
  expect_error(R"(    <lane id="E_0" index="0" speed="13.9" shape="0,0"/>
)", "lane E_0",
               "at least 2 distinct points");
  expect_error(R"(    <lane id="E_0" index="0" speed="fast" shape="0,0 10,0"/>
)", "lane E_0",
               "speed must be a positive number");
  expect_error(R"(    <lane id="E_0" index="0" speed="13.9" shape="0,0 ten,0"/>
)", "lane E_0",
               "shape point 'ten,0' is not x,y");
  expect_error(R"(    <lane id="E_0" index="0" speed="13.9" width="-1" shape="0,0 10,0"/>
)",
               "lane E_0", "width must be a positive number");
  expect_error("", "document", "holds no lane for cars");
  // A straight two-lane edge: lane 1 is lane 0's left neighbour, 3.2 m wide by default.
  const LaneMap two = parse_sumo_net(
      head +
          R"(    <lane id="E_0" index="0" speed="13.9" shape="0,0 50,0"/>
    <lane id="E_1" index="1" speed="13.9" shape="0,3.2 50,3.2"/>
)" + tail,
      "two.net.xml");
  ASSERT_EQ(two.lanelets().size(), 2u);
  EXPECT_EQ(two.lanelet(0).left_neighbour, 1u);
  EXPECT_TRUE(two.drivable({25, 4.7}));
  EXPECT_FALSE(two.drivable({25, 4.9}));
  EXPECT_NEAR(two.lanelet(0).speed_limit, 13.9, 1e-12);
}

// Every recorded site's map parses into lanelets with speed limits (its parse time is
// bench_replay's BM_ParseRecordedMaps, docs/benchmarks.md).
TEST(RecordedMaps, EveryMapParses) {
  const auto maps = interaction_dir() / "maps";
  if (!std::filesystem::is_directory(maps)) {
    GTEST_SKIP() << "no maps at " << maps << " (set CLEARCERT_DATA_DIR to a copy of the dataset)";
  }
  std::size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(maps)) {
    if (entry.path().extension() != ".osm") continue;
    const LaneMap map = read_lanelet2_map(entry.path());
    ++files;
    EXPECT_FALSE(map.lanelets().empty()) << entry.path();
    std::map<long, std::size_t> mph;  // speed limit (mph) → lanelets
    for (const Lanelet& l : map.lanelets()) {
      EXPECT_GT(l.speed_limit, 0.0) << entry.path();
      ++mph[std::lround(l.speed_limit / 0.44704)];
    }
    std::cout << entry.path().filename().string() << ":";
    for (const auto& [limit, count] : mph) std::cout << " " << count << " × " << limit << " mph";
    std::cout << "\n";
  }
  EXPECT_EQ(files, 7u);
}

}  // namespace
}  // namespace clearcert::replay
