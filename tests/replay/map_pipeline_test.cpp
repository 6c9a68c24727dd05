// The map-aware pipeline: lanelet routes to the goal on the hand-made map, proposals along the
// lane at the speed limit, PDM's drivable-area gate in the native selector, which pipeline a
// study runs, and the no-future-leak test extended to the ego's own rows.
#include "clearcert/replay/map_pipeline.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include "clearcert/error.hpp"
#include "clearcert/replay/lane_route.hpp"
#include "clearcert/replay/lanelet2_reader.hpp"
#include "clearcert/replay/native.hpp"
#include "clearcert/replay/predictor.hpp"
#include "clearcert/replay/scenario.hpp"
#include "clearcert/replay/sessions.hpp"
#include "clearcert/replay/study.hpp"
#include "test_data.hpp"
#include "test_map.hpp"

namespace clearcert::replay {
namespace {

using testing::TempDir;
using testing::TestMap;

constexpr double kMph = 0.44704;

class MapRoute : public ::testing::Test {
 protected:
  MapRoute() : map_(parse_lanelet2_map(TestMap().xml(), "test.osm")) {}
  std::vector<std::int64_t> ids(const LaneRoute& r) const {
    std::vector<std::int64_t> out;
    for (std::size_t i : r.lanelets) out.push_back(map_.lanelet(i).id);
    return out;
  }
  LaneMap map_;
  MapConfig config_;
};

TEST_F(MapRoute, FollowsTheLaneletsToTheGoal) {
  const LaneRoute r = lane_route(map_, {10, 1.25, 0}, {56.5, -8, -1.3}, config_);
  EXPECT_EQ(r.source, RouteSource::kGoal);
  EXPECT_EQ(ids(r), (std::vector<std::int64_t>{100, 106}));  // T is a dead end
  ASSERT_GE(r.centre.size(), 3u);
  EXPECT_NEAR(r.centre.front().x, 10, 1e-6);  // the ego's foot point on the centre line
  EXPECT_NEAR(r.centre.front().y, 1.75, 1e-6);
  EXPECT_NEAR(r.lateral, -0.5, 1e-6);
  EXPECT_NEAR(r.speed_limit, 40 * kMph, 1e-9);
  EXPECT_NEAR(r.centre.back().x, 56.75, 1e-6);  // the end of the turn
  EXPECT_NEAR(r.centre.back().y, -10, 1e-6);
  for (const Pose& p : r.centre) {
    if (p.x < 50) {
      EXPECT_NEAR(p.y, 1.75, 1e-6);
    }
  }
}

TEST_F(MapRoute, ChangesLanesToReachTheGoal) {
  const LaneRoute r = lane_route(map_, {10, 5.25, 0}, {56.5, -8, -1.3}, config_);
  EXPECT_EQ(r.source, RouteSource::kGoal);
  EXPECT_EQ(ids(r), (std::vector<std::int64_t>{102, 100, 106}));
  EXPECT_NEAR(r.speed_limit, 30 / 3.6, 1e-9);  // B1's own limit
  // It leaves B's centre line at the ego and is on A's within the lane-change length.
  for (const Pose& p : r.centre) {
    if (p.x > 10 + config_.lane_change_length + 1e-6 && p.x < 50) {
      EXPECT_NEAR(p.y, 1.75, 1e-6);
    }
  }
}

TEST_F(MapRoute, WithoutAReachableGoalGoesStraightAhead) {
  // The goal lies in the oncoming lane: no path, so the straightest successors (A2, not T).
  const LaneRoute r = lane_route(map_, {10, 1.75, 0}, {25, 8.75, std::numbers::pi}, config_);
  EXPECT_EQ(r.source, RouteSource::kAhead);
  EXPECT_EQ(ids(r), (std::vector<std::int64_t>{100, 101}));
  EXPECT_NEAR(r.centre.back().x, 100, 1e-6);
  // Off the map: a straight line along the heading at the nearest lane's limit (C2, 25 mph).
  const LaneRoute off = lane_route(map_, {25, 30, 0.3}, {56.5, -8, -1.3}, config_);
  EXPECT_EQ(off.source, RouteSource::kOffMap);
  EXPECT_TRUE(off.lanelets.empty());
  ASSERT_EQ(off.centre.size(), 1u);
  EXPECT_EQ(off.final_heading, 0.3);
  EXPECT_NEAR(off.speed_limit, 25 * kMph, 1e-9);
}

TEST_F(MapRoute, DrivableAreaGateChecksEveryCornerOfEveryPose) {
  std::vector<Pose> along{{10, 1.75, 0}, {20, 1.75, 0}, {30, 1.75, 0}};
  EXPECT_TRUE(in_drivable_area(along, {4.5, 1.8}, map_));
  EXPECT_FALSE(in_drivable_area(along, {4.5, 4.0}, map_));  // 2 m either side: over the edge
  along.push_back({40, 0.5, 0});                            // the right corners at y = −0.4
  EXPECT_FALSE(in_drivable_area(along, {4.5, 1.8}, map_));
  EXPECT_TRUE(in_drivable_area(std::vector<Pose>{{40, 3.5, 0}}, {4.5, 1.8}, map_));  // on the line
}

// The predictor's lane-following mode: an agent near the end of A1 follows A2 or turns into T,
// each sample along a centre line; without the map the same mode turns off the road.
TEST_F(MapRoute, PredictedAgentsFollowSuccessorLanelets) {
  std::vector<TrackState> states;
  for (int i = 0; i <= 10; ++i) {
    states.push_back({i, 0.1 * i, {41.0 + 0.3 * i, 1.5, 0.0}, 3.0, 0.0});
  }
  const AgentHistory agent{7, {4.5, 1.8}, states};
  PredictorConfig config;
  config.w_constant_velocity = config.w_history_trend = config.w_brake = 0;
  config.w_turn = 1;
  const std::size_t K = 41;
  const auto on = predict(std::span(&agent, 1), config, K, 0.1, 42, &map_);
  const auto off = predict(std::span(&agent, 1), config, K, 0.1, 42);
  std::size_t straight = 0, turned = 0, off_road_without_map = 0;
  for (std::size_t f = 1; f <= config.samples; ++f) {
    const Pose& end = on[f * K + K - 1];
    EXPECT_TRUE(map_.drivable({end.x, end.y})) << f << ": " << end.x << ", " << end.y;
    if (std::abs(end.y - 1.75) < 1e-6) ++straight;  // still on A's centre line
    if (end.x > 50 && end.y < 1.7) ++turned;        // on T's

    // The offset at t = 0 (−0.25 m) has settled after 2 s: on a centre line.
    const Pose& mid = on[f * K + 25];
    const auto m = map_.match(mid);
    ASSERT_TRUE(m);
    EXPECT_LT(std::abs(m->lateral), 1e-6);
    const Pose& free = off[f * K + K - 1];
    off_road_without_map += !map_.drivable({free.x, free.y});
  }
  EXPECT_EQ(straight + turned, config.samples);
  EXPECT_GT(straight, 10u);
  EXPECT_GT(turned, 10u);
  EXPECT_GT(off_road_without_map, 0u);
  EXPECT_EQ(on[0].x, off[0].x);  // the nominal is constant velocity either way
  EXPECT_EQ(on[K - 1].x, off[K - 1].x);
}

// One synthetic recording on the hand-made map: a car in lane A (centre y = 1.75) at 3 m/s and a
// pedestrian on the verge (y = −3) beside it (an agent within the eligibility radius that can be
// no ego).
struct LaneScene {
  TempDir dir;
  std::filesystem::path file =
      dir.write("interaction/S/vehicle_tracks_000.csv",
                testing::lane_vehicles_csv(310, {1.75, -3.0}, 3.0, {"car", "pedestrian"}));
  std::filesystem::path map_file = dir.write("interaction/maps/S.osm", TestMap().xml());
  Recording rec = load_recording(file);
  LaneMap map = read_lanelet2_map(map_file);

  Window first_window(MapMode mode) const {
    ScenarioConfig config;
    config.maps.mode = mode;
    const auto sessions = split_recording(rec, config.sessions);
    return build_session_windows(rec, sessions.at(0), config, &map).at(0);
  }
};

TEST(MapPipeline, ProposalsFollowTheLaneAtTheSpeedLimitAndStayOnTheRoad) {
  const LaneScene scene;
  const Window on = scene.first_window(MapMode::kOn);
  const Window off = scene.first_window(MapMode::kOff);
  const QueryScenario& q = on.query;
  EXPECT_EQ(q.ego_id, 1);
  EXPECT_EQ(q.route_source, RouteSource::kGoal);
  ASSERT_EQ(q.candidate_count, 15u);
  const std::size_t K = q.steps;
  // Offset 0 (candidates 5…9) keeps to the centre line.
  for (std::size_t c = 5; c < 10; ++c) {
    for (std::size_t k = 0; k < K; ++k) EXPECT_NEAR(q.candidates[c * K + k].y, 1.75, 1e-6);
  }
  // The full-speed candidate aims at A's 40 mph limit, the map-less one at max(5 m/s, 3 m/s).
  const auto reach = [K](const QueryScenario& x, std::size_t c) {
    return x.candidates[c * K + K - 1].x - x.candidates[c * K].x;
  };
  EXPECT_GT(reach(q, 9), reach(off.query, 9) + 1.0);
  // The gate: offset −1 puts the right corners off the road (y < 0) — score 0; offset +1 is
  // in lane B, still road. Without a map no gate.
  for (std::size_t c = 0; c < 5; ++c) {
    EXPECT_EQ(q.native_scores[c], 0.0) << c;
    EXPECT_GT(off.query.native_scores[c], 0.0) << c;
  }
  for (std::size_t c = 5; c < 15; ++c) EXPECT_GT(q.native_scores[c], 0.0) << c;
  // Without its map the map-aware window cannot be built.
  ScenarioConfig config;
  config.maps.mode = MapMode::kOn;
  EXPECT_THROW(
      build_session_windows(scene.rec, split_recording(scene.rec, config.sessions).at(0), config),
      InvalidArgument);
}

TEST(MapPipeline, AStudyRunsTheMapAwarePipelineWhereEverySiteHasAMap) {
  TempDir dir;
  const auto csv = testing::lane_vehicles_csv(310, {1.75, -3.0}, 3.0, {"car", "pedestrian"});
  dir.write("data/S1/vehicle_tracks_000.csv", csv);
  dir.write("data/S2/vehicle_tracks_000.csv", csv);
  const auto data = dir.path() / "data";
  ReplayConfig config;
  config.scenario.maps.mode = MapMode::kAuto;
  EXPECT_EQ(resolve_maps(config, data).scenario.maps.mode, MapMode::kOff);  // no maps at all
  dir.write("data/maps/S1.osm", TestMap().xml());
  try {
    resolve_maps(config, data);
    ADD_FAILURE() << "a site without a map";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "maps");
    EXPECT_NE(e.reason().find("no map for site(s) S2 (1 of 2 sites have one)"), std::string::npos)
        << e.what();
  }
  config.scenario.maps.mode = MapMode::kOff;  // --no-maps
  EXPECT_EQ(resolve_maps(config, data).scenario.maps.mode, MapMode::kOff);
  dir.write("data/maps/S2.osm", TestMap().xml());
  config.scenario.maps.mode = MapMode::kAuto;
  const ReplayConfig on = resolve_maps(config, data);
  EXPECT_EQ(on.scenario.maps.mode, MapMode::kOn);
  // --maps DIR (mode on) looks there only.
  ReplayConfig given = config;
  given.scenario.maps.mode = MapMode::kOn;
  given.scenario.maps.dir = dir.path() / "data/S1";
  EXPECT_THROW(resolve_maps(given, data), InvalidArgument);

  // Its own fingerprint; an unresolved mode has none.
  ReplayConfig off;
  EXPECT_NE(pipeline_fingerprint(on, on.statistics[0]),
            pipeline_fingerprint(off, off.statistics[0]));
  EXPECT_THROW(planner_config(config), InvalidArgument);

  // The study end to end: the map-aware rows carry its fingerprint and results.json says so.
  ReplayConfig study = config;
  study.scenario.maps.dir.clear();
  study.repeated_splits = 2;
  const StudyResult result = run_study(data, study);
  EXPECT_EQ(result.maps, MapMode::kOn);
  ASSERT_FALSE(result.rows.empty());
  EXPECT_EQ(result.rows.front().fingerprint, pipeline_fingerprint(on, on.statistics[0]));
  EXPECT_EQ(result.route_sources.at("goal"), result.windows);
}

TEST(MapPipeline, ConfigFileSettings) {
  TempDir dir;
  const auto good =
      dir.write("good.json", R"({"scenario": {"maps": {"mode": "on", "lane_change_cost": 5}}})");
  const ReplayConfig c = load_config(good, ReplayConfig{});
  EXPECT_EQ(c.scenario.maps.mode, MapMode::kOn);
  EXPECT_EQ(c.scenario.maps.lane_change_cost, 5.0);
  const auto bad = dir.write("bad.json", R"({"scenario": {"maps": {"mode": "sometimes"}}})");
  try {
    load_config(bad, ReplayConfig{});
    ADD_FAILURE() << "no error";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "config.scenario.maps.mode");
  }
  const auto negative = dir.write("neg.json", R"({"scenario": {"maps": {"route_length": -1}}})");
  EXPECT_THROW(load_config(negative, ReplayConfig{}), InvalidArgument);
  // Another lane-change cost is another planner.
  ReplayConfig five = c, ten = c;
  ten.scenario.maps.lane_change_cost = 10;
  EXPECT_NE(pipeline_fingerprint(five, five.statistics[0]),
            pipeline_fingerprint(ten, ten.statistics[0]));
}

// Ego and other agents' rows after t = 0 rewritten — except the ego's last row, its mission
// goal — leave every map-aware query bit-identical; the map-less pipeline, whose route and target
// speed are the ego's logged future, does change.
TEST(MapPipeline, NoFutureLeakOfTheEgoBeyondItsGoal) {
  CLEARCERT_SKIP_WITHOUT_RECORDINGS();
  const auto map_file = testing::interaction_dir() / "maps" / "DR_USA_Roundabout_FT.osm";
  if (!std::filesystem::exists(map_file)) GTEST_SKIP() << "no map at " << map_file;
  const LaneMap map = read_lanelet2_map(map_file);
  const Recording rec = load_recording(testing::sample_recording(testing::Traffic::kRecorded));
  ScenarioConfig on;
  on.sessions.every_second = true;
  on.maps.mode = MapMode::kOn;
  ScenarioConfig off = on;
  off.maps.mode = MapMode::kOff;
  const auto sessions = split_recording(rec, on.sessions);
  std::size_t checked = 0, map_less_changed = 0;
  for (std::size_t si : {std::size_t{0}, sessions.size() / 2, sessions.size() - 1}) {
    const Session& s = sessions[si];
    const auto original = build_session_windows(rec, s, on, &map);
    const auto original_off = build_session_windows(rec, s, off);
    for (std::size_t wi = 0; wi < original.size(); wi += 8) {
      const QueryScenario& q = original[wi].query;
      Recording changed = rec;
      for (Track& t : changed.tracks) {
        for (std::size_t i = 0; i < t.states.size(); ++i) {
          TrackState& st = t.states[i];
          if (st.frame <= q.plan_frame) continue;
          if (t.id == q.ego_id && i + 1 == t.states.size()) continue;  // the goal
          st.pose.x += 1.5;
          st.pose.y -= 1.0;
          st.pose.yaw += 0.2;
          st.vx *= 1.5;
          st.vy *= 1.5;
        }
      }
      const auto rebuilt = build_session_windows(changed, s, on, &map);
      ASSERT_GT(rebuilt.size(), wi);
      const QueryScenario& r = rebuilt[wi].query;
      ASSERT_EQ(r.window, q.window);
      EXPECT_EQ(r.ego_id, q.ego_id);
      EXPECT_EQ(r.route_source, q.route_source);
      EXPECT_EQ(r.agent_ids, q.agent_ids);
      EXPECT_TRUE(r.candidates.size() == q.candidates.size() &&
                  std::equal(r.candidates.begin(), r.candidates.end(), q.candidates.begin(),
                             [](const Pose& a, const Pose& b) {
                               return a.x == b.x && a.y == b.y && a.yaw == b.yaw;
                             }));
      EXPECT_TRUE(std::equal(
          r.predicted.begin(), r.predicted.end(), q.predicted.begin(), q.predicted.end(),
          [](const Pose& a, const Pose& b) { return a.x == b.x && a.y == b.y && a.yaw == b.yaw; }));
      EXPECT_EQ(r.native_index, q.native_index);
      EXPECT_EQ(r.native_scores, q.native_scores);
      ++checked;
      // The same rewrite does reach the map-less planner.
      const auto rebuilt_off = build_session_windows(changed, s, off);
      const auto& a = original_off.at(wi).query.candidates;
      const auto& b = rebuilt_off.at(wi).query.candidates;
      map_less_changed += !std::equal(a.begin(), a.end(), b.begin(), b.end(),
                                      [](const Pose& x, const Pose& y) { return x.x == y.x; });
    }
  }
  EXPECT_GE(checked, 6u);
  EXPECT_EQ(map_less_changed, checked);
}

}  // namespace
}  // namespace clearcert::replay
