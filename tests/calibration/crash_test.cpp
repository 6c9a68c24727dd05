// Crash safety of the real clearcert-calibration binary: kill -9 at random moments during
// ingest, restart, repeat. Every acknowledged batch must be there completely, an unacknowledged
// one completely or not at all (one transaction per RPC), no key twice, and SQLite's
// integrity_check must pass.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <random>
#include <thread>

#include "support.hpp"

extern char** environ;

namespace clearcert::calibration::testing {
namespace {

constexpr int kBatch = 200;  // windows per batch, all of one session "bN"

std::string session_prefix(int batch) {
  std::string p = std::to_string(batch);
  p += "b";
  return p;
}

// Through the primary key (fingerprint, statistic, session, ...), not a scan.
const std::string kCountSession =
    "SELECT count(*) FROM residuals WHERE fingerprint = 'crashfingerprint' AND "
    "statistic = 'nominal' AND session = ";

class ServerProcess {
 public:
  ServerProcess(const std::filesystem::path& config, const std::filesystem::path& port_file)
      : port_file_(port_file) {
    std::filesystem::remove(port_file_);
    const std::string binary = CLEARCERT_CALIBRATION_BINARY;
    std::vector<std::string> args = {binary, "--config", config.string(), "--port-file",
                                     port_file_.string()};
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, binary.c_str(), nullptr, nullptr, argv.data(), environ) != 0) {
      throw std::runtime_error("cannot spawn " + binary);
    }
  }
  // Waits for the port file (written once the server listens).
  int port() {
    for (int i = 0; i < 1000; ++i) {
      std::ifstream in(port_file_);
      int port = 0;
      if (in >> port && port > 0) return port;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    throw std::runtime_error("server did not start");
  }
  // Sends `signal` and reaps the process; returns its wait status.
  int stop(int signal) {
    kill(pid_, signal);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    return status;
  }
  ~ServerProcess() {
    if (pid_ > 0) stop(SIGKILL);
  }

 private:
  std::filesystem::path port_file_;
  pid_t pid_ = -1;
};

TEST(CalibrationCrash, KilledServerKeepsEveryAcknowledgedResidualExactlyOnce) {
  TempDir dir;
  ServerConfig config = test_config(dir.path());
  const auto config_file = write_config(config, dir.path() / "calibration.yaml");
  const auto port_file = dir.path() / "port";
  std::mt19937 rng(20261213);
  std::uniform_int_distribution<int> delay_ms(0, 80);

  std::vector<int> acknowledged;  // batch numbers
  std::vector<int> unacknowledged;
  int next_batch = 0;
  constexpr int kKills = 12;
  for (int round = 0; round <= kKills; ++round) {
    ServerProcess server(config_file, port_file);
    if (round == kKills) {
      // Last round: a clean SIGTERM shutdown instead of a kill.
      {
        Client client = connect_insecure(server.port(), kVehicleToken);
        client.submit_residuals(make_records("crashfingerprint", "nominal", 1, kBatch, 0, "final"));
      }
      // Clients are gone first: gRPC's shutdown waits out its grace period for open channels.
      const int status = server.stop(SIGTERM);
      EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
      break;
    }
    Client client = connect_insecure(server.port(), kVehicleToken);
    std::atomic<bool> stop{false};
    std::atomic<int> acknowledged_this_round{0};
    std::thread ingest([&] {
      while (!stop) {
        const int b = next_batch++;
        const auto records = make_records("crashfingerprint", "nominal", 1, kBatch,
                                          static_cast<std::uint64_t>(b), session_prefix(b));
        try {
          client.submit_residuals(records);
          acknowledged.push_back(b);
          ++acknowledged_this_round;
        } catch (const RpcError&) {
          unacknowledged.push_back(b);  // in flight when the server died
          return;
        }
      }
    });
    // Kill during ingest: once this server has acknowledged something, at a random moment.
    for (int i = 0; i < 10'000 && acknowledged_this_round == 0; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(rng)));
    server.stop(SIGKILL);
    stop = true;
    ingest.join();
  }

  const auto& db = config.database;
  EXPECT_EQ(sql_text(db, "PRAGMA integrity_check"), "ok");
  ASSERT_GE(acknowledged.size(), 10u) << "too little ingest to test anything";
  EXPECT_FALSE(unacknowledged.empty()) << "no kill landed during a call";
  std::int64_t expected = kBatch;  // the final batch
  for (int b : acknowledged) {
    EXPECT_EQ(sql_int(db, kCountSession + "'" + session_prefix(b) + "0000'"), kBatch)
        << "acknowledged batch " << b;
    expected += kBatch;
  }
  for (int b : unacknowledged) {
    const std::int64_t n = sql_int(db, kCountSession + "'" + session_prefix(b) + "0000'");
    EXPECT_TRUE(n == 0 || n == kBatch) << "batch " << b << " half stored: " << n;
    expected += n;
  }
  EXPECT_EQ(sql_int(db, "SELECT count(*) FROM residuals"), expected);
  EXPECT_EQ(sql_int(db,
                    "SELECT count(*) FROM (SELECT DISTINCT fingerprint, statistic, session, "
                    "window_index FROM residuals)"),
            expected);
}

}  // namespace
}  // namespace clearcert::calibration::testing
