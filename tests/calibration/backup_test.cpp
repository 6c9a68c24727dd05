// Online backup (SQLite's backup API) of a live database under ingest: the copy is a
// consistent snapshot — integrity_check ok, whole batches only — and serves as a restore.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "clearcert/calibration/sqlite_store.hpp"
#include "support.hpp"

namespace clearcert::calibration::testing {
namespace {

TEST(CalibrationBackup, OnlineBackupUnderIngestIsAConsistentRestorableSnapshot) {
  TestServer t;
  constexpr int kBatch = 100;
  t.vehicle.submit_residuals(make_records("backupfingerpr01", "nominal", 1, kBatch, 0, "first"));
  std::atomic<bool> stop{false};
  std::thread ingest([&] {
    for (int b = 0; !stop; ++b) {
      std::string prefix = std::to_string(b);
      prefix += "x";
      t.vehicle.submit_residuals(make_records("backupfingerpr01", "nominal", 1, kBatch, 1, prefix));
    }
  });
  const auto copy = t.dir.path() / "backup.db";
  backup_sqlite_database(t.config.database, copy);
  stop = true;
  ingest.join();
  EXPECT_EQ(sql_text(copy, "PRAGMA integrity_check"), "ok");
  const std::int64_t rows = sql_int(copy, "SELECT count(*) FROM residuals");
  EXPECT_GE(rows, kBatch);
  EXPECT_EQ(rows % kBatch, 0) << "a batch was half copied";
  EXPECT_EQ(sql_int(copy, "SELECT max(version) FROM schema_migrations"), sqlite_schema_version());

  // Restore: a server on the copy serves what the copy holds.
  ServerConfig restored = t.config;
  restored.database = copy;
  CalibrationServer server(restored);
  Client op = connect_insecure(server.port(), kOperatorToken);
  const VersionInfo v =
      op.freeze_version({"backupfingerpr01", "nominal", {0.1}, AllSessions{}, ""});
  EXPECT_EQ(v.windows, static_cast<std::uint64_t>(rows));
}

}  // namespace
}  // namespace clearcert::calibration::testing
