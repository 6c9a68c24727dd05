// `clearcert replay --sessions` through the real binary on synthetic short scenes: the option
// sets the mode, wins over --config, and a bad value is named (on the command line by CLI11,
// in the config file by its setting).
#include <gtest/gtest.h>

#include <string>

#include "cli_run.hpp"
#include "test_data.hpp"
#include "test_map.hpp"

namespace clearcert::replay {
namespace {

using testing::CliRun;
using testing::TempDir;

CliRun run(const std::string& args) { return testing::run_clearcert("replay " + args); }

std::string read(const std::filesystem::path& p) { return testing::read_text(p); }

// Four 8–15 s scenes: no 30 s session, one session each per recording.
struct Scenes {
  TempDir dir;
  std::filesystem::path data = dir.path() / "data";
  std::string common;
  Scenes() {
    const std::int64_t frames[] = {80, 100, 120, 150};
    for (std::size_t i = 0; i < 4; ++i) {
      dir.write("data/SCENES/clip_" + std::to_string(i) + ".csv",
                testing::moving_vehicles_csv(frames[i], 3, 7.0 + i));
    }
    common = "--data " + data.string() + " --threads 1 --splits 5 --quiet";
  }
  std::string out(const char* name) const { return " --out " + (dir.path() / name).string(); }
};

TEST(ReplayCli, SessionsPerRecordingRunsShortScenes) {
  Scenes s;
  const CliRun r = run(s.common + s.out("per") + " --sessions per-recording");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("2 calibration / 2 test sessions (4 windows from 4 recordings)"),
            std::string::npos)
      << r.output;
  EXPECT_NE(read(s.dir.path() / "per" / "results.json").find(R"("sessions_mode": "per-recording")"),
            std::string::npos);
  // The default is fixed-length sessions, of which these scenes have none.
  const CliRun fixed = run(s.common + s.out("fixed"));
  EXPECT_EQ(fixed.status, 2);
  EXPECT_NE(fixed.output.find("holds no eligible planning window"), std::string::npos)
      << fixed.output;
}

TEST(ReplayCli, SessionsOptionWinsOverTheConfigFile) {
  Scenes s;
  const auto config =
      s.dir.write("per.json", R"({"scenario": {"sessions": {"mode": "per-recording"}}})");
  const CliRun from_file = run(s.common + s.out("a") + " --config " + config.string());
  ASSERT_EQ(from_file.status, 0) << from_file.output;
  EXPECT_NE(read(s.dir.path() / "a" / "results.json").find(R"("sessions_mode": "per-recording")"),
            std::string::npos);
  const CliRun overridden =
      run(s.common + s.out("b") + " --config " + config.string() + " --sessions fixed");
  EXPECT_EQ(overridden.status, 2);
  EXPECT_NE(overridden.output.find("holds no eligible planning window"), std::string::npos)
      << overridden.output;
}

TEST(ReplayCli, BadSessionsValueIsNamed) {
  Scenes s;
  const CliRun cli = run(s.common + s.out("c") + " --sessions per_recording");
  EXPECT_NE(cli.status, 0);
  EXPECT_NE(cli.output.find("--sessions: per_recording not in {fixed,per-recording}"),
            std::string::npos)
      << cli.output;
  const auto config = s.dir.write("bad.json", R"({"scenario": {"sessions": {"mode": "short"}}})");
  const CliRun file = run(s.common + s.out("d") + " --config " + config.string());
  EXPECT_EQ(file.status, 2);
  EXPECT_NE(file.output.find("clearcert: invalid argument: config.scenario.sessions.mode: must be "
                             "\"fixed\" or \"per-recording\", got \"short\""),
            std::string::npos)
      << file.output;
}

// Maps beside the data: the map-aware planner by default, the map-less one with --no-maps, and
// --maps DIR without the site's map is an error naming the site.
TEST(ReplayCli, MapsFoundByDefaultNoMapsAndAMissingMap) {
  TempDir dir;
  for (int i = 0; i < 4; ++i) {
    dir.write("data/S/vehicle_tracks_00" + std::to_string(i) + ".csv",
              testing::lane_vehicles_csv(310, {1.75, -3.0}, 2.0 + i, {"car", "pedestrian"}));
  }
  dir.write("data/maps/S.osm", testing::TestMap().xml());
  const std::string data = "--data " + (dir.path() / "data").string() + " --splits 2 --quiet";
  const CliRun on = run(data + " --out " + (dir.path() / "on").string());
  ASSERT_EQ(on.status, 0) << on.output;
  EXPECT_NE(read(dir.path() / "on" / "results.json").find(R"("maps": "on")"), std::string::npos);
  const CliRun off = run(data + " --out " + (dir.path() / "off").string() + " --no-maps");
  ASSERT_EQ(off.status, 0) << off.output;
  EXPECT_NE(read(dir.path() / "off" / "results.json").find(R"("maps": "off")"),
            std::string::npos);
  const CliRun missing = run(data + " --out " + (dir.path() / "x").string() + " --maps " +
                             (dir.path() / "data" / "S").string());
  EXPECT_EQ(missing.status, 2);
  EXPECT_NE(missing.output.find("clearcert: invalid argument: maps: no map for site(s) S"),
            std::string::npos)
      << missing.output;
  // --maps was given: the hint says where the maps were looked for, not to give it.
  EXPECT_EQ(missing.output.find("give --maps"), std::string::npos) << missing.output;
  EXPECT_NE(missing.output.find("put <SITE>.osm or <SITE>.net.xml in " +
                                (dir.path() / "data" / "S").string()),
            std::string::npos)
      << missing.output;
  const CliRun both = run(data + " --out " + (dir.path() / "y").string() + " --no-maps --maps " +
                          (dir.path() / "data" / "maps").string());
  EXPECT_NE(both.status, 0);
  EXPECT_NE(both.output.find("excludes"), std::string::npos) << both.output;
}

}  // namespace
}  // namespace clearcert::replay
