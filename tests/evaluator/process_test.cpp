// The real clearcert-evaluator binary in its own process: DDS across processes, and the
// spool's durability under kill -9.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <fstream>
#include <sstream>
#include <thread>

#include "clearcert/evaluation.hpp"
#include "clearcert/evaluator/pipeline.hpp"
#include "clearcert/evaluator/spool.hpp"
#include "harness.hpp"
#include "synthetic_query.hpp"

namespace clearcert::evaluator {
namespace {

using testing::CalibrationService;
using testing::Planner;
using testing::Process;
using testing::TempDir;

Process start_evaluator(const TempDir& dir, const EvaluatorConfig& config, const char* log) {
  const auto yaml = testing::write_evaluator_yaml(dir.path, config);
  Process p({CLEARCERT_EVALUATOR_BIN, "--config", yaml.string()}, dir.path / log);
  EXPECT_TRUE(p.wait_for_line("ready", std::chrono::seconds(20)));
  return p;
}

std::string text_of(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Waits until the spool holds `n` rows waiting to be shipped; returns how many it holds.
std::size_t wait_for_unshipped(const std::filesystem::path& path, std::size_t n) {
  ResidualSpool spool(path);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (spool.unshipped_count() < n && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return spool.unshipped_count();
}

// One window's query and outcome from a planner of its own, against an evaluator whose
// calibration service does not answer; returns how many rows then wait in the spool (3).
std::size_t spool_one_window(const EvaluatorConfig& config, std::uint64_t seed) {
  Planner planner(testing::test_dds_settings());
  EXPECT_TRUE(planner.wait_matched());
  const QueryData q = synthetic_query(seed, {6, 21, 4, 16});
  planner.publish(to_message(q));
  EXPECT_EQ(planner.certificates(3).size(), 3u);
  planner.publish(to_message(q.vehicle, q.session, q.window, synthetic_outcome(q, seed)));
  return wait_for_unshipped(config.spool.path, 3);
}

// Exit status and output of the evaluator run with `args` (which fail before serving).
std::pair<int, std::string> run_evaluator(const TempDir& dir, std::vector<std::string> args) {
  args.insert(args.begin(), CLEARCERT_EVALUATOR_BIN);
  const auto log = dir.path / "run.log";
  Process p(args, log);
  const int status = p.wait();
  return {status, text_of(log)};
}

// Every bad option exits 2 with clearcert's message: CLI11's own codes were 104–109, a domain
// over 232 made Fast DDS end the process without a word, and -3 was silently ignored.
TEST(EvaluatorProcess, BadArgumentsExitTwoNamingTheOption) {
  TempDir dir;
  const auto yaml = testing::write_evaluator_yaml(dir.path, testing::test_config(dir.path));
  const std::pair<std::vector<std::string>, std::string> cases[] = {
      {{"--config", yaml.string(), "--domain-id", "500"},
       "invalid argument: --domain-id: must be in [0, 232]"},
      {{"--config", yaml.string(), "--domain-id", "-3"},
       "invalid argument: --domain-id: must be in [0, 232]"},
      {{"--config", yaml.string(), "--domain-id", "x"}, "invalid argument: "},
      {{"--config", yaml.string(), "--no-such-option"}, "invalid argument: "},
      {{"--config"}, "invalid argument: "},
      {{"--config", yaml.string(), "--print-fingerprints", "XYZ"},
       "invalid argument: --print-fingerprints: "},
      {{"--config", yaml.string(), "--metrics-port-file", (dir.path / "port").string()},
       "invalid argument: --metrics-port-file: metrics_listen is not set"},
      {{"--config", (dir.path / "absent.yaml").string()},
       "invalid configuration: config: " + (dir.path / "absent.yaml").string() +
           ": does not exist"},
  };
  for (const auto& [args, message] : cases) {
    const auto [status, output] = run_evaluator(dir, args);
    EXPECT_EQ(status, 2) << args.back() << ": " << output;
    EXPECT_NE(output.find("clearcert-evaluator: " + message), std::string::npos)
        << args.back() << ": " << output;
    EXPECT_EQ(output.find("ready"), std::string::npos) << output;
  }
  EXPECT_FALSE(std::filesystem::exists(dir.path / "port"));
  // Found after the evaluator was serving, exit 1 with a filesystem error.
  EvaluatorConfig with_metrics = testing::test_config(dir.path);
  with_metrics.metrics_listen = "127.0.0.1:0";
  const auto metrics_yaml = testing::write_evaluator_yaml(dir.path, with_metrics);
  const auto [status, output] = run_evaluator(
      dir, {"--config", metrics_yaml.string(), "--metrics-port-file", "/nonexistent/dir/port"});
  EXPECT_EQ(status, 2) << output;
  EXPECT_NE(output.find("invalid argument: --metrics-port-file: cannot write "
                        "/nonexistent/dir/port.tmp"),
            std::string::npos)
      << output;
}

// Configuration problems the evaluator found only while starting, exit 1 naming no key: now
// exit 2 naming it, before anything runs.
TEST(EvaluatorProcess, AMissingRootCertificateOrAnUnknownProfileExitsTwoNamingTheKey) {
  TempDir dir;
  const std::string qos = CLEARCERT_SOURCE_DIR "/deploy/qos/clearcert.xml";
  const std::string spool = (dir.path / "spool.sqlite").string();
  const std::string common = std::string("spool: {path: ").append(spool).append("}\n");
  const std::pair<std::string, std::string> cases[] = {
      {std::string("dds: {qos_file: ")
           .append(qos)
           .append("}\ncalibration: {address: \"127.0.0.1:1\", insecure: false, "
                   "root_certificate: certs/ca.pem}\n"),
       std::string("invalid configuration: config.calibration.root_certificate: ")
           .append((dir.path / "certs/ca.pem").string())
           .append(" does not exist")},
      {std::string("dds: {qos_file: ")
           .append(qos)
           .append(", participant_profile: clearcert_participant_tcp}\n"),
       std::string("invalid configuration: config.dds.participant_profile: no participant profile "
                   "'clearcert_participant_tcp' in ")
           .append(qos)},
  };
  for (const auto& [yaml, message] : cases) {
    const auto path = dir.path / "evaluator.yaml";
    std::ofstream(path) << yaml << common;
    const auto [status, output] = run_evaluator(dir, {"--config", path.string()});
    EXPECT_EQ(status, 2) << yaml << output;
    EXPECT_NE(output.find(std::string("clearcert-evaluator: ").append(message)), std::string::npos)
        << output;
    EXPECT_EQ(output.find("ready"), std::string::npos) << output;
  }
  EXPECT_FALSE(std::filesystem::exists(spool));  // nothing started
}

// --print-fingerprints reads only the pipeline: a copy of the shipped configuration, without
// the QoS file beside it, prints them (it was refused for the missing qos/clearcert.xml).
TEST(EvaluatorProcess, FingerprintsPrintFromACopyOfTheConfigAlone) {
  TempDir dir;
  std::filesystem::copy_file(std::filesystem::path(CLEARCERT_SOURCE_DIR) / "deploy/evaluator.yaml",
                             dir.path / "evaluator.yaml");
  const auto [status, output] =
      run_evaluator(dir, {"--config", (dir.path / "evaluator.yaml").string(),
                          "--print-fingerprints", "0123456789abcdef"});
  EXPECT_EQ(status, 0) << output;
  EXPECT_NE(output.find("nominal "), std::string::npos) << output;
  EXPECT_NE(output.find("cvar0.30 "), std::string::npos) << output;
}

// A calibration service that hangs: the kernel completes the TCP handshake on a listening
// socket that never accepts, so every call waits out its deadline (10 s for SubmitResiduals).
class SilentListener {
 public:
  SilentListener() : fd_(socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t n = sizeof a;
    if (fd_ < 0 || bind(fd_, reinterpret_cast<sockaddr*>(&a), n) != 0 || listen(fd_, 16) != 0 ||
        getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &n) != 0) {
      throw std::runtime_error("cannot listen on 127.0.0.1");
    }
    port_ = ntohs(a.sin_port);
  }
  ~SilentListener() { close(fd_); }
  int port() const { return port_; }

 private:
  int fd_;
  int port_ = 0;
};

// A second SIGTERM during a slow shutdown (a shipment in flight to a hung service) exits at
// once; the residuals it was shipping stay in the spool, unshipped, for the next start.
TEST(EvaluatorProcess, ASecondSignalEndsASlowShutdownAndTheSpoolKeepsTheResiduals) {
  TempDir dir;
  SilentListener hung;
  const EvaluatorConfig config = testing::test_config(dir.path, hung.port());
  Process evaluator = start_evaluator(dir, config, "evaluator.log");
  ASSERT_EQ(spool_one_window(config, 13), 3u);  // and the shipper waits on the hung service
  ::kill(evaluator.pid(), SIGTERM);
  // The first half of the shutdown is done (every outcome spooled); the shipper still waits.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (text_of(dir.path / "evaluator.log").find("evaluator: stopping") == std::string::npos &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ::kill(evaluator.pid(), SIGTERM);
  EXPECT_EQ(evaluator.wait(), 128 + SIGTERM);
  EXPECT_NE(text_of(dir.path / "evaluator.log").find("second signal: exiting now"),
            std::string::npos);
  ResidualSpool spool(config.spool.path);
  EXPECT_EQ(spool.unshipped_count(), 3u);
  EXPECT_EQ(spool.shipped_count(), 0u);
}

TEST(EvaluatorProcess, CertificatesAcrossProcessesEqualTheCoreLibrarys) {
  TempDir dir;
  const EvaluatorConfig config = testing::test_config(dir.path);
  Process evaluator = start_evaluator(dir, config, "evaluator.log");
  Planner planner(testing::test_dds_settings());
  ASSERT_TRUE(planner.wait_matched());

  const QueryData q = synthetic_query(11);
  planner.publish(to_message(q));
  const auto certificates = planner.certificates(3);
  ASSERT_EQ(certificates.size(), 3u);
  const auto pipelines = make_pipelines(q.planner, config.pipeline);
  for (const auto& c : certificates) {
    const Pipeline* p = nullptr;
    for (const auto& candidate : pipelines) {
      if (candidate.statistic_name == c.statistic()) p = &candidate;
    }
    ASSERT_NE(p, nullptr) << c.statistic();
    const QueryEvaluation expected = evaluate_query(testing::problem_of(q), p->settings);
    EXPECT_EQ(c.fingerprint(), p->fingerprint);
    EXPECT_EQ(c.selected_index(), expected.selection.index);
    EXPECT_EQ(c.plan_time_margins(), expected.plan_time_margins);
    EXPECT_EQ(c.status(), v2::NO_CALIBRATION);
    EXPECT_FALSE(c.certified());
  }
}

TEST(EvaluatorProcess, KilledBetweenOutcomeAndShipmentDeliversTheResidualOnce) {
  TempDir dir;
  // Take a port for the calibration service, then leave it down.
  auto server = std::make_unique<CalibrationService>(dir.path / "calibration.sqlite");
  const int port = server->port();
  server->stop();
  server.reset();
  EvaluatorConfig config = testing::test_config(dir.path, port);
  {
    Process evaluator = start_evaluator(dir, config, "evaluator-1.log");
    // The residuals are spooled (durably) but cannot be shipped: kill -9 right there.
    ASSERT_EQ(spool_one_window(config, 12), 3u);
    evaluator.kill_hard();
  }

  server = std::make_unique<CalibrationService>(dir.path / "calibration.sqlite", port);
  Process evaluator = start_evaluator(dir, config, "evaluator-2.log");
  ResidualSpool spool(config.spool.path);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (spool.shipped_count() < 3 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(spool.shipped_count(), 3u);
  EXPECT_EQ(spool.unshipped_count(), 0u);
  auto op = server->operator_client();
  for (const Pipeline& p : make_pipelines(synthetic_planner({6, 21, 4, 16}), config.pipeline)) {
    const auto v =
        op.freeze_version({p.fingerprint, p.statistic_name, {0.1}, calibration::AllSessions{}, ""});
    EXPECT_EQ(v.n, 1u) << p.statistic_name;
    EXPECT_EQ(v.windows, 1u) << p.statistic_name;  // delivered once
  }
}

}  // namespace
}  // namespace clearcert::evaluator
