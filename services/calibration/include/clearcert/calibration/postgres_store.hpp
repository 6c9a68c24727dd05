// The PostgreSQL implementation of ResidualStore, for a fleet: several calibration servers
// serve one database. Same contract as the SQLite store (store.hpp): every call one transaction,
// synchronous_commit on (an acknowledged write is durable), idempotent first-write-wins appends,
// version numbers per fingerprint consecutive and unique under concurrent freezes, immutable
// versions, alias history. Versioned migrations in a schema_migrations table. Results equal the
// SQLite store's bit for bit, which is why a stored -0.0 reads back as 0.0 here too.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "clearcert/calibration/store.hpp"

namespace clearcert::calibration {

struct PostgresOptions {
  // A libpq password file (the format of ~/.pgpass); empty: libpq's own lookup (PGPASSFILE,
  // ~/.pgpass). A password never comes from the YAML or the URI in a config file.
  std::string password_file;
  int connections = 4;  // pooled connections (reads run in parallel; writes serialize in SQL)
  // When the server cannot be reached at open: false fails the open with StoreUnavailable;
  // true opens anyway (calls throw StoreUnavailable until the server is back, then the store
  // connects and migrates by itself). A server that answers but refuses (a password, a
  // database name) fails the open either way.
  bool wait_for_database = false;
  // "Now" in Unix milliseconds for received_at and the day of a new session (retention);
  // empty: the system clock. Tests inject days this way instead of sleeping.
  std::function<std::int64_t()> clock_unix_ms = {};
};

// Connects to `uri` (libpq syntax, "postgresql://user@host:port/db"), migrates the schema and
// returns the store. Throws StoreError naming the database (never the password) and the reason.
// subscribe_changes() LISTENs for the changes other processes make (postgres/listener.hpp).
std::unique_ptr<ResidualStore> open_postgres_store(const std::string& uri,
                                                   const PostgresOptions& options = {});

// The schema version this build writes (the highest migration).
int postgres_schema_version();

}  // namespace clearcert::calibration
