// Online backup (SQLite's backup API) of a live database under ingest: the copy is a
// consistent snapshot — integrity_check ok, whole batches only — and serves as a restore.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <atomic>
#include <fstream>
#include <thread>

#include "clearcert/calibration/sqlite_store.hpp"
#include "clearcert/error.hpp"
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

TEST(CalibrationBackup, ABackupOfWhatIsNotAStoreIsAnErrorAndWritesNothing) {
  TempDir dir;
  const auto copy = dir.path() / "backup.db";
  const auto error_of = [&](const std::filesystem::path& database) {
    try {
      backup_sqlite_database(database, copy);
    } catch (const InvalidArgument& e) {
      EXPECT_EQ(e.field(), "database");
      return e.reason();
    }
    return std::string("backed up");
  };
  // A misspelled path was created empty and its empty backup reported as done.
  const auto missing = dir.path() / "calibraton.db";
  EXPECT_EQ(error_of(missing), missing.string() + " does not exist: nothing to back up");
  EXPECT_FALSE(std::filesystem::exists(missing));
  const auto other = dir.path() / "other.db";
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(other.c_str(), &h), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(h, "CREATE TABLE t (x)", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(h);
  EXPECT_EQ(error_of(other), other.string() + " is not a calibration store");
  const auto text = dir.path() / "text.db";
  std::ofstream(text) << "hello\n";  // SQLite: "file is not a database", exit 1 before
  EXPECT_EQ(error_of(text), text.string() + " is not a calibration store");
  EXPECT_FALSE(std::filesystem::exists(copy));
  EXPECT_FALSE(std::filesystem::exists(copy.string() + ".partial"));
}

}  // namespace
}  // namespace clearcert::calibration::testing
