// Moving a fleet from the embedded SQLite store to PostgreSQL: copies one SQLite store into a
// PostgreSQL database with every residual, version (number, quantiles, session set), alias and
// alias-history row as it was. `clearcert-calibration --config C --migrate-from OLD.db` runs it
// (docs/calibration-service.md, "Moving from SQLite to PostgreSQL").
//
// Contract:
//   - the source is read in one read transaction, so a live store (a server still writing, WAL)
//     is copied as one consistent snapshot; it is first opened as the server opens it, so a
//     schema newer than this build's is refused and an older one migrated;
//   - the target is migrated to this build's schema, then written in ONE transaction: all or
//     nothing, a failure at any point leaves it as it was;
//   - not idempotent, so it refuses (StoreError naming --migrate-from, nothing written) a target
//     that already holds anything of a fingerprint being copied; other fingerprints may be there;
//   - the target's version counters continue after the copied versions (next freeze: max + 1);
//   - throws clearcert::InvalidArgument("--migrate-from", ...) for a source that is missing or
//     is not a readable calibration store, or a target that is not a PostgreSQL URI, and
//     StoreError for everything else.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "clearcert/calibration/open_store.hpp"

namespace clearcert::calibration {

// Rows copied, per table of the PostgreSQL schema.
struct MigrationReport {
  std::uint64_t fingerprints = 0;
  std::uint64_t residuals = 0;
  std::uint64_t versions = 0;
  std::uint64_t version_quantiles = 0;
  std::uint64_t version_sessions = 0;  // session sets, one per version
  std::uint64_t set_sessions = 0;      // sessions in them, all sets together
  std::uint64_t version_counters = 0;
  std::uint64_t aliases = 0;
  std::uint64_t alias_history = 0;
  std::uint64_t monitors = 0;
  std::uint64_t monitor_units = 0;
  double seconds = 0;  // wall time of the whole copy
};

MigrationReport migrate_sqlite_to_postgres(const std::filesystem::path& sqlite,
                                           const std::string& uri, const StoreOptions& options);

// One "table rows" line per table, then the time and the rate of residuals.
std::string describe(const MigrationReport& report);

}  // namespace clearcert::calibration
