// `clearcert calib`, the operator's client, run as a process against a real server: a file is
// submitted whole or not at all, and arguments that would store the wrong thing are refused
// before any call.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <vector>

#include "clearcert/conformal.hpp"
#include "clearcert/rng.hpp"
#include "clearcert/session_rate.hpp"
#include "support.hpp"

namespace clearcert::calibration::testing {
namespace {

constexpr const char* kFp = "c1c2c3c4c5c6c7c8";

class CalibCli : public ::testing::Test {
 protected:
  TestServer t;
  const std::string calib =
      std::string(CLEARCERT_CLI_BINARY) +
      " calib --insecure --address 127.0.0.1:" + std::to_string(t.server->port()) + " --token " +
      kOperatorToken;

  // 2 500 rows, 10 windows for each of 250 sessions; the first 200 sessions are calibration.
  std::string write_csv(const std::string& name, int bad_row = -1) {
    const auto path = t.dir.path() / name;
    std::ofstream out(path);
    out << "fingerprint,statistic,session,window,m_hat,realized_hc,d_star,split\n";
    for (int i = 0; i < 2500; ++i) {
      out << kFp << ",nominal,s" << i / 10 << "," << i % 10 << "," << (i == bad_row ? "nan" : "1.5")
          << ",1.25,1.75," << (i / 10 < 200 ? "calibration" : "test") << "\n";
    }
    return path.string();
  }
};

TEST_F(CalibCli, AFileWithABadRowStoresNothingAndNamesItsLine) {
  // It stored the first two batches (2 000 rows) and named records[200].plan_time_margin.
  const auto [code, out] = run_shell(calib + " submit " + write_csv("bad.csv", 2200));
  EXPECT_EQ(code, 2) << out;
  EXPECT_EQ(out, "clearcert: invalid argument: line 2202.m_hat: must be finite\n");
  EXPECT_EQ(t.rows(), 0);
  const auto [skip_code, skip_out] =
      run_shell(calib + " submit --skip-non-finite " + (t.dir.path() / "bad.csv").string());
  EXPECT_EQ(skip_code, 0) << skip_out;
  EXPECT_EQ(skip_out,
            "submitted 2499 records: stored 2499, already stored 0, skipped 1 with non-finite "
            "values\n");
  const auto [ok_code, ok_out] = run_shell(calib + " submit " + write_csv("ok.csv"));
  EXPECT_EQ(ok_code, 0) << ok_out;
  EXPECT_EQ(t.rows(), 2500);
}

TEST_F(CalibCli, ASplitWithoutItsFileIsRefusedInsteadOfFreezingEverySession) {
  EXPECT_EQ(run_shell(calib + " submit " + write_csv("ok.csv")).first, 0);
  // It froze an immutable version on all 250 sessions, the 50 test sessions among them.
  const auto [code, out] = run_shell(calib + " freeze --fingerprint " + kFp +
                                     " --statistic nominal --eta 0.1 --split calibration");
  EXPECT_EQ(code, 2) << out;
  EXPECT_NE(out.find("--split: selects a split of --sessions-from FILE, which is not given"),
            std::string::npos)
      << out;
  EXPECT_EQ(t.versions(), 0);
  const auto [frozen, text] =
      run_shell(calib + " freeze --fingerprint " + kFp +
                " --statistic nominal --eta 0.1 --split calibration --sessions-from " +
                (t.dir.path() / "ok.csv").string());
  EXPECT_EQ(frozen, 0) << text;
  EXPECT_NE(text.find("  n 200 "), std::string::npos) << text;
}

TEST_F(CalibCli, TheServicesInvalidArgumentExitsTwoAndNumbersBelowOneAreRefused) {
  EXPECT_EQ(run_shell(calib + " submit " + write_csv("ok.csv")).first, 0);
  const auto [code, out] =
      run_shell(calib + " freeze --fingerprint " + kFp + " --statistic nominal --eta 1.5");
  EXPECT_EQ(code, 2) << out;
  EXPECT_EQ(out, "clearcert: invalid argument: etas[0]: must be in (0, 1)\n");
  // "-1" became version 18446744073709551615; --version 0 meant the latest.
  for (const std::string& args :
       {" alias --fingerprint " + std::string(kFp) + " production -1",
        " get --fingerprint " + std::string(kFp) + " --statistic nominal --eta 0.1 --version 0"}) {
    const auto [refused, text] = run_shell(calib + args);
    EXPECT_EQ(refused, 2) << args;
    EXPECT_NE(text.find("must be a whole number of at least 1, got"), std::string::npos) << text;
  }
  EXPECT_EQ(t.versions(), 0);
}

// `calib evaluate` prints which interval each rate carries. The 50 test sessions of 10 windows
// agree within the session (every window of every third one certified, none of the others'),
// so the certificate rate carries the session bootstrap, printed with its sessions and
// resamples, and its bounds are the core's window_rate on the sessions' counts with the
// service's documented seed; coverage and false certification are Wilson's over the sessions.
TEST_F(CalibCli, EvaluatePrintsTheIntervalOfEachRate) {
  const auto path = t.dir.path() / "mixed.csv";
  std::vector<std::size_t> certified, windows;
  {
    std::ofstream out(path);
    out << "fingerprint,statistic,session,window,m_hat,realized_hc,d_star,split\n";
    for (int s = 0; s < 250; ++s) {
      const bool test = s >= 200;
      const bool all = test && s % 3 == 0;
      for (int w = 0; w < 10; ++w) {
        const char* m_hat = !test || all ? "1.5" : "0.1";  // q̂ = 0.25
        out << kFp << ",nominal,s" << s << "," << w << "," << m_hat << ","
            << (!test || all ? "1.25" : "-0.15") << ",1.75," << (test ? "test" : "calibration")
            << "\n";
      }
      if (test) {
        certified.push_back(all ? 10 : 0);
        windows.push_back(10);
      }
    }
  }
  ASSERT_EQ(run_shell(calib + " submit " + path.string()).first, 0);
  ASSERT_EQ(run_shell(calib + " freeze --fingerprint " + kFp +
                      " --statistic nominal --eta 0.1 --split calibration --sessions-from " +
                      path.string())
                .first,
            0);
  const auto [code, out] =
      run_shell(calib + " evaluate --fingerprint " + kFp +
                " --version 1 --eta 0.1 --split test --sessions-from " + path.string());
  ASSERT_EQ(code, 0) << out;
  // The test sessions s200..s249 in name order, as the service resamples them.
  const WindowRate rate =
      window_rate(certified, windows, 2000, stable_hash("clearcert.v1.EvaluateVersion"));
  std::ostringstream line;
  line << "certificate_rate " << rate.rate.value << "  (" << rate.rate.successes << "/500, 95% CI ["
       << rate.rate.lower << ", " << rate.rate.upper
       << "] session_bootstrap over 50 sessions, 2000 resamples)\n";
  EXPECT_NE(out.find(line.str()), std::string::npos) << out << "expected: " << line.str();
  const clearcert::Proportion coverage = wilson_interval(50, 50);
  std::ostringstream cov;
  cov << "coverage 1  (50/50, 95% CI [" << coverage.lower << ", 1] wilson)\n";
  EXPECT_NE(out.find(cov.str()), std::string::npos) << out << "expected: " << cov.str();
}

TEST_F(CalibCli, ACaCertThatHoldsNoCertificateIsNamed) {
  const auto key = t.dir.path() / "server.key";
  std::ofstream(key) << "-----BEGIN PRIVATE KEY-----\nAAAA\n-----END PRIVATE KEY-----\n";
  // It failed every call with UNAVAILABLE: "empty address list".
  const auto [code, out] =
      run_shell(std::string(CLEARCERT_CLI_BINARY) +
                " calib --address 127.0.0.1:" + std::to_string(t.server->port()) + " --ca-cert " +
                key.string() + " versions --fingerprint " + kFp);
  EXPECT_EQ(code, 2) << out;
  EXPECT_EQ(out, "clearcert: invalid argument: --ca-cert: " + key.string() +
                     " holds no PEM certificate\n");
}

}  // namespace
}  // namespace clearcert::calibration::testing
