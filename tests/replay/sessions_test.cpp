// Per-recording sessions on short synthetic recordings (the test writes its own track files):
// which sessions and slots exist in each mode, the study end to end, the fingerprint and the
// config file.
#include "clearcert/replay/sessions.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "clearcert/error.hpp"
#include "clearcert/fingerprint.hpp"
#include "clearcert/replay/config.hpp"
#include "clearcert/replay/report.hpp"
#include "clearcert/replay/scenario.hpp"
#include "clearcert/replay/study.hpp"
#include "test_data.hpp"

namespace clearcert::replay {
namespace {

using testing::moving_vehicles_csv;
using testing::TempDir;

SessionConfig per_recording() {
  SessionConfig c;
  c.mode = SessionMode::kPerRecording;
  return c;
}

// A 12 s scene (frames 1…120) of four cars driving side by side.
struct TwelveSeconds {
  TempDir dir;
  std::filesystem::path file = dir.write("SCENE_A/clip_001.csv", moving_vehicles_csv(120, 4, 8.0));
  Recording rec = load_recording(file);
};

TEST(Sessions, ShortRecordingHasNoFixedLengthSession) {
  TwelveSeconds t;
  ASSERT_EQ(t.rec.first_frame, 1);
  ASSERT_EQ(t.rec.last_frame, 120);
  EXPECT_TRUE(split_recording(t.rec, SessionConfig{}).empty());
  ReplayConfig c;
  c.threads = 1;
  try {
    run_study(t.dir.path(), c);
    FAIL() << "a 12 s recording has no 30 s session";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "data");
    EXPECT_NE(e.reason().find("holds no eligible planning window"), std::string::npos);
  }
}

TEST(Sessions, PerRecordingIsOneSessionWithSlotsOnTheSecondGrid) {
  TwelveSeconds t;
  const auto sessions = split_recording(t.rec, per_recording());
  ASSERT_EQ(sessions.size(), 1u);
  const Session& s = sessions[0];
  EXPECT_EQ(s.id, "SCENE_A/clip_001.csv#0");
  EXPECT_EQ(s.site, "SCENE_A");
  EXPECT_EQ(s.index, 0u);
  EXPECT_EQ(s.first_frame, 1);
  EXPECT_EQ(s.last_frame, 120);
  // first_frame + 1 s of history, every 1 s, while the 4 s horizon ends by frame 120.
  const std::vector<std::int64_t> slots{11, 21, 31, 41, 51, 61, 71};
  EXPECT_EQ(slot_frames(s, t.rec, per_recording()), slots);
  // With a window every second each of them is an eligible window of the session.
  ScenarioConfig sc;
  sc.sessions = per_recording();
  sc.sessions.every_second = true;
  const auto windows = build_session_windows(t.rec, s, sc);
  ASSERT_EQ(windows.size(), slots.size());
  for (std::size_t w = 0; w < windows.size(); ++w) {
    EXPECT_EQ(windows[w].query.session, "SCENE_A/clip_001.csv#0");
    EXPECT_EQ(windows[w].query.window, w);
    EXPECT_EQ(windows[w].query.plan_frame, slots[w]);
  }
  // By default the session's single window is its first slot.
  sc.sessions.every_second = false;
  const auto first = build_session_windows(t.rec, s, sc);
  ASSERT_EQ(first.size(), 1u);
  EXPECT_EQ(first[0].query.plan_frame, 11);
}

TEST(Sessions, PerRecordingTooShortForASlotIsASessionWithoutSlots) {
  TempDir dir;
  // 50 frames: the only candidate slot, frame 11, needs its horizon to end at frame 51.
  const Recording five = load_recording(dir.write("S/five.csv", moving_vehicles_csv(50, 3, 8.0)));
  const auto sessions = split_recording(five, per_recording());
  ASSERT_EQ(sessions.size(), 1u);
  EXPECT_EQ(sessions[0].last_frame, 50);
  EXPECT_TRUE(slot_frames(sessions[0], five, per_recording()).empty());
  const Recording just = load_recording(dir.write("S/just.csv", moving_vehicles_csv(51, 3, 8.0)));
  EXPECT_EQ(slot_frames(split_recording(just, per_recording())[0], just, per_recording()),
            std::vector<std::int64_t>{11});
  // The length check of fixed-length sessions does not apply: a per-recording session has none.
  ReplayConfig c;
  c.scenario.sessions = per_recording();
  c.scenario.sessions.session_seconds = 3;
  EXPECT_NO_THROW(validate(c));
  c.scenario.sessions.mode = SessionMode::kFixedLength;
  try {
    validate(c);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "scenario.sessions.session_seconds");
  }
}

// Six scenes of 5–20 s at two sites; the 5.0 s one has no slot.
struct ShortScenes {
  TempDir dir;
  ShortScenes() {
    const std::int64_t frames[] = {50, 51, 80, 120, 150, 200};
    for (std::size_t i = 0; i < 6; ++i) {
      dir.write((i % 2 ? "HIGHWAY/clip_" : "URBAN/clip_") + std::to_string(i) + ".csv",
                moving_vehicles_csv(frames[i], 3 + i % 3, 6.0 + i));
    }
  }
};

ReplayConfig short_config() {
  ReplayConfig c;
  c.scenario.sessions = per_recording();
  c.repeated_splits = 20;
  c.etas = {0.5};  // two calibration sessions: a finite rank
  c.curve_etas = {0.5};
  c.threads = 1;
  return c;
}

TEST(Sessions, StudyRunsOnShortRecordingsPerRecording) {
  ShortScenes scenes;
  const ReplayConfig c = short_config();
  const StudyResult r = run_study(scenes.dir.path(), c);
  EXPECT_EQ(r.recordings, 6u);
  EXPECT_EQ(r.sessions_total, 6u);
  EXPECT_EQ(r.sessions_eligible, 5u);
  EXPECT_EQ(r.windows, 5u);
  EXPECT_EQ(r.split.calibration.size(), 2u);
  EXPECT_EQ(r.split.test.size(), 3u);
  for (const auto& row : r.rows) {
    EXPECT_EQ(row.session.substr(row.session.size() - 2), "#0");
    EXPECT_NE(row.session, "URBAN/clip_0.csv#0");  // the 5.0 s scene
    EXPECT_EQ(row.fingerprint, pipeline_fingerprint(c, parse_statistic(row.statistic)));
  }
  const std::string json = results_json(r, c);
  EXPECT_NE(json.find(R"("windows_every_second": false,
    "sessions_mode": "per-recording",)"),
            std::string::npos)
      << json.substr(0, 800);
  EXPECT_NE(report_markdown(r, c).find("Recordings: 6; sessions (one per recording): 6; "),
            std::string::npos);

  // A window every second: every slot of every scene (1 + 3 + 7 + 10 + 15), unit score = max.
  ReplayConfig every = c;
  every.scenario.sessions.every_second = true;
  const StudyResult e = run_study(scenes.dir.path(), every);
  EXPECT_EQ(e.sessions_eligible, 5u);
  EXPECT_EQ(e.windows, 36u);
  ASSERT_EQ(e.table.size(), 3u);
  for (const TableRow& t : e.table) {
    double max = -1e300;
    for (const auto& row : e.rows) {
      if (row.statistic == t.statistic && row.split == "calibration") {
        max = std::max(max, row.residual);
      }
    }
    // η = 0.5 with two calibration units: k = ⌈3 · 0.5⌉ = 2, the larger unit score.
    EXPECT_EQ(t.q_hat, max) << t.statistic;
  }
}

TEST(Sessions, FingerprintNamesTheModeOnlyOutsideTheDefault) {
  const ReplayConfig fixed;
  // The default pipelines' fingerprints since the planner identity went on the wire
  // (clearcert::v2; docs/math.md, "Fingerprints"); a per-recording mode must not change them,
  // and they must never change without a migration.
  const std::pair<const char*, const char*> before[] = {{"nominal", "41e74a11aa43537e"},
                                                        {"cvar0.30", "f2fa19dcaf2ee7a6"},
                                                        {"cvar0.10", "77112e204c569a5c"}};
  EXPECT_EQ(planner_fingerprint(planner_config(fixed)), "3287e6ab1195944c");
  EXPECT_EQ(planner_config(fixed).eligibility,
            "logged_vehicle_ego/v1:radius=20;min_ego_speed=1;session=30;slot=1;windows=first_slot");
  ReplayConfig per = fixed;
  per.scenario.sessions.mode = SessionMode::kPerRecording;
  EXPECT_EQ(planner_config(per).eligibility,
            "logged_vehicle_ego/v1:radius=20;min_ego_speed=1;slot=1;windows=first_slot;"
            "sessions=per_recording");
  for (const auto& [name, fp] : before) {
    const Statistic st = parse_statistic(name);
    EXPECT_EQ(pipeline_fingerprint(fixed, st), fp) << name;
    EXPECT_NE(pipeline_fingerprint(per, st), fp) << name;
  }
  // session_seconds is ignored per recording, so it does not split the fingerprint there.
  ReplayConfig per_long = per;
  per_long.scenario.sessions.session_seconds = 60;
  const Statistic nominal = parse_statistic("nominal");
  EXPECT_EQ(pipeline_fingerprint(per_long, nominal), pipeline_fingerprint(per, nominal));
  // Per recording, a window every second is still its own pipeline.
  ReplayConfig per_every = per;
  per_every.scenario.sessions.every_second = true;
  EXPECT_NE(pipeline_fingerprint(per_every, nominal), pipeline_fingerprint(per, nominal));
}

TEST(Sessions, ConfigFileSetsTheModeAndNamesABadValue) {
  TempDir dir;
  const ReplayConfig defaults;
  EXPECT_EQ(defaults.scenario.sessions.mode, SessionMode::kFixedLength);
  const auto per =
      dir.write("per.json", R"({"scenario": {"sessions": {"mode": "per-recording"}}})");
  EXPECT_EQ(load_config(per, defaults).scenario.sessions.mode, SessionMode::kPerRecording);
  ReplayConfig base = defaults;
  base.scenario.sessions.mode = SessionMode::kPerRecording;
  const auto fixed = dir.write("fixed.json", R"({"scenario": {"sessions": {"mode": "fixed"}}})");
  EXPECT_EQ(load_config(fixed, base).scenario.sessions.mode, SessionMode::kFixedLength);
  // Absent, the mode stays what the base says.
  const auto other =
      dir.write("other.json", R"({"scenario": {"sessions": {"every_second": true}}})");
  EXPECT_EQ(load_config(other, base).scenario.sessions.mode, SessionMode::kPerRecording);
  for (const char* bad : {R"("per_recording")", R"("")", "1", "true"}) {
    const auto file =
        dir.write("bad.json", std::string(R"({"scenario": {"sessions": {"mode": )") + bad + "}}}");
    try {
      load_config(file, defaults);
      FAIL() << bad;
    } catch (const InvalidArgument& e) {
      EXPECT_EQ(e.field(), "config.scenario.sessions.mode") << bad;
    }
  }
  // Names: the spelling shared by the command line and the config file.
  EXPECT_EQ(session_mode_name(SessionMode::kFixedLength), "fixed");
  EXPECT_EQ(session_mode_name(SessionMode::kPerRecording), "per-recording");
  EXPECT_EQ(parse_session_mode("per-recording"), SessionMode::kPerRecording);
  EXPECT_EQ(parse_session_mode("fixed"), SessionMode::kFixedLength);
  EXPECT_FALSE(parse_session_mode("per_recording").has_value());
}

}  // namespace
}  // namespace clearcert::replay
