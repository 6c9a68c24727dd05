// Real SUMO runs: the test world the other suites replay, determinism, reuse, removal of
// teleported vehicles, and a failed run that leaves nothing behind.
#include "clearcert/sumo/world.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "clearcert/error.hpp"
#include "clearcert/replay/tracks.hpp"
#include "clearcert/sumo/vehicle_types.hpp"
#include "temp_dir.hpp"

namespace clearcert::sumo {
namespace {

namespace fs = std::filesystem;

using testing::bytes;
using testing::TempDir;

// Every file under `root` (relative path -> bytes).
std::map<std::string, std::string> tree(const fs::path& root) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.is_regular_file()) out[e.path().lexically_relative(root).string()] = bytes(e.path());
  }
  return out;
}

// A recorded track is physical: consecutive frames, no jump a teleport would leave.
void expect_continuous(const replay::Recording& rec) {
  for (const auto& t : rec.tracks) {
    for (std::size_t i = 1; i < t.states.size(); ++i) {
      const auto& a = t.states[i - 1];
      const auto& b = t.states[i];
      ASSERT_EQ(b.frame, a.frame + 1) << rec.id() << " track " << t.id;
      ASSERT_LT(std::hypot(b.pose.x - a.pose.x, b.pose.y - a.pose.y), 5.0)
          << rec.id() << " track " << t.id << " frame " << b.frame;
    }
  }
}

WorldOptions small(const fs::path& out, std::vector<std::string> sites, double minutes = 1.0) {
  WorldOptions o;
  o.out = out;
  o.sites_root = CLEARCERT_SUMO_SITES;
  o.sites = std::move(sites);
  o.minutes = minutes;
  o.seed = 5;
  return o;
}

TEST(SumoWorld, TheTestWorldIsRecordingsTheReplayReads) {
  const fs::path world = CLEARCERT_SUMO_WORLD;
  ASSERT_TRUE(fs::exists(world / "world.json")) << "run with ctest (fixture sumo_world)";
  const auto manifest = nlohmann::json::parse(bytes(world / "world.json"));
  EXPECT_EQ(manifest["source"], "sumo");
  EXPECT_EQ(manifest["seed"], 7);
  ASSERT_EQ(manifest["sites"].size(), 3u);
  for (const auto& site : manifest["sites"]) {
    const std::string name = site["name"];
    SCOPED_TRACE(name);
    EXPECT_TRUE(fs::is_regular_file(world / "maps" / (name + ".net.xml")));
    const auto types = load_vehicle_types(fs::path(CLEARCERT_SUMO_SITES) / name / "vtypes.add.xml");
    EXPECT_EQ(site["recordings"], 2u);
    EXPECT_LE(site["removed_vehicles"].get<std::size_t>(), 3u);  // no gridlock
    std::size_t rows = 0, vehicles = 0;
    for (int r = 0; r < 2; ++r) {
      const auto rec = replay::load_recording(
          world / name / ("vehicle_tracks_00" + std::to_string(r) + ".csv.gz"));
      rows += rec.rows;
      vehicles += rec.tracks.size();
      EXPECT_EQ(rec.first_frame, 1);
      EXPECT_EQ(rec.last_frame, 2400);  // 4 minutes at 10 Hz
      expect_continuous(rec);
      for (const auto& t : rec.tracks) {
        const auto type = types.find(t.agent_type);
        ASSERT_NE(type, types.end()) << t.agent_type;
        EXPECT_DOUBLE_EQ(t.box.length, type->second.length);
        EXPECT_DOUBLE_EQ(t.box.width, type->second.width);
      }
      // Mixed traffic: more than one type of vehicle.
      std::set<std::string> kinds;
      for (const auto& t : rec.tracks) kinds.insert(t.agent_type);
      EXPECT_GE(kinds.size(), 2u);
    }
    EXPECT_EQ(site["rows"].get<std::size_t>(), rows);
    EXPECT_EQ(site["vehicles"].get<std::size_t>(), vehicles);
  }
}

TEST(SumoWorld, SameSeedSameBytesAtAnyThreadCountAnotherSeedOtherTraffic) {
  TempDir dir;
  WorldOptions a = small(dir.path / "a", {"SUMO_Roundabout", "SUMO_Highway_Merge"});
  a.threads = 1;
  WorldOptions b = a;
  b.out = dir.path / "b";
  b.threads = 2;
  const WorldSummary sa = generate_world(a);
  generate_world(b);
  EXPECT_FALSE(sa.reused);
  EXPECT_EQ(tree(a.out), tree(b.out));
  EXPECT_EQ(tree(a.out).size(), 5u);  // 2 recordings, 2 networks, world.json

  WorldOptions c = a;
  c.out = dir.path / "c";
  c.seed = 6;
  generate_world(c);
  const std::string file = "SUMO_Roundabout/vehicle_tracks_000.csv.gz";
  EXPECT_NE(bytes(a.out / file), bytes(c.out / file));
  EXPECT_EQ(bytes(a.out / "maps/SUMO_Roundabout.net.xml"),
            bytes(c.out / "maps/SUMO_Roundabout.net.xml"));

  // The same inputs again: reused as they are; --force makes them anew, byte for byte.
  EXPECT_TRUE(generate_world(a).reused);
  a.force = true;
  EXPECT_FALSE(generate_world(a).reused);
  EXPECT_EQ(tree(a.out), tree(b.out));
}

TEST(SumoWorld, TeleportedVehiclesAreRemovedAndCounted) {
  // A site whose drivers give up after 1 s of waiting: SUMO teleports many of them.
  TempDir dir;
  const fs::path sites = dir.path / "sites";
  fs::create_directories(sites);
  fs::copy(fs::path(CLEARCERT_SUMO_SITES) / "SUMO_Intersection_Signalised",
           sites / "SUMO_Intersection_Signalised", fs::copy_options::recursive);
  std::ofstream(sites / "SUMO_Intersection_Signalised" / "site.yaml", std::ios::app)
      << "sumo_args:\n  - --time-to-teleport=1\n";
  WorldOptions o = small(dir.path / "w", {});
  o.sites_root = sites;
  const WorldSummary s = generate_world(o);
  ASSERT_EQ(s.sites.size(), 1u);
  EXPECT_GT(s.sites[0].removed, 0u);
  const auto rec =
      replay::load_recording(o.out / "SUMO_Intersection_Signalised" / "vehicle_tracks_000.csv.gz");
  EXPECT_EQ(rec.tracks.size(), s.sites[0].vehicles);
  expect_continuous(rec);
}

TEST(SumoWorld, AFailedRunLeavesTheOutputAsItWas) {
  TempDir dir;
  const fs::path sites = dir.path / "sites";
  fs::create_directories(sites);
  fs::copy(fs::path(CLEARCERT_SUMO_SITES) / "SUMO_Roundabout", sites / "SUMO_Roundabout",
           fs::copy_options::recursive);
  WorldOptions o = small(dir.path / "w", {});
  o.sites_root = sites;
  generate_world(o);
  const auto before = tree(o.out);

  // Break the site: netconvert fails, and nothing of the new run may remain.
  fs::remove(sites / "SUMO_Roundabout" / "site.edg.xml");
  o.force = true;
  try {
    generate_world(o);
    FAIL();
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("netconvert failed"), std::string::npos) << what;
    // The log it names outlives the staging directory it was written in.
    const auto at = what.find("), ") + 3;
    const fs::path log = what.substr(at, what.find(":\n", at) - at);
    EXPECT_TRUE(fs::is_regular_file(log)) << what;
    EXPECT_FALSE(bytes(log).empty());
    fs::remove(log);
  }
  EXPECT_EQ(tree(o.out), before);
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir.path)) ++entries;
  EXPECT_EQ(entries, 2u);  // sites/ and w/: no staging directory left

  o.out = dir.path / "fresh";
  EXPECT_THROW(generate_world(o), std::runtime_error);
  EXPECT_FALSE(fs::exists(o.out));
}

// "w/" made the world's name empty: SUMO ran, then the rename failed ("Directory not empty").
// A world damaged after it was made (a recording deleted or cut short) was still reused.
TEST(SumoWorld, OneWorldHoweverItsDirectoryIsSpelledAndADamagedOneIsMadeAgain) {
  TempDir dir;
  WorldOptions o = small(dir.path.string() + "/w/", {"SUMO_Roundabout"});
  EXPECT_FALSE(generate_world(o).reused);
  const fs::path recording = dir.path / "w" / "SUMO_Roundabout" / "vehicle_tracks_000.csv.gz";
  ASSERT_TRUE(fs::is_regular_file(recording));
  const std::string made = bytes(recording);
  o.out = dir.path / "w" / "SUMO_Roundabout" / "..";
  EXPECT_TRUE(generate_world(o).reused);
  const auto cwd = fs::current_path();
  fs::current_path(dir.path / "w");
  o.out = ".";
  const bool reused_here = generate_world(o).reused;
  fs::current_path(cwd);
  EXPECT_TRUE(reused_here);

  fs::resize_file(recording, made.size() / 2);
  EXPECT_FALSE(generate_world(o = small(dir.path / "w", {"SUMO_Roundabout"})).reused);
  EXPECT_EQ(bytes(recording), made);
  fs::remove(recording);
  EXPECT_FALSE(generate_world(o).reused);
  EXPECT_EQ(bytes(recording), made);
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir.path)) ++entries;
  EXPECT_EQ(entries, 1u);  // w/ alone: no staging directory, no old world left
}

// A SUMO_HOME of the user's without SUMO's tools was blamed on a missing Debian package.
TEST(SumoWorld, AWrongSumoHomeIsNamed) {
  TempDir dir;
  const char* before = std::getenv("SUMO_HOME");
  const std::string saved = before ? before : "";
  setenv("SUMO_HOME", (dir.path / "no-sumo").c_str(), 1);
  std::string what;
  try {
    generate_world(small(dir.path / "w", {"SUMO_Roundabout"}));
  } catch (const std::runtime_error& e) {
    what = e.what();
  }
  if (before) {
    setenv("SUMO_HOME", saved.c_str(), 1);
  } else {
    unsetenv("SUMO_HOME");
  }
  EXPECT_NE(what.find("not found under SUMO_HOME=" + (dir.path / "no-sumo").string()),
            std::string::npos)
      << what;
  EXPECT_EQ(what.find("install the Debian package"), std::string::npos) << what;
}

TEST(SumoWorld, AKilledRunsStagingIsRemovedByTheNextRun) {
  TempDir dir;
  // A process that has exited: its pid names no process any more.
  const pid_t dead = fork();
  if (dead == 0) _exit(0);
  ASSERT_GT(dead, 0);
  waitpid(dead, nullptr, 0);
  const fs::path abandoned = dir.path / (".w.tmp-" + std::to_string(dead));
  const fs::path running = dir.path / ".w.tmp-1";  // pid 1 is alive: another run's, kept
  for (const auto& p : {abandoned, running}) {
    fs::create_directories(p / "SUMO_Roundabout");
    std::ofstream(p / "world.json") << "{}";
  }
  WorldOptions o = small(dir.path / "w", {"SUMO_Roundabout"});
  generate_world(o);
  EXPECT_FALSE(fs::exists(abandoned));
  EXPECT_TRUE(fs::exists(running));
  EXPECT_TRUE(fs::exists(o.out / "world.json"));
}

TEST(SumoWorld, BadOptionsNameTheOption) {
  TempDir dir;
  auto field_of = [](const WorldOptions& o) {
    try {
      generate_world(o);
    } catch (const InvalidArgument& e) {
      return e.field();
    }
    return std::string("no error");
  };
  EXPECT_EQ(field_of(small(dir.path / "w", {"SUMO_Nowhere"})), "sites");
  WorldOptions zero = small(dir.path / "w", {});
  zero.minutes = 0;
  EXPECT_EQ(field_of(zero), "minutes");
  zero.minutes = std::nan("");
  EXPECT_EQ(field_of(zero), "minutes");
  WorldOptions long_recordings = small(dir.path / "w", {});
  long_recordings.recording_minutes = 180;  // beyond the loader's frame ids
  EXPECT_EQ(field_of(long_recordings), "recording_minutes");
  // An existing directory that is not a world is never replaced.
  std::ofstream(dir.path / "notes.txt") << "mine";
  EXPECT_EQ(field_of(small(dir.path, {"SUMO_Roundabout"})), "out");
  EXPECT_EQ(bytes(dir.path / "notes.txt"), "mine");
}

}  // namespace
}  // namespace clearcert::sumo
