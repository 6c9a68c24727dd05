// Which store a configured `database` names: a "postgresql://" or "postgres://" URI opens the
// PostgreSQL store (postgres_store.hpp), anything else is the path of a SQLite database file
// (sqlite_store.hpp). The server opens its store here and nowhere else.
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "clearcert/calibration/store.hpp"

namespace clearcert::calibration {

struct StoreOptions {
  std::string password_file;       // PostgreSQL only: a libpq password file; empty: libpq's lookup
  int connections = 4;             // PostgreSQL only: pooled connections
  bool wait_for_database = false;  // PostgreSQL only: open while the server is down (a replica)
};

bool is_postgres_uri(std::string_view database);

// Opens and migrates the store `database` names. Throws StoreError.
std::unique_ptr<ResidualStore> open_store(const std::string& database,
                                          const StoreOptions& options = {});

// `database` fit for logs and messages: a URI rebuilt without any password, a path as is.
std::string describe_database(const std::string& database);

// True when `database` is a PostgreSQL URI that carries a password itself.
bool database_uri_has_password(const std::string& database);

}  // namespace clearcert::calibration
