// The demo (deploy/local/demo.sh: calibration service + evaluator + replay planner over DDS
// and gRPC) prints the same Table I as `clearcert replay` on the same data and seed, and its
// residual rows are the replay's, value for value.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <sstream>

#include "dds_test_domain.hpp"
#include "harness.hpp"

namespace clearcert::evaluator {
namespace {

using testing::Process;
using testing::TempDir;

std::vector<std::string> lines(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

std::vector<std::string> table_lines(const std::vector<std::string>& text) {
  std::vector<std::string> out;
  for (const auto& l : text) {
    if (l.rfind("| ", 0) == 0 || l.rfind("|---", 0) == 0) out.push_back(l);
  }
  return out;
}

// (session, window, statistic) → "fingerprint,selected,m_hat,realized_hc,d_star,residual,split"
std::map<std::string, std::string> residual_rows(const std::vector<std::filesystem::path>& files) {
  std::map<std::string, std::string> out;
  for (const auto& f : files) {
    const auto all = lines(f);
    for (std::size_t i = 1; i < all.size(); ++i) {
      std::vector<std::string> c;
      std::stringstream s(all[i]);
      for (std::string cell; std::getline(s, cell, ',');) c.push_back(cell);
      // session,site,window,statistic,fingerprint,selected,native,m_hat,realized_hc,d_star,residual,split
      out[c[0] + "#" + c[2] + "/" + c[3]] =
          c[4] + "," + c[5] + "," + c[7] + "," + c[8] + "," + c[9] + "," + c[10] + "," + c[11];
    }
  }
  return out;
}

TEST(EvaluatorDemo, PrintsTheSameTableOneAsClearcertReplay) {
  TempDir dir;
  // One recording of each site of the SUMO test world, linked (not copied) into a data dir.
  const std::filesystem::path source = CLEARCERT_SUMO_WORLD;
  const auto data = dir.path / "data";
  for (const char* file : {"SUMO_Highway_Merge/vehicle_tracks_000.csv.gz",
                           "SUMO_Intersection_Signalised/vehicle_tracks_000.csv.gz",
                           "SUMO_Roundabout/vehicle_tracks_000.csv.gz"}) {
    const auto target = data / file;
    std::filesystem::create_directories(target.parent_path());
    ASSERT_TRUE(std::filesystem::exists(source / file)) << file;
    std::filesystem::create_symlink(source / file, target);
  }
  std::filesystem::create_symlink(source / "world.json", data / "world.json");
  // With the sites' maps, as the main job's world has them: both run the map-aware planner
  // (the example planner ran the map-less one, and the demo printed another table).
  std::filesystem::create_symlink(source / "maps", data / "maps");

  Process replay({CLEARCERT_CLI_BIN, "replay", "--data", data.string(), "--seed", "3", "--out",
                  (dir.path / "replay").string(), "--quiet", "--splits", "10"},
                 dir.path / "replay.log");
  ASSERT_EQ(replay.wait(), 0) << lines(dir.path / "replay.log").back();

  Process demo({"/bin/bash", CLEARCERT_SOURCE_DIR "/deploy/local/demo.sh"}, dir.path / "demo.log",
               {"CLEARCERT_BUILD_DIR=" CLEARCERT_BINARY_DIR, "CLEARCERT_DATA=" + data.string(),
                "CLEARCERT_SEED=3", "CLEARCERT_DEMO_OUT=" + (dir.path / "demo").string(),
                "CLEARCERT_DDS_DOMAIN=" + std::to_string(clearcert::testing::dds_test_domain()),
                "CLEARCERT_DEMO_NO_BUILD=1"});
  const int status = demo.wait();
  const auto demo_log = lines(dir.path / "demo.log");
  ASSERT_EQ(status, 0) << (demo_log.empty() ? "" : demo_log.back());

  EXPECT_EQ(demo_log.at(0).rfind("demo: data: simulated traffic (SUMO ", 0), 0u) << demo_log.at(0);
  std::string results;
  for (const auto& l : lines(dir.path / "replay" / "results.json")) results += l;
  EXPECT_NE(results.find("\"maps\": \"on\""), std::string::npos);
  const auto expected = table_lines(lines(dir.path / "replay" / "report.md"));
  const auto got = table_lines(lines(dir.path / "demo" / "table1.md"));
  ASSERT_GE(got.size(), 8u);  // header, rule, 3 statistics × 2 η
  ASSERT_GE(expected.size(), got.size());
  EXPECT_EQ(std::vector<std::string>(expected.begin(), expected.begin() + got.size()), got);
  // The rows behind it, value for value (the demo's came over DDS and gRPC).
  const auto replay_rows = residual_rows({dir.path / "replay" / "residuals.csv"});
  const auto demo_rows = residual_rows(
      {dir.path / "demo" / "calibration-residuals.csv", dir.path / "demo" / "test-residuals.csv"});
  EXPECT_GE(replay_rows.size(), 3u * 10u);  // 3 statistics × some windows: not empty = empty
  EXPECT_EQ(demo_rows.size(), replay_rows.size());
  EXPECT_EQ(demo_rows, replay_rows);
  // The certificates agreed with the table (the planner checks q̂ and the certified count).
  std::size_t checks = 0;
  for (const auto& l : demo_log) {
    if (l.rfind("check ", 0) == 0) {
      ++checks;
      EXPECT_NE(l.find("  ok"), std::string::npos) << l;
    }
  }
  EXPECT_EQ(checks, 3u);
}

}  // namespace
}  // namespace clearcert::evaluator
