// The embedded SQLite implementation of ResidualStore: one database file in WAL mode with
// synchronous=FULL (an acknowledged write is on disk), a busy timeout, prepared statements
// only, a schema version and a migrations table. One writer connection serializes writes;
// reads use a pool of their own connections and never block on writers; a thread of the
// store's checkpoints the WAL.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>

#include "clearcert/calibration/store.hpp"

namespace clearcert::calibration {

struct SqliteOptions {
  std::chrono::milliseconds busy_timeout{5000};
  // "Now" in Unix milliseconds for received_at and for the day a session is first stored on
  // (retention); empty: the system clock. Tests inject days this way instead of sleeping.
  std::function<std::int64_t()> clock_unix_ms = {};
  // WAL checkpoints (src/sqlite/checkpointer.hpp): a thread of the store's copies the WAL into
  // the database file each time commits have added this many pages ...
  int checkpoint_after_pages = 1000;
  // ... and a commit that leaves this many in the WAL checkpoints inline, so that it starts over.
  int checkpoint_inline_pages = 10'000;
};

// Opens (creating it if needed) and migrates the database. Throws StoreError.
std::unique_ptr<ResidualStore> open_sqlite_store(const std::filesystem::path& database,
                                                 const SqliteOptions& options = {});

// Copies a consistent snapshot of a live database to `destination` with SQLite's online backup
// API (writers may continue meanwhile). Throws StoreError.
void backup_sqlite_database(const std::filesystem::path& database,
                            const std::filesystem::path& destination);

// The schema version this build writes (the highest migration).
int sqlite_schema_version();

}  // namespace clearcert::calibration
