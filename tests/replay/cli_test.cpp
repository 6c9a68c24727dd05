// The real `clearcert` binary's handling of what the user types: usage errors, options out of
// range, data and output directories, and the outputs of `replay` and `closed-loop` as a set
// (docs/error-model.md: invalid input exits 2, naming the option and the reason, before any
// work). The traffic is synthetic, written by the test.
#include <gtest/gtest.h>

#include <filesystem>
#include <regex>
#include <string>
#include <utility>

#include "cli_run.hpp"
#include "test_data.hpp"

namespace clearcert::replay {
namespace {

using testing::CliRun;
using testing::read_text;
using testing::run_clearcert;
using testing::TempDir;

bool has(const CliRun& r, const std::string& text) {
  return r.output.find(text) != std::string::npos;
}

// Four recordings of 31 s, three cars side by side: one complete session each.
struct Traffic {
  TempDir dir;
  std::filesystem::path data = dir.path() / "data";
  Traffic() {
    for (int i = 0; i < 4; ++i) {
      dir.write("data/S/vehicle_tracks_00" + std::to_string(i) + ".csv",
                testing::moving_vehicles_csv(310, 3, 6.0 + i));
    }
  }
  std::string closed_loop(const std::string& out, const std::string& more = "") const {
    return "closed-loop --data " + data.string() + " --out " + (dir.path() / out).string() +
           " --rollout-seconds 3 " + more;
  }
  std::string replay(const std::string& out, const std::string& more = "") const {
    return "replay --data " + data.string() + " --out " + (dir.path() / out).string() + " " + more;
  }
};

TEST(Cli, UsageErrorsExitTwoWithTheToolsPrefix) {
  const CliRun unknown = run_clearcert("bogus");
  EXPECT_EQ(unknown.status, 2);
  EXPECT_TRUE(has(unknown,
                  "clearcert: unknown subcommand 'bogus' (subcommands: replay, "
                  "closed-loop, simulate, calib)"))
      << unknown.output;
  // One level down, past an option's value: it said only "A subcommand is required".
  const CliRun nested = run_clearcert("calib --address 127.0.0.1:1 sumbit x.csv");
  EXPECT_EQ(nested.status, 2);
  EXPECT_TRUE(has(nested, "clearcert: unknown subcommand 'sumbit' of calib (subcommands: submit,"))
      << nested.output;
  const CliRun missing = run_clearcert("replay");
  EXPECT_EQ(missing.status, 2);
  EXPECT_EQ(missing.output.rfind("clearcert: --data is required", 0), 0u) << missing.output;
  const CliRun extra = run_clearcert("closed-loop --data . --bogus");
  EXPECT_EQ(extra.status, 2);
  EXPECT_EQ(extra.output.rfind("clearcert: ", 0), 0u) << extra.output;
  const CliRun help = run_clearcert("replay --help");
  EXPECT_EQ(help.status, 0);
  EXPECT_TRUE(has(help, "--data")) << help.output;
}

// CLI11 read "-1" into an unsigned option as 2^64 − 1: --seed -1 ran with 18446744073709551615,
// --splits -1 ran for ever.
TEST(Cli, NegativeOrOverflowingUnsignedOptionsAreNamed) {
  for (const std::string command :
       {"replay --data .", "closed-loop --data .", "simulate --out never-written"}) {
    for (const std::string option : {"--seed", "--threads"}) {
      const CliRun r = run_clearcert(command + " " + option + " -1");
      EXPECT_EQ(r.status, 2) << command << " " << option;
      EXPECT_TRUE(has(r, "clearcert: " + option + ": must be a non-negative integer, got '-1'"))
          << r.output;
    }
  }
  for (const std::string option : {"--splits", "--samples"}) {
    const CliRun r = run_clearcert("replay --data . " + option + " -5");
    EXPECT_EQ(r.status, 2);
    EXPECT_TRUE(has(r, option + ": must be a non-negative integer, got '-5'")) << r.output;
  }
  const CliRun overflow = run_clearcert("replay --data . --seed 18446744073709551616");
  EXPECT_EQ(overflow.status, 2);
  EXPECT_TRUE(has(overflow, "--seed: must be at most 18446744073709551615")) << overflow.output;
  Traffic t;
  const CliRun splits = run_clearcert(t.replay("r", "--splits 1000000000 --quiet"));
  EXPECT_EQ(splits.status, 2);
  // Named by the option typed, not by the setting it sets (repeated_splits).
  EXPECT_TRUE(has(splits, "invalid argument: --splits: must be at most 10000")) << splits.output;
}

TEST(Cli, DataThatDoesNotExistIsNamed) {
  TempDir dir;
  for (const std::string command : {"replay", "closed-loop"}) {
    const CliRun r = run_clearcert(command + " --data " + (dir.path() / "nope").string() +
                                   " --out " + (dir.path() / "out").string() + " --quiet");
    EXPECT_EQ(r.status, 2) << command;
    EXPECT_TRUE(has(r, "clearcert: invalid argument: --data: " + (dir.path() / "nope").string() +
                           " does not exist"))
        << r.output;
  }
}

// An empty --data exited 1 with the loader's message, which did not name the option, while a
// missing one exited 2 naming it.
TEST(Cli, DataWithoutTrackFilesIsNamed) {
  TempDir dir;
  const auto empty = dir.path() / "empty";
  std::filesystem::create_directories(empty);
  dir.write("empty/notes.txt", "no track file here");
  for (const std::string command : {"replay", "closed-loop"}) {
    const auto out = dir.path() / ("out-" + command);
    const CliRun r = run_clearcert(command + " --data " + empty.string() + " --out " +
                                   out.string() + " --quiet");
    EXPECT_EQ(r.status, 2) << command;
    EXPECT_TRUE(has(r, "clearcert: invalid argument: --data: " + empty.string() +
                           " holds no .csv or .csv.gz file"))
        << r.output;
    EXPECT_FALSE(std::filesystem::exists(out)) << command;
  }
}

// --replan-seconds 0.15 was refused only by the first rollout, after its recording had loaded,
// naming the config key closed_loop.replan_seconds; a malformed track loaded first made it exit
// 1 with the loader's error instead. Now nothing loads: the malformed track is never read.
TEST(Cli, AReplanningPeriodOffTheFrameGridIsNamedBeforeTheDataLoads) {
  Traffic t;
  t.dir.write("data/S/vehicle_tracks_009.csv", "track_id,frame_id\n1,1\n");
  const CliRun flag = run_clearcert(t.closed_loop("o1", "--replan-seconds 0.15 --quiet"));
  EXPECT_EQ(flag.status, 2);
  EXPECT_TRUE(has(flag,
                  "clearcert: invalid argument: --replan-seconds: must be a multiple of 0.1 s "
                  "(the recordings' frame period)"))
      << flag.output;
  // Set in a config file, the setting is named by its key.
  const auto config = t.dir.write("c.json", R"({"closed_loop": {"replan_seconds": 0.15}})");
  const CliRun key = run_clearcert(t.closed_loop("o2", "--quiet --config " + config.string()));
  EXPECT_EQ(key.status, 2);
  EXPECT_TRUE(has(key,
                  "clearcert: invalid argument: closed_loop.replan_seconds: must be a "
                  "multiple of 0.1 s"))
      << key.output;
  EXPECT_FALSE(std::filesystem::exists(t.dir.path() / "o1"));
  EXPECT_FALSE(std::filesystem::exists(t.dir.path() / "o2"));
}

// simulate named WorldOptions' fields (`minutes: …`, `out: …`) where replay and closed-loop
// name the flag the user typed.
TEST(Cli, SimulateNamesTheFlagsTyped) {
  TempDir dir;
  const auto file = dir.write("afile", "not a directory");
  const auto empty_sites = dir.path() / "no-sites";
  std::filesystem::create_directories(empty_sites);
  const std::string world = " --quiet --out " + (dir.path() / "w").string();
  const std::pair<std::string, std::string> cases[] = {
      {"simulate --minutes 0" + world, "--minutes: must be a positive number of minutes"},
      {"simulate --recording-minutes 500" + world, "--recording-minutes: must be in [0.5, 120]"},
      {"simulate --minutes 1 --sites SUMO_Nowhere" + world, "--sites: unknown site 'SUMO_Nowhere'"},
      {"simulate --minutes 1 --sites-dir " + empty_sites.string() + world,
       "--sites-dir: " + empty_sites.string() + " holds no site.yaml"},
      {"simulate --minutes 1 --quiet --out " + file.string(),
       "--out: " + file.string() + " exists and is not a directory"},
  };
  for (const auto& [command, message] : cases) {
    const CliRun r = run_clearcert(command);
    EXPECT_EQ(r.status, 2) << command;
    EXPECT_TRUE(has(r, "clearcert: invalid argument: " + message)) << command << "\n" << r.output;
  }
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "w"));
}

// A bad --out was found only after the whole computation, and said no reason.
TEST(Cli, ABadOutIsRefusedAtEntryWithItsReason) {
  Traffic t;
  const auto file = t.dir.write("afile", "not a directory");
  for (const std::string command : {"replay", "closed-loop"}) {
    const auto base = command + " --data " + t.data.string() + " --quiet --out ";
    const CliRun existing = run_clearcert(base + file.string());
    EXPECT_EQ(existing.status, 2);
    EXPECT_TRUE(has(existing,
                    "invalid argument: --out: " + file.string() + " exists and is not a directory"))
        << existing.output;
    const CliRun below = run_clearcert(base + (file / "sub").string());
    EXPECT_EQ(below.status, 2);
    EXPECT_TRUE(has(below, "--out: cannot create directory " + (file / "sub").string() + ": " +
                               file.string() + " is not a directory"))
        << below.output;
    // Inside --data the next run would read residuals.csv / windows.csv as track files.
    const CliRun inside = run_clearcert(base + (t.data / "S" / "out").string());
    EXPECT_EQ(inside.status, 2);
    EXPECT_TRUE(has(inside, "--out: " + (t.data / "S" / "out").string() + " lies inside --data"))
        << inside.output;
    EXPECT_FALSE(std::filesystem::exists(t.data / "S" / "out"));
  }
}

// With --config, the thread count fell to the library's 0 (all cores) instead of the 2 the
// help states.
TEST(Cli, AConfigFileWithoutThreadsKeepsTheDefaultOfTwo) {
  Traffic t;
  const auto config = t.dir.write("c.json", R"({"seed": 3})");
  const auto replay = "replay --data " + t.data.string() + " --out " +
                      (t.dir.path() / "r").string() + " --splits 5 --config " + config.string();
  const CliRun r = run_clearcert(replay);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(has(r, "maps off, 2 threads;")) << r.output;
  const auto closed_loop = "closed-loop --data " + t.data.string() + " --out " +
                           (t.dir.path() / "c").string() + " --rollout-seconds 3 --config " +
                           config.string();
  const CliRun c = run_clearcert(closed_loop);
  ASSERT_EQ(c.status, 0) << c.output;
  EXPECT_TRUE(has(c, "closed-loop: 2 threads;")) << c.output;
}

// --threads 1000 asked the system for 1000 threads for four sessions, and one that could not
// start ended the process (std::terminate). 1 GB of address space holds the four this run needs
// (8 MB of stack each) but not 1000; root is not bound by RLIMIT_NPROC, everyone by RLIMIT_AS.
TEST(Cli, ClosedLoopThreadsAreCappedAtTheWorkAndOneThatCannotStartIsAnError) {
#if defined(__SANITIZE_ADDRESS__)
  // AddressSanitizer reserves terabytes of shadow address space at start: under ulimit -v the
  // binary cannot start at all.
  GTEST_SKIP() << "the address-space limit this test sets leaves an ASan binary no shadow memory";
#endif
  Traffic t;
  const CliRun one = run_clearcert(t.closed_loop("one", "--threads 1 --quiet"));
  ASSERT_EQ(one.status, 0) << one.output;
  const std::string limit = "ulimit -v 1000000 && ";
  const CliRun many = run_clearcert(t.closed_loop("many", "--threads 1000 --quiet"), limit);
  ASSERT_EQ(many.status, 0) << many.output;
  EXPECT_EQ(read_text(t.dir.path() / "one" / "results.json"),
            read_text(t.dir.path() / "many" / "results.json"));
  // Stacks of 900 MB: the third thread cannot start. An error, exit 1, nothing written.
  const std::string huge_stacks = "ulimit -v 1000000 && ulimit -s 900000 && ";
  for (const std::string& run : {t.closed_loop("lim", "--threads 4 --quiet"),
                                 t.replay("lim", "--threads 4 --splits 5 --quiet")}) {
    const CliRun refused = run_clearcert(run, huge_stacks);
    EXPECT_EQ(refused.status, 1) << refused.output;
    EXPECT_TRUE(has(refused, "clearcert: cannot start worker thread ")) << refused.output;
    EXPECT_FALSE(std::filesystem::exists(t.dir.path() / "lim"));
  }
}

// An earlier run's case figure stayed beside a new run that had none; nothing of the staging
// is left behind, and files that are not the tool's are kept.
TEST(Cli, ClosedLoopReplacesItsOwnOutputsAsASet) {
  Traffic t;
  const auto out = t.dir.path() / "out";
  t.dir.write("out/case-stale.svg", "<svg/>");
  t.dir.write("out/notes.txt", "mine");
  const CliRun r = run_clearcert(t.closed_loop("out"));
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_FALSE(std::filesystem::exists(out / "case-stale.svg"));
  EXPECT_EQ(read_text(out / "notes.txt"), "mine");
  for (const char* name : {"results.json", "report.md", "windows.csv"}) {
    EXPECT_TRUE(std::filesystem::exists(out / name)) << name;
  }
  for (const auto& entry : std::filesystem::directory_iterator(out)) {
    EXPECT_NE(entry.path().filename().string().front(), '.') << entry.path();
  }
  // The share of windows that kept the native choice, to one decimal as everywhere else.
  EXPECT_TRUE(std::regex_search(r.output, std::regex(R"(native kept in \d+ \(\d+\.\d %\))")))
      << r.output;
}

// closed-loop dropped malformed tracks silently where replay says so and counts them.
TEST(Cli, ClosedLoopSaysHowManyTracksItSkipped) {
  Traffic t;
  std::string csv = testing::moving_vehicles_csv(310, 3, 6.0);
  csv += "9,1,100,car,abc,0,0,0,0,4.5,1.8\n9,2,200,car,0,0,0,0,0,4.5,1.8\n";
  t.dir.write("data/S/vehicle_tracks_000.csv", csv);
  const auto config = t.dir.write("skip.json", R"({"skip_bad_tracks": true})");
  const CliRun r = run_clearcert(t.closed_loop("out", "--quiet --config " + config.string()));
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(has(r, "closed-loop: skipped 1 malformed tracks (2 rows)")) << r.output;
  const std::string json = read_text(t.dir.path() / "out" / "results.json");
  EXPECT_NE(json.find(R"("skipped_tracks": 1)"), std::string::npos);
  EXPECT_NE(json.find(R"("skipped_rows": 2)"), std::string::npos);
}

// `--data .` made the site "." and the session ids "./FILE#0".
TEST(Cli, TheDataDirectoryMayBeSpelledAsDot) {
  Traffic t;
  const CliRun r =
      run_clearcert("replay --data . --quiet --splits 5 --out " + (t.dir.path() / "out").string(),
                    "cd '" + (t.data / "S").string() + "' && ");
  ASSERT_EQ(r.status, 0) << r.output;
  const std::string csv = read_text(t.dir.path() / "out" / "residuals.csv");
  EXPECT_NE(csv.find("\nS/vehicle_tracks_000.csv#0,S,"), std::string::npos) << csv.substr(0, 400);
  EXPECT_EQ(csv.find("./"), std::string::npos);
}

}  // namespace
}  // namespace clearcert::replay
