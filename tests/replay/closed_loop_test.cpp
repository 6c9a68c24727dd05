// The closed-loop study (closed_loop.hpp): a hand-built scene where the intervention avoids the
// agent the native choice runs into, the no-future-leak property of every decision, the unit
// score and the disjoint split of the closed-loop certificate, the certificate's coverage on
// exchangeable synthetic sessions, the mission route and the native selector's closed-loop rules.
#include "clearcert/replay/closed_loop.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <utility>

#include "clearcert/conformal.hpp"
#include "clearcert/error.hpp"
#include "clearcert/replay/closed_loop_report.hpp"
#include "clearcert/replay/mission_route.hpp"
#include "clearcert/replay/native.hpp"
#include "clearcert/rng.hpp"
#include "test_data.hpp"

namespace clearcert::replay {
namespace {

using testing::Traffic;

struct Row {
  std::int64_t id;
  std::int64_t frame;
  double x, y, vx, vy;
};

std::string track_csv(const std::vector<Row>& rows) {
  std::ostringstream o;
  o << "track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width\n";
  for (const Row& r : rows) {
    o << r.id << ',' << r.frame << ',' << 100 * r.frame << ",car," << r.x << ',' << r.y << ','
      << r.vx << ',' << r.vy << ",0,4.5,1.8\n";
  }
  return o.str();
}

// A straight road along +x. The ego's vehicle (1) drives at 10 m/s on y = 0; a follower (3)
// 15 m behind at the same speed makes the first slot eligible (its track starts at the plan
// frame, so it has no history and is never drawn as the ego). A car (2) is parked 40 m ahead with
// its left side 0.2 m from the ego's lane-centre path; 4 s in — as the ego passes it — it pulls
// out 0.6 m into the lane within 0.2 s.
Recording parked_car_pulls_out() {
  std::vector<Row> rows;
  constexpr std::int64_t kFrames = 320, kPlan = 11;  // slot 0 plans after 1 s of history
  for (std::int64_t f = 1; f <= kFrames; ++f) {
    rows.push_back({1, f, 1.0 * (f - kPlan), 0.0, 10.0, 0.0});
  }
  for (std::int64_t f = 1; f <= kFrames; ++f) {
    const std::int64_t t = f - kPlan;  // frames since the rollout's start
    const double pull = std::clamp((t - 40) / 2.0, 0.0, 1.0) * 0.6;
    const double vy = (t > 40 && t <= 42) ? 3.0 : 0.0;
    rows.push_back({2, f, 40.0, -2.0 + pull, 0.0, vy});
  }
  for (std::int64_t f = kPlan; f <= kFrames; ++f) {
    rows.push_back({3, f, -15.0 + 1.0 * (f - kPlan), 0.0, 10.0, 0.0});
  }
  return parse_recording(track_csv(rows), "TEST_Straight", "vehicle_tracks_000.csv", "scene");
}

ClosedLoopConfig scene_config() {
  ClosedLoopConfig c;
  c.rollout_seconds = 8.0;
  // A clearance buffer of 1 m: the intervention keeps the native choice only when its m̂ ≥ 1 m.
  c.gate = 1.0;
  // The parked car is beside the lane, not in it: the IDM corridor is the two half widths and
  // 0.1 m, so only the candidates offset towards the car treat it as a leader.
  c.replay.scenario.proposals.leader_lateral_margin = 0.1;
  return c;
}

TEST(ClosedLoop, InterventionAvoidsTheAgentTheNativeChoiceRunsInto) {
  const Recording rec = parked_car_pulls_out();
  const ClosedLoopConfig config = scene_config();
  const auto sessions = split_recording(rec, config.replay.scenario.sessions);
  ASSERT_FALSE(sessions.empty());
  const auto s = roll_out_session(rec, sessions[0], config);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->ego_id, 1);
  ASSERT_TRUE(s->native_summary && s->proposed_summary);
  // The native proposal passes 0.2 m from the car and is hit when it pulls out.
  EXPECT_LT(s->native_summary->minimum, 0.0);
  // The intervention moved away from it beforehand and keeps a clearance.
  EXPECT_GT(s->proposed_summary->minimum, 0.2);
  std::size_t overrides = 0;
  for (const LoopWindow& w : s->windows) overrides += w.selected != w.native;
  EXPECT_GT(overrides, 0u);
  // Paired: both start from the same logged state.
  EXPECT_EQ(s->native.poses.front().x, s->proposed.poses.front().x);
}

// Every non-ego agent's rows after `frame` moved (positions, velocities, headings).
Recording with_rewritten_future(Recording rec, std::int64_t ego_id, std::int64_t frame) {
  for (Track& t : rec.tracks) {
    if (t.id == ego_id) continue;
    for (TrackState& s : t.states) {
      if (s.frame <= frame) continue;
      s.pose.x += 7.0;
      s.pose.y -= 3.0;
      s.pose.yaw += 1.0;
      s.vx = -s.vx;
      s.vy += 2.0;
    }
  }
  return rec;
}

bool same_poses(std::span<const Pose> a, std::span<const Pose> b) {
  return std::equal(a.begin(), a.end(), b.begin(), b.end(), [](const Pose& p, const Pose& q) {
    return p.x == q.x && p.y == q.y && p.yaw == q.yaw;
  });
}

class ClosedLoopTraffic : public testing::TrafficTest {};

TEST_P(ClosedLoopTraffic, RewritingTheFutureChangesNoDecisionMadeNow) {
  const Recording rec = load_recording(testing::sample_recording(GetParam()));
  ClosedLoopConfig config;
  config.rollout_seconds = 6.0;
  const auto sessions = split_recording(rec, config.replay.scenario.sessions);
  std::size_t checked = 0, later_changed = 0;
  for (const Session& session : sessions) {
    const auto original = roll_out_session(rec, session, config);
    if (!original || original->windows.size() < 30) continue;
    // "Now" is 2 s into the rollout: the agents' rows after it are rewritten (the ego's own
    // logged track is its mission route and speed reference, read by design, and kept).
    const std::int64_t now = original->start_frame + 20;
    const Recording changed = with_rewritten_future(rec, original->ego_id, now);
    const auto rebuilt = roll_out_session(changed, session, config);
    ASSERT_TRUE(rebuilt.has_value());
    ASSERT_EQ(rebuilt->ego_id, original->ego_id);
    for (std::size_t i = 0; i < original->windows.size() && i < rebuilt->windows.size(); ++i) {
      const LoopWindow& a = original->windows[i];
      const LoopWindow& b = rebuilt->windows[i];
      if (a.frame > now) {
        later_changed += a.selected != b.selected || a.m_hat != b.m_hat;
        continue;
      }
      EXPECT_EQ(a.frame, b.frame);
      EXPECT_EQ(a.eligible, b.eligible);
      EXPECT_EQ(a.native, b.native) << session.id << " window " << i;
      EXPECT_EQ(a.selected, b.selected) << session.id << " window " << i;
      EXPECT_EQ(a.m_hat, b.m_hat) << session.id << " window " << i;
    }
    // What the ego executed up to the frame after "now" (the decision at now, carried out).
    const std::size_t through = static_cast<std::size_t>(now - original->start_frame) + 2;
    EXPECT_TRUE(same_poses(std::span(original->native.poses).first(through),
                           std::span(rebuilt->native.poses).first(through)));
    EXPECT_TRUE(same_poses(std::span(original->proposed.poses).first(through),
                           std::span(rebuilt->proposed.poses).first(through)));
    if (++checked == 3) break;
  }
  EXPECT_EQ(checked, 3u);
  // The rewrite did reach the rollouts: decisions after "now" moved.
  EXPECT_GT(later_changed, 0u);
}

INSTANTIATE_TEST_SUITE_P(Traffic, ClosedLoopTraffic,
                         ::testing::Values(Traffic::kRecorded, Traffic::kSumo),
                         testing::traffic_name);

TEST(ClosedLoop, UnitScoreIsTheMaximumOverTheSessionsWindowsAndSplitsAreDisjoint) {
  testing::TempDir dir;
  const auto ids = testing::few_recordings(Traffic::kSumo, 2);
  const auto data = testing::link_recordings(dir, ids, Traffic::kSumo);
  ClosedLoopConfig config;
  config.rollout_seconds = 4.0;
  config.replay.repeated_splits = 20;
  config.replay.threads = 2;
  const ClosedLoopResult r = run_closed_loop(data, config);
  ASSERT_GE(r.split.calibration.size(), 3u);
  ASSERT_FALSE(r.split.test.empty());

  // Calibration and test sessions are disjoint and cover every session with an eligible window.
  std::set<std::string> cal(r.split.calibration.begin(), r.split.calibration.end());
  std::set<std::string> units;
  for (const std::string& t : r.split.test) EXPECT_EQ(cal.count(t), 0u) << t;
  for (const ResidualRow& row : r.rows) {
    units.insert(row.session);
    EXPECT_EQ(row.split, cal.count(row.session) ? "calibration" : "test");
  }
  EXPECT_EQ(units.size(), r.split.calibration.size() + r.split.test.size());

  // A row per eligible window and statistic, scored on the executed path.
  const std::string& nominal = r.statistics.front();
  std::map<std::string, double> unit_max;
  std::size_t eligible = 0;
  for (const LoopSession& s : r.sessions) {
    for (const LoopWindow& w : s.windows) {
      if (!w.eligible) continue;
      ++eligible;
      const double residual = w.m_hat.front() - w.realized_hc;
      auto [it, fresh] = unit_max.emplace(s.session, residual);
      if (!fresh) it->second = std::max(it->second, residual);
    }
  }
  EXPECT_EQ(r.rows.size(), eligible * r.statistics.size());
  std::vector<double> cal_scores;
  for (const auto& [session, score] : unit_max) {
    if (cal.count(session)) cal_scores.push_back(score);
  }
  // q̂ of the table is the conformal quantile of the calibration sessions' maxima.
  std::size_t nominal_rows = 0;
  for (const TableRow& t : r.certificate) {
    if (t.statistic != nominal) continue;
    ++nominal_rows;
    EXPECT_EQ(t.q_hat, conformal_quantile(cal_scores, t.eta)) << t.eta;
    EXPECT_EQ(t.n_calibration, cal_scores.size());
  }
  EXPECT_EQ(nominal_rows, config.replay.etas.size());  // one nominal row per η, each checked
  // A session's windows are dependent: its maximum exceeds its typical window residual.
  std::size_t above = 0;
  for (const auto& [session, score] : unit_max) {
    double sum = 0;
    std::size_t n = 0;
    for (const ResidualRow& row : r.rows) {
      if (row.session == session && row.statistic == nominal) sum += row.residual, ++n;
    }
    above += score > sum / static_cast<double>(n);
  }
  EXPECT_GT(above, 0u);
}

// The closed-loop report stated no per-row check, so a row below 1 − η went unflagged while
// the prose said every row met it. Coverage 381 of 425 against 0.90 is below it within its
// sampling error; 370 of 425 is below it beyond.
TEST(ClosedLoopReport, ChecksEveryRowOfTheCertificateOnThisSplit) {
  ClosedLoopResult r;
  for (const auto& [eta, covered] : {std::pair{0.10, 381u}, {0.10, 370u}, {0.05, 410u}}) {
    TableRow row;
    row.statistic = "nominal";
    row.eta = eta;
    row.metrics.coverage = wilson_interval(covered, 425);
    r.certificate.push_back(row);
  }
  const std::string md = closed_loop_report_markdown(r, ClosedLoopConfig{});
  EXPECT_NE(md.find("Checks on this split"), std::string::npos) << md;
  EXPECT_NE(md.find("- nominal, η = 0.10: exact coverage 0.896 < 1 − η but within its sampling "
                    "error (Wilson upper bound ≥ 1 − η).\n"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("- nominal, η = 0.10: exact coverage 0.871 BELOW 1 − η beyond its sampling "
                    "error.\n"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("- nominal, η = 0.05: exact coverage 0.965 ≥ 1 − η.\n"), std::string::npos)
      << md;
}

// A session's windows are dependent, so the rates over windows (native kept, certificate rate)
// resample sessions; Wilson's interval over the windows was several times too narrow.
TEST(ClosedLoop, RatesOverWindowsResampleSessions) {
  testing::TempDir dir;
  const auto data =
      testing::link_recordings(dir, testing::few_recordings(Traffic::kSumo, 2), Traffic::kSumo);
  ClosedLoopConfig config;
  config.rollout_seconds = 4.0;
  config.replay.repeated_splits = 0;
  config.replay.threads = 2;
  const ClosedLoopResult r = run_closed_loop(data, config);
  ASSERT_GT(r.windows, r.sessions.size());
  EXPECT_EQ(r.retained_interval.kind, IntervalKind::kSessionBootstrap);
  EXPECT_EQ(r.retained_interval.sessions, r.sessions.size());
  EXPECT_EQ(r.retained_interval.resamples, config.bootstrap_resamples);
  EXPECT_EQ(r.retained.trials, r.windows);
  EXPECT_LE(r.retained.lower, r.retained.value);
  EXPECT_GE(r.retained.upper, r.retained.value);
  // With no window certified (q̂ = +∞ on so few sessions) the interval is Wilson's over the
  // sessions; either way it counts sessions, not windows.
  for (const TableRow& t : r.certificate) {
    EXPECT_NE(t.cert_rate_interval.kind, IntervalKind::kWilson);
    EXPECT_EQ(t.cert_rate_interval.sessions, t.n_test);
  }
  // results.json names each rate's interval.
  const auto json = nlohmann::json::parse(closed_loop_results_json(r, config));
  EXPECT_EQ(json["diagnostic"]["retained"]["interval"], "session_bootstrap");
  EXPECT_EQ(json["certificate"][0]["cert_rate_detail"]["interval"],
            interval_name(r.certificate[0].cert_rate_interval.kind));
  EXPECT_EQ(json["certificate"][0]["coverage_detail"]["interval"], "wilson");
}

// Theorem (docs/math.md, "Closed-loop certificate") on synthetic sessions: exchangeable
// sessions of random length whose window residuals follow an AR(1) process (dependent windows).
// Calibrating on the session maximum covers a new session at every window with probability in
// [1 − η, 1 − η + 1/(n+1)]; treating windows as exchangeable units does not.
TEST(ClosedLoopCertificate, CoverageOnExchangeableSessionsWithDependentWindows) {
  constexpr std::size_t kTrials = 4000, kCalibration = 39;
  constexpr double kEta = 0.10;
  Rng rng(20261215);
  auto session = [&rng] {
    const std::size_t windows = 5 + rng.below(60);
    const double level = rng.normal();  // a session-wide offset (the session's traffic)
    std::vector<double> residuals;
    double e = rng.normal();
    for (std::size_t w = 0; w < windows; ++w) {
      e = 0.9 * e + std::sqrt(1 - 0.81) * rng.normal();
      residuals.push_back(level + e);
    }
    return residuals;
  };
  std::size_t covered = 0, covered_by_windows = 0;
  for (std::size_t t = 0; t < kTrials; ++t) {
    std::vector<UnitResidual> calibration;
    std::vector<double> all_windows;
    for (std::size_t u = 0; u < kCalibration; ++u) {
      for (double r : session()) {
        calibration.push_back({u, r});
        all_windows.push_back(r);
      }
    }
    const double q = conformal_quantile(unit_scores(calibration), kEta);
    const double q_windows = conformal_quantile(all_windows, kEta);
    const auto test = session();
    const double worst = *std::max_element(test.begin(), test.end());
    covered += worst <= q;
    covered_by_windows += worst <= q_windows;
  }
  const double coverage = static_cast<double>(covered) / kTrials;
  const double sd = std::sqrt(0.9 * 0.1 / kTrials);
  EXPECT_GE(coverage, 1 - kEta - 3 * sd);
  EXPECT_LE(coverage, 1 - kEta + 1.0 / (kCalibration + 1) + 3 * sd);
  // Per-window calibration ignores the dependence and the maximum: far below target.
  EXPECT_LT(static_cast<double>(covered_by_windows) / kTrials, 1 - kEta - 0.2);
}

TEST(MissionRoute, LocalizesNearItsPreviousStationOnARouteThatPassesNearItself) {
  // Out along y = 0 for 50 m, a U-turn, back along y = 4: the start and the return leg are 4 m
  // apart.
  std::vector<Pose> path;
  for (int i = 0; i <= 50; ++i) path.push_back({1.0 * i, 0.0, 0.0});
  for (int i = 1; i < 20; ++i) {
    const double a = -M_PI / 2 + M_PI * i / 20;
    path.push_back({50 + 2 * std::cos(a), 2 + 2 * std::sin(a), a + M_PI / 2});
  }
  for (int i = 50; i >= 0; --i) path.push_back({1.0 * i, 4.0, M_PI});
  const MissionRoute route(path);
  // A point between the legs, 1.5 m from the outbound one: near station 10 it is on the way out.
  const auto out = route.localize({10.0, 1.5}, 10.0, 5.0, 10.0);
  EXPECT_NEAR(out.station, 10.0, 1e-9);
  EXPECT_NEAR(out.lateral, 1.5, 1e-9);
  // The same point, coming back (previous station on the return leg): closer to y = 4 there.
  const double back = route.length() - 10.0;
  const auto in = route.localize({10.0, 1.5}, back, 5.0, 10.0);
  EXPECT_NEAR(in.station, back, 1e-6);
  EXPECT_NEAR(in.lateral, 2.5, 1e-6);  // 2.5 m to the left (−y) of the westbound leg
  // Beyond the end: on the continuation ray.
  const auto past = route.localize({-3.0, 4.0}, route.length(), 5.0, 10.0);
  EXPECT_NEAR(past.station, route.length() + 3.0, 1e-9);
  const auto ahead = route.ahead(5.0, 3.0);
  ASSERT_EQ(ahead.size(), 4u);  // the point at 5 m, then the route points at 6, 7, 8 m
  EXPECT_DOUBLE_EQ(ahead.front().x, 5.0);
  EXPECT_DOUBLE_EQ(ahead.back().x, 8.0);
}

// Two candidates and one agent right behind the ego: it is projected into the ego.
TEST(NativeSelector, AtFaultRuleIgnoresAnAgentRunningIntoTheEgoFromBehind) {
  const Box box{4.5, 1.8};
  const std::size_t K = 11;
  std::vector<Pose> poses;
  for (std::size_t c = 0; c < 2; ++c) {
    for (std::size_t k = 0; k < K; ++k) {
      poses.push_back({(c == 0 ? 0.9 : 1.0) * static_cast<double>(k), 0.0, 0.0});
    }
  }
  const EgoCandidates cands{2, K, poses, box};
  std::vector<Pose> follower;
  for (std::size_t k = 0; k < K; ++k)
    follower.push_back({-5.0 + 1.2 * static_cast<double>(k), 0, 0});
  const std::vector<Box> boxes{box};
  const AgentFutures nominal{1, 1, K, follower, boxes, {}};
  const NativeSelection plain = native_select(cands, nominal, 0.1);
  EXPECT_EQ(plain.scores[0], 0.0);  // the plain gate fails both
  EXPECT_EQ(plain.scores[1], 0.0);
  NativeConfig rule;
  rule.at_fault_only = true;
  const NativeSelection at_fault = native_select(cands, nominal, 0.1, rule);
  EXPECT_GT(at_fault.scores[0], 0.0);
  EXPECT_GT(at_fault.scores[1], 0.0);
  EXPECT_EQ(at_fault.index, 1u);  // more progress
  // An agent ahead that the ego runs into still fails the gate.
  std::vector<Pose> ahead;
  for (std::size_t k = 0; k < K; ++k) ahead.push_back({14.2, 0, 0});
  const AgentFutures stopped{1, 1, K, ahead, boxes, {}};
  const NativeSelection blocked = native_select(cands, stopped, 0.1, rule);
  EXPECT_EQ(blocked.scores[1], 0.0);
  EXPECT_GT(blocked.scores[0], 0.0);
}

TEST(NativeSelector, RouteProgressPrefersTheCentreLineOverAnEqualOffset) {
  const Box box{4.5, 1.8};
  const std::size_t K = 21;
  std::vector<Pose> poses;
  for (const double offset : {-0.3, 0.0, 0.3}) {
    for (std::size_t k = 0; k < K; ++k) {
      const double u = static_cast<double>(k) / (K - 1);
      poses.push_back({1.0 * static_cast<double>(k), offset * u * u * (3 - 2 * u), 0.0});
    }
  }
  const EgoCandidates cands{3, K, poses, box};
  const AgentFutures none{1, 0, K, {}, {}, {}};
  // Path length favours an offset (its path is longer); progress along the route does not.
  EXPECT_NE(native_select(cands, none, 0.1).index, 1u);
  NativeConfig rule;
  rule.progress_along_route = true;
  const ReferencePath route({{0, 0, 0}, {100, 0, 0}}, 0.0);
  EXPECT_EQ(native_select(cands, none, 0.1, rule, &route).index, 1u);
  EXPECT_THROW(native_select(cands, none, 0.1, rule), InvalidArgument);
}

TEST(ClosedLoopConfig, BadSettingsNameTheirField) {
  auto message = [](const ClosedLoopConfig& c) {
    try {
      validate(c);
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  ClosedLoopConfig c;
  c.replan_seconds = 0;
  EXPECT_NE(message(c).find("closed_loop.replan_seconds"), std::string::npos);
  c = {};
  c.rollout_seconds = std::nan("");
  EXPECT_NE(message(c).find("closed_loop.rollout_seconds"), std::string::npos);
  c = {};
  c.bootstrap_resamples = 10;
  EXPECT_NE(message(c).find("closed_loop.bootstrap_resamples"), std::string::npos);
  c = {};
  c.vehicle.max_steering = -1;
  EXPECT_NE(message(c).find("closed_loop.vehicle.max_steering"), std::string::npos);
  // Bounds that keep a typo from running for days or failing after the whole rollout.
  c = {};
  c.vehicle.substeps = 100'000'000;
  EXPECT_EQ(message(c), "closed_loop.vehicle.substeps: must be at most 1000");
  c = {};
  c.bootstrap_resamples = 100'000'000'000;
  EXPECT_EQ(message(c), "closed_loop.bootstrap_resamples: must be at most 100000");
  c = {};
  c.rollout_seconds = 1e18;  // rollout / replan overflowed a cast to int64
  EXPECT_EQ(message(c),
            "closed_loop.rollout_seconds: must be at most 10000 (the longest recording the loader "
            "reads)");
  for (const double bad : {INFINITY, NAN}) {
    c = {};
    c.rollout_seconds = bad;
    EXPECT_EQ(message(c), "closed_loop.rollout_seconds: must be finite");
    c = {};
    c.replan_seconds = bad;
    EXPECT_EQ(message(c), "closed_loop.replan_seconds: must be finite");
  }
  c = {};
  c.gate_statistic = {StatisticKind::kCvar, 2.0};
  EXPECT_NE(message(c).find("closed_loop.gate_statistic"), std::string::npos) << message(c);
  // A replanning period off the recordings' 0.1 s grid is named up front: it was named only by
  // the first rollout, after the data had loaded.
  for (const double off_grid : {0.15, 0.05, 0.04}) {
    c = {};
    c.replan_seconds = off_grid;
    EXPECT_EQ(message(c),
              "closed_loop.replan_seconds: must be a multiple of 0.1 s (the recordings' frame "
              "period)")
        << off_grid;
  }
  for (const double on_grid : {0.1, 0.2, 0.3, 1.5}) {
    c = {};
    c.replan_seconds = on_grid;
    EXPECT_EQ(message(c), "") << on_grid;
  }
  const Recording rec = parked_car_pulls_out();
  const auto sessions = split_recording(rec, c.replay.scenario.sessions);
  c.replan_seconds = 0.15;
  EXPECT_THROW(roll_out_session(rec, sessions[0], c), InvalidArgument);

  testing::TempDir dir;
  const auto file = dir.write(
      "c.json", R"({"closed_loop": {"rollout_seconds": 5, "tracking": "exact", "bogus": 1}})");
  try {
    load_closed_loop_config(file, {});
    ADD_FAILURE() << "an unknown key was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("config.closed_loop.bogus"), std::string::npos);
  }
  // Replay settings the closed loop does not read are refused, not silently fingerprinted.
  for (const auto& [json, field] : std::vector<std::pair<std::string, std::string>>{
           {R"({"scenario": {"maps": {"mode": "on"}}})", "config.scenario.maps"},
           {R"({"scenario": {"sessions": {"every_second": true}}})",
            "config.scenario.sessions.every_second"},
           {R"({"selector": {"gate": 1}})", "config.selector.gate"},
           {R"({"curve_etas": [0.1]})", "config.curve_etas"}}) {
    try {
      load_closed_loop_config(dir.write("x.json", json), {});
      ADD_FAILURE() << json << " was accepted";
    } catch (const InvalidArgument& e) {
      EXPECT_EQ(e.field(), field);
      EXPECT_NE(e.reason().find("has no effect in closed-loop"), std::string::npos) << e.what();
    }
  }
  const auto good = dir.write(
      "g.json", R"({"closed_loop": {"rollout_seconds": 5, "tracking": "exact"}, "etas": [0.2]})");
  const ClosedLoopConfig loaded = load_closed_loop_config(good, {});
  EXPECT_EQ(loaded.rollout_seconds, 5.0);
  EXPECT_EQ(loaded.tracking, TrackingModel::kExact);
  EXPECT_EQ(loaded.replay.etas, std::vector<double>{0.2});
  // The policy is in the fingerprint: another rollout length, another pipeline.
  EXPECT_NE(closed_loop_fingerprint(loaded, {StatisticKind::kNominal, 1.0}),
            closed_loop_fingerprint(ClosedLoopConfig{}, {StatisticKind::kNominal, 1.0}));
}

}  // namespace
}  // namespace clearcert::replay
