// Crash safety of the real clearcert-calibration binary, on SQLite and on PostgreSQL: kill -9 at
// random moments during ingest, restart, repeat. Every acknowledged batch must be there completely,
// an unacknowledged one completely or not at all (one transaction per RPC), no key twice, and
// SQLite's integrity_check must pass.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <functional>
#include <random>
#include <thread>

#include "clearcert/calibration/postgres_store.hpp"
#include "postgres_server.hpp"
#include "server_process.hpp"
#include "support.hpp"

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

// What the rounds sent: the batches a server acknowledged, and those in flight when it died.
struct Ingest {
  std::vector<int> acknowledged;  // batch numbers
  std::vector<int> unacknowledged;
};

// `kills` rounds of: start the real binary, ingest batches of one session each, SIGKILL it at a
// random moment once it has acknowledged something. A last round sends one more batch and stops
// the server cleanly with SIGTERM.
Ingest kill_during_ingest(const std::filesystem::path& config_file,
                          const std::filesystem::path& port_file, int kills) {
  std::mt19937 rng(20261213);
  std::uniform_int_distribution<int> delay_ms(0, 80);
  Ingest out;
  int next_batch = 0;
  for (int round = 0; round <= kills; ++round) {
    ServerProcess server(CLEARCERT_CALIBRATION_BINARY, config_file, port_file);
    if (round == kills) {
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
          out.acknowledged.push_back(b);
          ++acknowledged_this_round;
        } catch (const RpcError&) {
          out.unacknowledged.push_back(b);  // in flight when the server died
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
  return out;
}

// Every acknowledged batch whole, every other one whole or absent; returns the rows expected.
std::int64_t check_batches(const Ingest& ingest,
                           const std::function<std::int64_t(const std::string&)>& rows_of) {
  EXPECT_GE(ingest.acknowledged.size(), 5u) << "too little ingest to test anything";
  EXPECT_FALSE(ingest.unacknowledged.empty()) << "no kill landed during a call";
  std::int64_t expected = kBatch;  // the final batch
  for (int b : ingest.acknowledged) {
    EXPECT_EQ(rows_of(session_prefix(b) + "0000"), kBatch) << "acknowledged batch " << b;
    expected += kBatch;
  }
  for (int b : ingest.unacknowledged) {
    const std::int64_t n = rows_of(session_prefix(b) + "0000");
    EXPECT_TRUE(n == 0 || n == kBatch) << "batch " << b << " half stored: " << n;
    expected += n;
  }
  return expected;
}

TEST(CalibrationCrash, KilledServerKeepsEveryAcknowledgedResidualExactlyOnce) {
  TempDir dir;
  ServerConfig config = test_config(dir.path());
  const auto config_file = write_config(config, dir.path() / "calibration.yaml");
  const Ingest ingest = kill_during_ingest(config_file, dir.path() / "port", 12);

  const auto& db = config.database;
  EXPECT_EQ(sql_text(db, "PRAGMA integrity_check"), "ok");
  const std::int64_t expected = check_batches(ingest, [&](const std::string& session) {
    return sql_int(db, kCountSession + "'" + session + "'");
  });
  EXPECT_EQ(sql_int(db, "SELECT count(*) FROM residuals"), expected);
  EXPECT_EQ(sql_int(db,
                    "SELECT count(*) FROM (SELECT DISTINCT fingerprint, statistic, session, "
                    "window_index FROM residuals)"),
            expected);
}

// The same with the store on PostgreSQL: a replica killed during ingest (issue 10).
TEST(CalibrationCrash, KilledReplicaOnPostgresKeepsEveryAcknowledgedResidualExactlyOnce) {
  if (const auto why = PostgresServer::unavailable()) GTEST_SKIP() << *why;
  PostgresServer postgres;
  TempDir dir;
  ServerConfig config = test_config(dir.path());
  config.database = postgres.create_database("crash");
  const auto config_file = write_config(config, dir.path() / "calibration.yaml");
  const Ingest ingest = kill_during_ingest(config_file, dir.path() / "port", 6);

  const auto store = open_postgres_store(config.database.string());
  const auto rows_of = [&](const std::string& session) {
    return static_cast<std::int64_t>(
        store->list_windows("crashfingerprint", "nominal", SessionList{{session}}).windows.size());
  };
  const std::int64_t expected = check_batches(ingest, rows_of);
  // No key twice is the primary key's promise; the total checks that nothing else was stored.
  EXPECT_EQ(static_cast<std::int64_t>(
                store->list_windows("crashfingerprint", "nominal", AllSessions{}).windows.size()),
            expected);
}

}  // namespace
}  // namespace clearcert::calibration::testing
