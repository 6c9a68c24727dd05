// The example planner (clearcert-replay-planner) in its own process against an in-process
// evaluator and calibration server: it counts only its own queries' answers, and when it
// fails it says what did arrive.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "clearcert/evaluator/service.hpp"
#include "harness.hpp"

namespace clearcert::evaluator {
namespace {

using testing::CalibrationService;
using testing::Process;
using testing::TempDir;

std::string text_of(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// One recording of the SUMO test world, linked into a data directory of its own.
std::filesystem::path data_dir(const TempDir& dir, const std::string& name,
                               const std::string& recording) {
  const std::filesystem::path source = CLEARCERT_SUMO_WORLD;
  const auto data = dir.path / name;
  const auto target = data / recording;
  std::filesystem::create_directories(target.parent_path());
  std::filesystem::create_symlink(source / recording, target);
  std::filesystem::create_symlink(source / "world.json", data / "world.json");
  return data;
}

const char* const kHighway = "SUMO_Highway_Merge/vehicle_tracks_000.csv.gz";
const char* const kRoundabout = "SUMO_Roundabout/vehicle_tracks_000.csv.gz";

struct PlannerRun {
  int status = -1;
  std::string log;
};

PlannerRun run_planner(const TempDir& dir, const std::string& name, std::vector<std::string> args) {
  const DdsSettings dds = testing::test_dds_settings();
  std::vector<std::string> argv = {
      CLEARCERT_PLANNER_BIN, "--domain-id", std::to_string(dds.domain_id), "--qos-file",
      dds.qos_file.string(), "--out",       (dir.path / name).string()};
  argv.insert(argv.end(), args.begin(), args.end());
  const auto log = dir.path / (name + ".log");
  Process p(argv, log);
  PlannerRun r;
  r.status = p.wait();
  r.log = text_of(log);
  return r;
}

TEST(ReplayPlanner, BadArgumentsExitTwoNamingTheOption) {
  TempDir dir;
  const std::pair<std::vector<std::string>, std::string> cases[] = {
      {{"--data", "absent", "--domain-id", "500"},
       "invalid argument: --domain-id: must be in [0, 232]"},
      {{"--data", "absent", "--domain-id", "-3"},
       "invalid argument: --domain-id: must be in [0, 232]"},
      {{"--data", "absent", "--seed", "-1"}, "invalid argument: --seed: must be non-negative"},
      {{"--data", "absent", "--timeout", "-1"}, "invalid argument: --timeout: must be positive"},
      {{"--data", "absent", "--no-such-option"}, "invalid argument: "},
      {{"--seed", "1"}, "invalid argument: "},  // --data is required
  };
  for (const auto& [args, message] : cases) {
    std::vector<std::string> argv = {CLEARCERT_PLANNER_BIN};
    argv.insert(argv.end(), args.begin(), args.end());
    Process p(argv, dir.path / "planner.log");
    EXPECT_EQ(p.wait(), 2) << args.back();
    const std::string log = text_of(dir.path / "planner.log");
    EXPECT_NE(log.find("clearcert-replay-planner: " + message), std::string::npos)
        << args.back() << ": " << log;
  }
}

// The residual topic is TRANSIENT_LOCAL (KEEP_LAST 256): a second run against the same
// evaluator received the first run's last reports at once, counted them as its own and wrote
// its calibration CSV from them ("missing residuals", exit 3).
TEST(ReplayPlanner, ASecondRunCountsOnlyTheReportsOfItsOwnQueries) {
  TempDir dir;
  CalibrationService server(dir.path / "calibration.sqlite");
  EvaluatorService service(testing::test_config(dir.path, server.port()));
  const PlannerRun first = run_planner(dir, "first", {"--data", data_dir(dir, "a", kHighway).string()});
  ASSERT_EQ(first.status, 0) << first.log;
  const PlannerRun second =
      run_planner(dir, "second", {"--data", data_dir(dir, "b", kRoundabout).string()});
  EXPECT_EQ(second.status, 0) << second.log;
  const std::string csv = text_of(dir.path / "second" / "calibration-residuals.csv");
  EXPECT_NE(csv.find("Roundabout"), std::string::npos) << csv.substr(0, 400);
  EXPECT_EQ(csv.find("Highway"), std::string::npos) << csv.substr(0, 400);
}

// The same sessions again: the evaluator ships a stored window's residual once, so the run
// must say that nothing new came (it counted the first run's reports, which the residual
// topic hands a new reader, and exited 0).
TEST(ReplayPlanner, ARerunOfTheSameSessionsSaysItGotNoNewReports) {
  TempDir dir;
  CalibrationService server(dir.path / "calibration.sqlite");
  EvaluatorService service(testing::test_config(dir.path, server.port()));
  const auto data = data_dir(dir, "a", kHighway);
  ASSERT_EQ(run_planner(dir, "first", {"--data", data.string()}).status, 0);
  const PlannerRun again = run_planner(dir, "again", {"--data", data.string(), "--timeout", "5"});
  EXPECT_EQ(again.status, 3) << again.log;
  EXPECT_NE(again.log.find("from an earlier run of the same sessions, is not shipped again"),
            std::string::npos)
      << again.log;
}

// The planner's --config lists fewer statistics than the evaluator runs: it waits for the
// residuals of its own pipelines, not for as many reports of any.
TEST(ReplayPlanner, FewerStatisticsThanTheEvaluatorRunsAreEachWaitedFor) {
  TempDir dir;
  CalibrationService server(dir.path / "calibration.sqlite");
  EvaluatorService service(testing::test_config(dir.path, server.port()));
  std::ofstream(dir.path / "two.json") << R"({"statistics": ["nominal", "cvar0.10"]})";
  const PlannerRun run = run_planner(dir, "out",
                              {"--data", data_dir(dir, "a", kHighway).string(), "--config",
                               (dir.path / "two.json").string()});
  EXPECT_EQ(run.status, 0) << run.log;
  const std::string csv = text_of(dir.path / "out" / "calibration-residuals.csv");
  EXPECT_EQ(csv.find("cvar0.30"), std::string::npos);
  EXPECT_NE(csv.find("cvar0.10"), std::string::npos);
}

// What went wrong is said: it was "no certificate ... within the timeout" although two of
// three had arrived, nothing at all for INVALID_QUERY answers (then "missing residuals"), and
// only "0 residuals acknowledged" for an unreachable calibration service.
TEST(ReplayPlanner, FailuresSayWhatArrived) {
  TempDir dir;
  const auto data = data_dir(dir, "a", kHighway);
  {
    EvaluatorConfig config = testing::test_config(dir.path);
    config.pipeline.statistics = {{StatisticKind::kNominal, 1.0}, {StatisticKind::kCvar, 0.30}};
    EvaluatorService service(config);
    const PlannerRun run = run_planner(dir, "fewer", {"--data", data.string(), "--timeout", "5"});
    EXPECT_EQ(run.status, 1) << run.log;
    EXPECT_NE(run.log.find("got certificates for 2 of 3 pipelines within 5 s: nominal "
                           "NO_CALIBRATION"),
              std::string::npos)
        << run.log;
    EXPECT_NE(run.log.find("none for cvar0.10"), std::string::npos) << run.log;
  }
  {
    EvaluatorConfig config = testing::test_config(dir.path);
    config.limits.max_candidates = 2;
    EvaluatorService service(config);
    const PlannerRun run = run_planner(dir, "rejected", {"--data", data.string(), "--timeout", "5"});
    EXPECT_EQ(run.status, 1) << run.log;
    EXPECT_NE(run.log.find("the evaluator rejected the query of "), std::string::npos) << run.log;
    EXPECT_NE(run.log.find("nominal INVALID_QUERY (candidate_count: "), std::string::npos)
        << run.log;
    // Every pipeline's answer, not the first alone.
    EXPECT_NE(run.log.find("cvar0.10 INVALID_QUERY (candidate_count: "), std::string::npos)
        << run.log;
  }
  {
    // A port nothing listens on: the calibration service is unreachable.
    int port = 0;
    {
      CalibrationService gone(dir.path / "gone.sqlite");
      port = gone.port();
    }
    EvaluatorService service(testing::test_config(dir.path, port));
    const PlannerRun run = run_planner(dir, "unreachable", {"--data", data.string(), "--timeout", "5"});
    EXPECT_EQ(run.status, 3) << run.log;
    EXPECT_NE(run.log.find("calibration phase: 0 of "), std::string::npos) << run.log;
    EXPECT_NE(run.log.find("(cvar0.10 0/"), std::string::npos) << run.log;
    EXPECT_NE(run.log.find("is its calibration enabled and the service reachable"),
              std::string::npos)
        << run.log;
    EXPECT_FALSE(std::filesystem::exists(dir.path / "unreachable" / "calibration-residuals.csv"));
  }
}

}  // namespace
}  // namespace clearcert::evaluator
