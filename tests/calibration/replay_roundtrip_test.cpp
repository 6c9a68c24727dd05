// The round trip on recorded traffic, through the real programs: `clearcert replay` on
// four INTERACTION sites, `clearcert calib submit` of its residuals.csv to a real server,
// `clearcert calib freeze` at η = 0.1 and 0.05 on the replay's calibration sessions, then
// GetCalibration: q̂ equals what the replay computed (results.json), for every statistic.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "support.hpp"

namespace clearcert::calibration::testing {
namespace {

int run(const std::string& command) { return std::system(command.c_str()); }

TEST(CalibrationReplayRoundTrip, QHatEqualsTheReplaysForTheSameCalibrationSessions) {
  const std::filesystem::path data = std::filesystem::path(CLEARCERT_DATA_DIR) / "interaction";
  if (!std::filesystem::exists(data)) GTEST_SKIP() << "no recorded data at " << data;
  TempDir dir;
  // Four small sites (about 80 calibration sessions), so that η = 0.05 gives a finite q̂.
  const auto sites = dir.path() / "sites";
  std::filesystem::create_directories(sites);
  for (const char* site : {"DR_USA_Intersection_EP0", "DR_USA_Intersection_EP1",
                           "DR_USA_Roundabout_SR", "DR_USA_Roundabout_EP"}) {
    // Real directories (the site is the parent's name) of linked recordings.
    std::filesystem::create_directory(sites / site);
    for (const auto& f : std::filesystem::directory_iterator(data / site)) {
      std::filesystem::create_symlink(f.path(), sites / site / f.path().filename());
    }
  }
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
      ++checked;
    }
  }
  EXPECT_EQ(checked, 6);  // three statistics × two η
}

}  // namespace
}  // namespace clearcert::calibration::testing
