// The round trip through the real programs: `clearcert replay` on the SUMO test world
// (three sites, 48 sessions), `clearcert calib submit` of its residuals.csv to a real server,
// `clearcert calib freeze` at η = 0.1 and 0.05 on the replay's calibration sessions, then
// GetCalibration: q̂ equals what the replay computed (results.json), for every statistic; and
// EvaluateVersion on the replay's test sessions reproduces its coverage, certificate rate and
// unit FC counts.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "clearcert/calibration/residuals_csv.hpp"
#include "support.hpp"

namespace clearcert::calibration::testing {
namespace {

int run(const std::string& command) { return std::system(command.c_str()); }

TEST(CalibrationReplayRoundTrip, QHatEqualsTheReplaysForTheSameCalibrationSessions) {
  // Enough calibration sessions (≥ 19) that η = 0.05 gives a finite q̂.
  const std::filesystem::path sites = CLEARCERT_SUMO_WORLD;
  ASSERT_TRUE(std::filesystem::exists(sites / "world.json")) << "run with ctest (fixture sumo_world)";
  TempDir dir;
  const std::string cli = CLEARCERT_CLI_BINARY;
  const auto out = dir.path() / "replay";
  ASSERT_EQ(run(cli + " replay --quiet --threads 1 --splits 10 --data '" + sites.string() +
                "' --out '" + out.string() + "' > /dev/null"),
            0);
  const nlohmann::json results = nlohmann::json::parse(read_file(out / "results.json"));

  TestServer t;
  const std::string calib =
      cli + " calib --insecure --address 127.0.0.1:" + std::to_string(t.server->port()) + " ";
  const std::string csv = (out / "residuals.csv").string();
  ASSERT_EQ(run("CLEARCERT_TOKEN=" + std::string(kVehicleToken) + " " + calib + "submit '" + csv +
                "' > '" + (dir.path() / "submit.txt").string() + "'"),
            0);
  EXPECT_NE(read_file(dir.path() / "submit.txt").find("already stored 0"), std::string::npos);

  // The replay's test sessions, from its residuals.csv.
  SessionList test_sessions;
  {
    std::ifstream in(csv);
    const ResidualsCsv rows = read_residuals_csv(in);
    for (std::size_t i = 0; i < rows.records.size(); ++i) {
      if (rows.splits[i] == "test") test_sessions.sessions.push_back(rows.records[i].session);
    }
    std::sort(test_sessions.sessions.begin(), test_sessions.sessions.end());
    test_sessions.sessions.erase(
        std::unique(test_sessions.sessions.begin(), test_sessions.sessions.end()),
        test_sessions.sessions.end());
  }
  int checked = 0;
  for (const auto& [statistic, fingerprint] : results["fingerprints"].items()) {
    const auto listing = dir.path() / ("freeze-" + statistic + ".txt");
    ASSERT_EQ(run(calib + "--token " + kOperatorToken + " freeze --fingerprint " +
                  fingerprint.get<std::string>() + " --statistic " + statistic +
                  " --eta 0.1 --eta 0.05 --sessions-from '" + csv + "' --split calibration > '" +
                  listing.string() + "'"),
              0);
    EXPECT_NE(read_file(listing).find("version 1 "), std::string::npos) << read_file(listing);
    for (const auto& row : results["results"]) {
      if (row["statistic"] != statistic) continue;
      const double eta = row["eta"];
      const Calibration c =
          t.vehicle.get_calibration(fingerprint, statistic, eta, std::uint64_t{1});
      EXPECT_EQ(c.n, row["n_calibration"].get<std::uint64_t>());
      const double expected = row["q_hat_infinite"].get<bool>()
                                  ? std::numeric_limits<double>::infinity()
                                  : row["q_hat"].get<double>();
      EXPECT_EQ(c.q_hat, expected) << statistic << " eta " << eta;
      const HeldOutMetrics m = t.op.evaluate_version(
          {fingerprint, 1, eta, results["protocol"]["rho"].get<double>(), test_sessions, false});
      EXPECT_EQ(m.coverage.successes, row["coverage_detail"]["successes"].get<std::uint64_t>());
      EXPECT_EQ(m.coverage.trials, row["coverage_detail"]["trials"].get<std::uint64_t>());
      EXPECT_EQ(m.certificate_rate.successes,
                row["cert_rate_detail"]["successes"].get<std::uint64_t>());
      EXPECT_EQ(m.false_certification.successes,
                row["unit_fc_detail"]["successes"].get<std::uint64_t>());
      ++checked;
    }
  }
  EXPECT_EQ(checked, 6);  // three statistics × two η

  // The rest of the CLI on the same server: alias, get by alias, versions, evaluate.
  const std::string fp = results["fingerprints"]["nominal"];
  const auto text = dir.path() / "cli.txt";
  const std::string op = calib + "--token " + kOperatorToken + " ";
  ASSERT_EQ(run(op + "alias --fingerprint " + fp + " production 1 > '" + text.string() + "'"), 0);
  EXPECT_NE(read_file(text).find("alias production -> version 1 (was unset)"), std::string::npos);
  ASSERT_EQ(run(op + "get --fingerprint " + fp +
                " --statistic nominal --eta 0.1 --alias production > '" + text.string() + "'"),
            0);
  EXPECT_NE(read_file(text).find("version 1  statistic nominal  eta 0.1"), std::string::npos)
      << read_file(text);
  ASSERT_EQ(run(op + "versions --fingerprint " + fp + " > '" + text.string() + "'"), 0);
  EXPECT_NE(read_file(text).find("alias production -> version 1"), std::string::npos);
  ASSERT_EQ(run(op + "evaluate --fingerprint " + fp + " --version 1 --eta 0.1 --sessions-from '" +
                csv + "' --split test > '" + text.string() + "'"),
            0);
  EXPECT_NE(read_file(text).find("coverage "), std::string::npos) << read_file(text);
  // A service error is the CLI's exit status, with the status on stderr.
  EXPECT_NE(run(op + "get --fingerprint " + fp + " --statistic nominal --eta 0.1 --version 9 2> '" +
                text.string() + "'"),
            0);
  EXPECT_NE(read_file(text).find("NOT_FOUND"), std::string::npos) << read_file(text);
}

}  // namespace
}  // namespace clearcert::calibration::testing
