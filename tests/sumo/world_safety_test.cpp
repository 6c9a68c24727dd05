// What `clearcert simulate` must not do to a user's files, and what its worlds must not do to
// a replay: --out checked before any SUMO run, a world holding a user's files never replaced
// unasked, a world damaged in place not reused, two recordings with one session id refused,
// SUMO's unreadable output named, a world.json's bad field named, a world too short for a
// session said, and the main job's data-source.sh seeing a site of a world as simulated.
// Real SUMO runs, real files, and the real `clearcert` binary where the exit status matters.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "clearcert/error.hpp"
#include "clearcert/replay/data_source.hpp"
#include "clearcert/replay/tracks.hpp"
#include "clearcert/sumo/world.hpp"
#include "temp_dir.hpp"

namespace clearcert::sumo {
namespace {

namespace fs = std::filesystem;

using testing::bytes;
using testing::TempDir;

void write(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << text;
}

WorldOptions small(const fs::path& out, double minutes = 1.0) {
  WorldOptions o;
  o.out = out;
  o.sites_root = CLEARCERT_SUMO_SITES;
  o.sites = {"SUMO_Roundabout"};
  o.minutes = minutes;
  o.seed = 5;
  return o;
}

struct Outcome {
  int status = -1;
  std::string output;  // stdout and stderr
};

Outcome run(const std::string& command, const fs::path& scratch) {
  const auto log = scratch / "command.log";
  const int rc = std::system((command + " >'" + log.string() + "' 2>&1").c_str());
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, bytes(log)};
}

// $CLEARCERT_TEST_CLI and $CLEARCERT_TEST_SOURCE_DIR run these tests against another build's
// binary and checkout (to show that they fail without the fixes); the defaults are this tree's.
std::string cli() {
  const char* other = std::getenv("CLEARCERT_TEST_CLI");
  return other ? other : CLEARCERT_CLI;
}

std::string source_dir() {
  const char* other = std::getenv("CLEARCERT_TEST_SOURCE_DIR");
  return other ? other : CLEARCERT_SOURCE_DIR;
}

// --out was checked only when the world was renamed into place: after every SUMO run, with the
// C++ library's "filesystem error" text, exit 1, --out not named.
TEST(SumoWorldOut, AnUnusableOutIsRefusedBeforeAnySumoRunNamingOut) {
  TempDir dir;
  write(dir.path / "afile", "hi\n");
  try {
    generate_world(small(dir.path / "afile" / "w"));
    FAIL() << "an --out under a file was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "out");
    EXPECT_NE(e.reason().find("is not a directory"), std::string::npos) << e.reason();
  }
  const Outcome r = run(cli() + " simulate --quiet --minutes 1 --sites SUMO_Roundabout --out '" +
                            (dir.path / "afile" / "w").string() + "'",
                        dir.path);
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("invalid argument: --out: "), std::string::npos) << r.output;
}

// An existing world that cannot be moved aside (immutable here; a mount point or a read-only
// file system alike) was found out after the whole simulation.
TEST(SumoWorldOut, AWorldThatCannotBeReplacedIsRefusedUpFront) {
  TempDir dir;
  const fs::path world = dir.path / "imm";
  write(world / "world.json", "{}\n");
  if (std::system(("chattr +i '" + world.string() + "' 2>/dev/null").c_str()) != 0) {
    GTEST_SKIP() << "chattr +i is not available here (needs root and a file system with it)";
  }
  struct Unlock {
    fs::path p;
    ~Unlock() { (void)std::system(("chattr -i '" + p.string() + "'").c_str()); }
  } unlock{world};
  const Outcome r =
      run(cli() + " simulate --minutes 1 --sites SUMO_Roundabout --out '" + world.string() + "'",
          dir.path);
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("invalid argument: --out: cannot replace " + world.string()),
            std::string::npos)
      << r.output;
  EXPECT_EQ(r.output.find("simulate: done"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("1/2"), std::string::npos) << "a SUMO step ran: " << r.output;
  EXPECT_EQ(bytes(world / "world.json"), "{}\n");
}

// Regenerating a world (another --seed) deleted every other file in its directory.
TEST(SumoWorldOut, AUsersFilesInAWorldAreNeverDeletedUnasked) {
  TempDir dir;
  const fs::path world = dir.path / "w";
  WorldOptions o = small(world);
  ASSERT_FALSE(generate_world(o).reused);
  write(world / "notes.txt", "my notes\n");
  write(world / "analysis" / "a.csv", "1\n");
  const std::string manifest = bytes(world / "world.json");

  EXPECT_TRUE(generate_world(o).reused);  // nothing replaced: nothing to refuse
  o.seed = 6;
  try {
    generate_world(o);
    FAIL() << "a world holding the user's files was replaced";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "out");
    EXPECT_NE(e.reason().find("holds analysis/ and 1 other entry, not part of the world"),
              std::string::npos)
        << e.reason();
    EXPECT_NE(e.reason().find("--force"), std::string::npos) << e.reason();
  }
  EXPECT_EQ(bytes(world / "notes.txt"), "my notes\n");
  EXPECT_EQ(bytes(world / "analysis" / "a.csv"), "1\n");
  EXPECT_EQ(bytes(world / "world.json"), manifest);

  const Outcome r =
      run(cli() + " simulate --quiet --seed 6 --minutes 1 --sites SUMO_Roundabout " +
              "--sites-dir '" + CLEARCERT_SUMO_SITES + "' --out '" + world.string() + "'",
          dir.path);
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("invalid argument: --out: " + world.string() + " holds analysis/"),
            std::string::npos)
      << r.output;

  o.force = true;  // told to: the directory is replaced with everything in it
  EXPECT_FALSE(generate_world(o).reused);
  EXPECT_FALSE(fs::exists(world / "notes.txt"));
  EXPECT_FALSE(fs::exists(world / "analysis"));
  EXPECT_EQ(nlohmann::json::parse(bytes(world / "world.json"))["seed"], 6);
}

// Reuse compared sizes only: a recording with a byte changed in place was reused forever, and
// every replay of the world failed on it.
TEST(SumoWorldOut, AWorldDamagedInPlaceIsMadeAgain) {
  TempDir dir;
  const fs::path world = dir.path / "w";
  WorldOptions o = small(world);
  ASSERT_FALSE(generate_world(o).reused);
  const fs::path recording = world / "SUMO_Roundabout" / "vehicle_tracks_000.csv.gz";
  const std::string made = bytes(recording);
  ASSERT_GT(made.size(), 1000u);
  std::string damaged = made;
  damaged[made.size() / 2] = static_cast<char>(~damaged[made.size() / 2]);
  write(recording, damaged);
  ASSERT_EQ(fs::file_size(recording), made.size());
  EXPECT_FALSE(generate_world(o).reused);
  EXPECT_EQ(bytes(recording), made);
  EXPECT_TRUE(generate_world(o).reused);
}

// A recording damaged after simulate made it: the replay's loader error now says how to make
// the world again (it named the file only, and the world was reused as it was).
TEST(SumoWorldOut, TheReplaySaysHowToRemakeADamagedWorld) {
  TempDir dir;
  const fs::path world = dir.path / "w";
  ASSERT_FALSE(generate_world(small(world)).reused);
  const fs::path recording = world / "SUMO_Roundabout" / "vehicle_tracks_000.csv.gz";
  std::string damaged = bytes(recording);
  for (std::size_t i = 100; i < 200 && i < damaged.size(); ++i) damaged[i] = '\xff';
  write(recording, damaged);
  const Outcome r = run(cli() + " replay --quiet --no-maps --data '" + world.string() +
                            "' --out '" + (dir.path / "r").string() + "'",
                        dir.path);
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_NE(r.output.find(recording.string()), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("this is a world of `clearcert simulate`: run `clearcert simulate "
                          "--out WORLD` again"),
            std::string::npos)
      << r.output;
}

// Session ids are SITE/FILE#k: a world inside a world (or two copies of a site) gave two
// recordings one id, and the replay merged their sessions into one exchangeability unit.
TEST(SumoWorldOut, TwoRecordingsWithOneSessionIdAreRefusedNamingBoth) {
  TempDir dir;
  const fs::path outer = dir.path / "nest";
  ASSERT_FALSE(generate_world(small(outer)).reused);
  ASSERT_FALSE(generate_world(small(outer / "inner")).reused);
  const auto a = outer / "SUMO_Roundabout" / "vehicle_tracks_000.csv.gz";
  const auto b = outer / "inner" / "SUMO_Roundabout" / "vehicle_tracks_000.csv.gz";
  try {
    replay::find_track_files(outer);
    FAIL() << "two recordings named SUMO_Roundabout/vehicle_tracks_000.csv.gz were accepted";
  } catch (const replay::TrackFileError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("two track files named SUMO_Roundabout/vehicle_tracks_000.csv.gz"),
              std::string::npos)
        << what;
    EXPECT_NE(what.find(a.string()), std::string::npos) << what;
    EXPECT_NE(what.find(b.string()), std::string::npos) << what;
  }
  EXPECT_EQ(replay::find_track_files(outer / "inner").size(), 1u);  // one world alone is fine

  const Outcome r = run(cli() + " replay --no-maps --data '" + outer.string() + "' --out '" +
                            (dir.path / "r").string() + "'",
                        dir.path);
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("invalid argument: --data: "), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir.path / "r"));
}

// A sumo that exits 0 without FCD gave "fcd line 1: no element found": no site, recording or
// log named.
TEST(SumoWorldOut, SumoWithoutFcdOutputIsNamedBySiteRecordingAndLog) {
  TempDir dir;
  const fs::path bin = dir.path / "bin";
  fs::create_directories(bin);
  write(bin / "sumo",
        "#!/bin/sh\n"
        "case \"$1\" in --version) echo 'Eclipse SUMO sumo Version 1.15.0'; exit 0;; esac\n"
        "echo 'stub sumo: no FCD written'\nexit 0\n");
  fs::permissions(bin / "sumo", fs::perms::owner_all);
  const std::string saved = std::getenv("PATH");
  setenv("PATH", (bin.string() + ":" + saved).c_str(), 1);  // the stub first, the rest as it was
  std::string what;
  try {
    generate_world(small(dir.path / "w", 0.5));
  } catch (const std::runtime_error& e) {
    what = e.what();
  }
  setenv("PATH", saved.c_str(), 1);
  EXPECT_NE(what.find("site SUMO_Roundabout, recording vehicle_tracks_000: sumo's FCD output "
                      "is unreadable (fcd line 1: no element found)"),
            std::string::npos)
      << what;
  EXPECT_NE(what.find("clearcert-simulate-"), std::string::npos) << what;  // the kept log
  EXPECT_NE(what.find("stub sumo: no FCD written"), std::string::npos) << what;
  EXPECT_FALSE(fs::exists(dir.path / "w"));
}

// A damaged world.json gave nlohmann's text ("type must be string, but is number") with the
// path twice and no field.
TEST(SumoWorldOut, ABadWorldJsonIsNamedByItsField) {
  TempDir dir;
  write(dir.path / "d" / "world.json", R"({"source": "sumo", "seed": "one"})");
  try {
    replay::describe_data(dir.path / "d");
    FAIL() << "a string seed was accepted";
  } catch (const replay::TrackFileError& e) {
    EXPECT_EQ(e.field(), "seed");
    EXPECT_EQ(std::string(e.what()), (dir.path / "d" / "world.json").string() +
                                         ": seed: must be a non-negative integer, is string");
  }
  write(dir.path / "d" / "world.json", R"({"source": 3})");
  try {
    replay::describe_data(dir.path / "d");
    FAIL() << "a number source was accepted";
  } catch (const replay::TrackFileError& e) {
    EXPECT_EQ(e.field(), "source");
  }
  write(dir.path / "d" / "world.json", "{\"source\": \"sumo\",\n  \"seed\": }");
  try {
    replay::describe_data(dir.path / "d");
    FAIL() << "broken JSON was accepted";
  } catch (const replay::TrackFileError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("not valid JSON: parse error at line 2"), std::string::npos) << what;
    EXPECT_EQ(what.find("json.exception"), std::string::npos) << what;
  }
}

// `--minutes 0.1` made a world with no complete 30 s session, without a word.
TEST(SumoWorldOut, AWorldTooShortForASessionIsSaid) {
  TempDir dir;
  const Outcome r = run(cli() + " simulate --quiet --minutes 0.1 --sites SUMO_Roundabout --out '" +
                            (dir.path / "w").string() + "'",
                        dir.path);
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("warning: --minutes 0.1 records 6 s per site, less than one 30 s "
                          "session"),
            std::string::npos)
      << r.output;
}

// deploy/local/data-source.sh looked for world.json in CLEARCERT_DATA only: a site of a world
// was "recorded traffic" in the main job's first line, where the replay says simulated.
TEST(SumoWorldOut, TheMainJobSeesASiteOfAWorldAsSimulated) {
  TempDir dir;
  const fs::path world = dir.path / "w";
  ASSERT_FALSE(generate_world(small(world)).reused);
  fs::create_directories(dir.path / "rec" / "SITE");
  auto kind = [&](const fs::path& data) {
    const Outcome r = run("cd '" + source_dir() + "' && CLEARCERT_DATA='" + data.string() +
                              "' bash -c 'build=build/release; source deploy/local/data-source.sh; "
                              "echo \"$data_kind $data_world\"'",
                          dir.path);
    EXPECT_EQ(r.status, 0) << r.output;
    return r.output;
  };
  EXPECT_EQ(kind(world), "sumo " + (world / "world.json").string() + "\n");
  EXPECT_EQ(kind(world / "SUMO_Roundabout"), "sumo " + (world / "world.json").string() + "\n");
  EXPECT_EQ(kind(dir.path / "rec" / "SITE"), "recorded \n");
}

}  // namespace
}  // namespace clearcert::sumo
