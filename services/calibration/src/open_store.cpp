#include "clearcert/calibration/open_store.hpp"

#include <filesystem>

#include "clearcert/calibration/postgres_store.hpp"
#include "clearcert/calibration/sqlite_store.hpp"
#include "clearcert/error.hpp"
#include "postgres/connection.hpp"

namespace clearcert::calibration {

bool is_postgres_uri(std::string_view database) {
  return database.starts_with("postgresql://") || database.starts_with("postgres://");
}

std::unique_ptr<ResidualStore> open_store(const std::string& database,
                                          const StoreOptions& options) {
  if (is_postgres_uri(database)) {
    PostgresOptions postgres;
    postgres.password_file = options.password_file;
    postgres.connections = options.connections;
    postgres.wait_for_database = options.wait_for_database;
    return open_postgres_store(database, postgres);
  }
  // SQLite says only "unable to open database file" (the shipped config's /var/lib/clearcert
  // does not exist until the systemd unit's StateDirectory makes it).
  const std::filesystem::path directory =
      std::filesystem::absolute(std::filesystem::path(database)).parent_path();
  require(std::filesystem::is_directory(directory), "database",
          "the directory " + directory.string() + " of " + database + " does not exist");
  return open_sqlite_store(database);
}

std::string describe_database(const std::string& database) {
  return is_postgres_uri(database) ? postgres::redacted_uri(database) : database;
}

bool database_uri_has_password(const std::string& database) {
  return is_postgres_uri(database) && postgres::uri_has_password(database);
}

}  // namespace clearcert::calibration
