// 32 concurrent clients submit 100 000 residuals in all, with some resubmissions: exactly
// 100 000 rows, every acknowledgement counted once.
#include <gtest/gtest.h>

#include <atomic>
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

}  // namespace
}  // namespace clearcert::calibration::testing
