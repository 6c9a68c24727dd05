// Planning windows built from a recording (recorded and simulated traffic alike): shapes, the
// nominal predictor, determinism, and the no-future-leak property (other agents' future rows change no query, no prediction
// and no selection — only the realized outcome).
#include "clearcert/replay/scenario.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <set>

#include "clearcert/replay/study.hpp"
#include "test_data.hpp"

namespace clearcert::replay {
namespace {

using testing::Traffic;

class Scenario : public testing::TrafficTest {
 protected:
  const Recording& rec() {
    static std::map<Traffic, Recording> cache;
    auto it = cache.find(GetParam());
    if (it == cache.end()) {
      it = cache.emplace(GetParam(), load_recording(testing::sample_recording(GetParam()))).first;
    }
    return it->second;
  }
  // The sessions tests look at: the first, the middle one, the last.
  std::vector<Session> sessions(const SessionConfig& config) {
    const auto all = split_recording(rec(), config);
    EXPECT_GE(all.size(), 5u);
    return all;
  }
};

bool same(const std::vector<Pose>& a, const std::vector<Pose>& b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](auto& p, auto& q) {
           return p.x == q.x && p.y == q.y && p.yaw == q.yaw;
         });
}

void expect_same_query(const QueryScenario& a, const QueryScenario& b) {
  EXPECT_EQ(a.session, b.session);
  EXPECT_EQ(a.window, b.window);
  EXPECT_EQ(a.plan_frame, b.plan_frame);
  EXPECT_EQ(a.ego_id, b.ego_id);
  EXPECT_TRUE(same(a.candidates, b.candidates));
  EXPECT_EQ(a.agent_ids, b.agent_ids);
  EXPECT_TRUE(same(a.predicted, b.predicted));
  EXPECT_EQ(a.predicted_valid, b.predicted_valid);
  EXPECT_EQ(a.native_index, b.native_index);
  EXPECT_EQ(a.native_scores, b.native_scores);
}

TEST_P(Scenario, WindowsHaveTheProtocolShape) {
  const Recording& rec = this->rec();
  const ScenarioConfig config;
  std::size_t windows = 0;
  const auto all = sessions(config.sessions);
  for (const Session& s : all) {
    for (const Window& w : build_session_windows(rec, s, config)) {
      ++windows;
      const QueryScenario& q = w.query;
      ASSERT_EQ(q.candidate_count, 15u);
      ASSERT_EQ(q.steps, 41u);
      ASSERT_EQ(q.candidates.size(), 15u * 41u);
      ASSERT_EQ(q.futures, 65u);
      const std::size_t J = q.agent_ids.size();
      ASSERT_GE(J, 1u);
      ASSERT_LE(J, 12u);
      ASSERT_EQ(q.predicted.size(), 65u * J * 41u);
      ASSERT_EQ(q.native_scores.size(), 15u);
      ASSERT_TRUE(q.native_index.has_value());
      EXPECT_EQ(q.native_scores[*q.native_index],
                *std::max_element(q.native_scores.begin(), q.native_scores.end()));
      // Every candidate starts at the ego's logged pose at t = 0.
      for (std::size_t c = 0; c < 15; ++c) {
        EXPECT_EQ(q.candidates[c * 41].x, q.ego_pose.x);
        EXPECT_EQ(q.candidates[c * 41].y, q.ego_pose.y);
      }
      // The ego is tracked through its history and the horizon.
      const Track* ego = rec.find(q.ego_id);
      ASSERT_NE(ego, nullptr);
      EXPECT_NE(ego->at_frame(q.plan_frame - 10), nullptr);
      EXPECT_NE(ego->at_frame(q.plan_frame + 40), nullptr);
      // Eligibility: the nearest predicted agent is within the radius at t = 0; nominal is
      // constant velocity from its state at t = 0.
      const TrackState* near = rec.find(q.agent_ids[0])->at_frame(q.plan_frame);
      ASSERT_NE(near, nullptr);
      EXPECT_LE(std::hypot(near->pose.x - q.ego_pose.x, near->pose.y - q.ego_pose.y), 20.0);
      EXPECT_NEAR(q.predicted[40].x, near->pose.x + 4.0 * near->vx, 1e-9);
      EXPECT_NEAR(q.predicted[40].y, near->pose.y + 4.0 * near->vy, 1e-9);
      // The outcome holds every other logged agent of the horizon, the predicted ones included,
      // and not the ego.
      const auto& ids = w.outcome.agent_ids;
      EXPECT_EQ(std::count(ids.begin(), ids.end(), q.ego_id), 0);
      for (auto id : q.agent_ids) EXPECT_EQ(std::count(ids.begin(), ids.end(), id), 1);
      EXPECT_GE(ids.size(), J);
      EXPECT_NO_THROW(validate(q.problem().candidates));
      EXPECT_NO_THROW(validate(q.problem().predicted));
      EXPECT_NO_THROW(validate(w.outcome.logged()));
    }
  }
  EXPECT_EQ(windows, all.size());  // one per session by default: busy traffic, all eligible
}

TEST_P(Scenario, SameInputsGiveIdenticalWindows) {
  const Recording& rec = this->rec();
  ScenarioConfig config;
  const Session s = sessions(config.sessions)[2];
  const auto a = build_session_windows(rec, s, config);
  const auto b = build_session_windows(rec, s, config);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) expect_same_query(a[i].query, b[i].query);
  // Samples are not all equal to the nominal future: the predictor is stochastic.
  const auto& q = a[0].query;
  const std::size_t JK = q.agent_ids.size() * q.steps;
  EXPECT_NE(q.predicted[JK + 40].x, q.predicted[40].x);
}

TEST_P(Scenario, EverySecondFollowsOneEgoWhileEligible) {
  const Recording& rec = this->rec();
  ScenarioConfig config;
  config.sessions.every_second = true;
  const auto all = sessions(config.sessions);
  const Session s = all[all.size() / 2];
  const auto windows = build_session_windows(rec, s, config);
  ASSERT_GT(windows.size(), 10u);
  std::size_t changes = 0;
  for (std::size_t i = 1; i < windows.size(); ++i) {
    const auto& prev = windows[i - 1].query;
    const auto& cur = windows[i].query;
    EXPECT_GT(cur.window, prev.window);
    if (cur.ego_id == prev.ego_id) continue;
    ++changes;
    // A change of ego only when the previous one can no longer be the ego: it is not tracked
    // through this window's history and horizon, or not moving, or alone.
    const Track* old = rec.find(prev.ego_id);
    const TrackState* now = old->at_frame(cur.plan_frame);
    const bool tracked =
        now && old->at_frame(cur.plan_frame - 10) && old->at_frame(cur.plan_frame + 40);
    EXPECT_TRUE(!tracked || std::hypot(now->vx, now->vy) < 1.0 ||
                std::none_of(rec.present(cur.plan_frame).begin(), rec.present(cur.plan_frame).end(),
                             [&](std::uint32_t i) {
                               const TrackState* o = rec.tracks[i].at_frame(cur.plan_frame);
                               return rec.tracks[i].id != prev.ego_id &&
                                      std::hypot(o->pose.x - now->pose.x,
                                                 o->pose.y - now->pose.y) <= 20.0;
                             }))
        << "ego " << prev.ego_id << " dropped at slot " << cur.window;
  }
  EXPECT_LT(changes, windows.size() - 1);
}

// The recording as a track file again, with the rows after the plan frame changed for every
// agent that is not one of `egos` (the session's egos up to now: their own routes are what a
// planner drives along, read by design): even-id agents are moved (positions, velocities, headings), odd-id agents vanish
// (their rows after the plan frame are deleted), and agents whose track ends within the horizon
// get invented rows up to its end. Same site and file name, so the same ids.
std::filesystem::path with_changed_future(const testing::TempDir& dir, const Recording& rec,
                                          const std::set<std::int64_t>& egos,
                                          std::int64_t plan_frame) {
  auto num = [](double v) {
    char buf[64];
    auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, ptr);
  };
  std::string csv = "track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width\n";
  for (const Track& original : rec.tracks) {
    Track t = original;
    const TrackState last = t.states.back();
    const bool ego = egos.count(t.id) > 0;
    if (!ego && t.id % 2 == 0 && last.frame >= plan_frame - 10 &&
        last.frame < plan_frame + 40) {
      for (std::int64_t f = last.frame + 1; f <= plan_frame + 40; ++f) {
        TrackState s = last;
        const double dt = 0.1 * static_cast<double>(f - last.frame);
        s.frame = f;
        s.time = last.time + dt;
        s.pose.x += last.vx * dt;
        s.pose.y += last.vy * dt;
        t.states.push_back(s);
      }
    }
    for (TrackState s : t.states) {
      if (!ego && s.frame > plan_frame) {
        if (t.id % 2 != 0) continue;
        s.pose.x += 7.0;
        s.pose.y -= 3.0;
        s.pose.yaw += 1.0;
        s.vx = -s.vx;
        s.vy += 2.0;
      }
      csv += std::to_string(t.id) + "," + std::to_string(s.frame) + "," +
             std::to_string(std::llround(s.time * 1000.0)) + "," + t.agent_type + "," +
             num(s.pose.x) + "," + num(s.pose.y) + "," + num(s.vx) + "," + num(s.vy) + "," +
             num(s.pose.yaw) + "," + num(t.box.length) + "," + num(t.box.width) + "\n";
    }
  }
  return dir.write(rec.site + "/" + rec.file, csv, true);
}

TEST_P(Scenario, NoFutureLeak) {
  const Recording& rec = this->rec();
  ReplayConfig config;
  config.scenario.sessions.every_second = true;
  std::size_t checked = 0, outcome_changed = 0;
  const auto all = sessions(config.scenario.sessions);
  for (std::size_t si : {std::size_t{0}, all.size() / 2, all.size() - 1}) {
    const Session& s = all[si];
    const auto original = build_session_windows(rec, s, config.scenario);
    for (std::size_t wi = 0; wi < original.size(); wi += 8) {
      const Window& w = original[wi];
      // The only future rows a decision up to now may read are the routes of the vehicles drawn
      // as ego at the slots up to now (a drawn vehicle whose route does not cover the horizon
      // leaves its slot ineligible). With a zero horizon choose_ego names the drawn vehicle.
      std::set<std::int64_t> egos;
      ScenarioConfig draw_only = config.scenario;
      draw_only.proposals.steps = 1;  // the horizon the route must cover: t = 0 only
      const auto frames = slot_frames(s, rec, config.scenario.sessions);
      for (std::uint32_t slot = 0; slot <= w.query.window; ++slot) {
        if (const auto drawn = choose_ego(rec, s, slot, frames[slot], draw_only)) {
          egos.insert(rec.tracks[drawn->track_index].id);
        }
      }
      for (std::size_t i = 0; i <= wi; ++i) egos.insert(original[i].query.ego_id);
      testing::TempDir dir;
      const Recording changed =
          load_recording(with_changed_future(dir, rec, egos, w.query.plan_frame));
      ASSERT_NE(changed.rows, rec.rows);  // the changes reached the file
      const auto rebuilt = build_session_windows(changed, s, config.scenario);
      const auto it = std::find_if(rebuilt.begin(), rebuilt.end(), [&](const Window& x) {
        return x.query.window == w.query.window;
      });
      ASSERT_NE(it, rebuilt.end());
      expect_same_query(w.query, it->query);
      const auto before = evaluate_window(w, config);
      const auto after = evaluate_window(*it, config);
      ASSERT_EQ(before.size(), after.size());
      for (std::size_t i = 0; i < before.size(); ++i) {
        EXPECT_EQ(before[i].selected, after[i].selected);
        EXPECT_EQ(before[i].m_hat, after[i].m_hat);
        outcome_changed += before[i].realized_hc != after[i].realized_hc;
      }
      ++checked;
    }
  }
  EXPECT_GE(checked, 6u);
  // The change did reach the data: the realized side moved.
  EXPECT_GT(outcome_changed, 0u);
}

TEST_P(Scenario, PastRowsDoChangeTheQuery) {
  // The comparison above can fail: moving another agent's state at t = 0 changes the prediction.
  const Recording& rec = this->rec();
  const ScenarioConfig config;
  const Session s = sessions(config.sessions)[1];
  const Window w = build_session_windows(rec, s, config).at(0);
  Recording changed = rec;
  for (Track& t : changed.tracks) {
    if (t.id != w.query.agent_ids[0]) continue;
    for (TrackState& st : t.states) {
      if (st.frame == w.query.plan_frame) st.pose.x += 0.5;
    }
  }
  const Window v = build_session_windows(changed, s, config).at(0);
  EXPECT_FALSE(same(w.query.predicted, v.query.predicted));
}

INSTANTIATE_TEST_SUITE_P(Traffic, Scenario,
                         ::testing::Values(Traffic::kRecorded, Traffic::kSumo),
                         testing::traffic_name);

}  // namespace
}  // namespace clearcert::replay
