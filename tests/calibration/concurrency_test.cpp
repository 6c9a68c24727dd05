// 32 concurrent clients submit 100 000 residuals in all, with some resubmissions: exactly
// 100 000 rows, every acknowledgement counted once. A shutdown in the middle of ingest from
// more clients than the service has ingest workers: every acknowledged batch stored, each
// batch whole or not at all.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <thread>

#include "support.hpp"

namespace clearcert::calibration::testing {
namespace {

TEST(CalibrationConcurrency, ThirtyTwoClientsSubmitExactlyOneHundredThousandRows) {
  TestServer t;
  constexpr int kClients = 32;
  constexpr int kTotal = 100'000;
  constexpr int kBatch = 500;
  std::atomic<std::uint64_t> stored{0}, duplicates{0};
  std::atomic<int> failures{0};
  std::vector<std::thread> threads;
  for (int c = 0; c < kClients; ++c) {
    threads.emplace_back([&, c] {
      Client client = connect_insecure(t.server->port(), kVehicleToken);
      // Client c owns sessions c, c + 32, ...: 100 windows each, 1 000 sessions in all.
      std::vector<ResidualRecord> mine;
      for (int s = c; s < kTotal / 100; s += kClients) {
        const std::string prefix = std::to_string(s) + "c";  // GCC 12 warns on "c" + ...
        auto session = make_records("fleetfingerprint", "nominal", 1, 100,
                                    static_cast<std::uint64_t>(s), prefix);
        mine.insert(mine.end(), session.begin(), session.end());
      }
      try {
        for (std::size_t i = 0; i < mine.size(); i += kBatch) {
          const std::size_t n = std::min<std::size_t>(kBatch, mine.size() - i);
          const std::span<const ResidualRecord> batch(mine.data() + i, n);
          const SubmitResult r = client.submit_residuals(batch);
          stored += r.stored;
          duplicates += r.duplicates;
          if (i == 0) duplicates += client.submit_residuals(batch).duplicates;  // a retry
        }
      } catch (const RpcError& e) {
        ++failures;
        ADD_FAILURE() << e.what();
      }
    });
  }
  for (std::thread& th : threads) th.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_EQ(stored.load(), static_cast<std::uint64_t>(kTotal));
  EXPECT_EQ(t.rows(), kTotal);
  EXPECT_EQ(sql_int(t.config.database,
                    "SELECT count(*) FROM (SELECT DISTINCT fingerprint, statistic, session, "
                    "window_index FROM residuals)"),
            kTotal);
  EXPECT_GT(duplicates.load(), 0u);
}

TEST(CalibrationConcurrency, AShutdownUnderIngestKeepsEveryAcknowledgedBatchWhole) {
  TestServer t;
  constexpr int kClients = 24;  // more than the 16 ingest workers: some batches wait for one
  std::mutex mutex;
  std::set<std::string> acknowledged;  // batch prefixes "c<client>b<batch>-"
  std::atomic<int> calls{0};
  std::vector<std::thread> threads;
  for (int c = 0; c < kClients; ++c) {
    threads.emplace_back([&, c] {
      Client client = connect_insecure(t.server->port(), kVehicleToken);
      for (int b = 0;; ++b) {
        std::string prefix = "c";
        prefix.append(std::to_string(c)).append("b").append(std::to_string(b)).append("-");
        // 5 sessions of 100 windows: a batch is whole when all 500 of its rows are stored.
        const auto batch = make_records("fleetfingerprint", "nominal", 5, 100,
                                        static_cast<std::uint64_t>(b), prefix);
        try {
          ++calls;
          EXPECT_EQ(client.submit_residuals(batch).stored, 500u);
        } catch (const RpcError&) {
          return;  // the server has stopped
        }
        std::lock_guard lock(mutex);
        acknowledged.insert(prefix);
      }
    });
  }
  while (calls.load() < 4 * kClients) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  t.server->shutdown();
  for (std::thread& th : threads) th.join();

  EXPECT_GE(acknowledged.size(), static_cast<std::size_t>(2 * kClients));
  EXPECT_EQ(sql_int(t.config.database,
                    "SELECT count(*) FROM (SELECT substr(session, 1, instr(session, '-')) AS b, "
                    "count(*) AS n FROM residuals GROUP BY b HAVING n <> 500)"),
            0);  // no half batch
  std::int64_t missing = 0;
  for (const std::string& prefix : acknowledged) {
    missing += 500 - sql_int(t.config.database,
                             "SELECT count(*) FROM residuals WHERE session LIKE '" + prefix + "%'");
  }
  EXPECT_EQ(missing, 0);  // every acknowledged row is there
  // At most the batches in flight at the shutdown, one per client, beyond the acknowledged.
  EXPECT_LE(t.rows(), 500 * static_cast<std::int64_t>(acknowledged.size() + kClients));
}

}  // namespace
}  // namespace clearcert::calibration::testing
