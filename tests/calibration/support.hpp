// Shared pieces of the calibration tests: a temporary directory, a real in-process server on
// 127.0.0.1 with an ephemeral port and a real SQLite file, clients with the test tokens,
// generated residual records and direct SQL reads of the database file.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "clearcert/calibration/client.hpp"
#include "clearcert/calibration/config.hpp"
#include "clearcert/calibration/server.hpp"

namespace clearcert::calibration::testing {

inline constexpr const char* kVehicleToken = "vehicle-secret-token";
inline constexpr const char* kOperatorToken = "operator-secret-token";

class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// Plaintext on 127.0.0.1:0, database in `dir`, the two test tokens.
ServerConfig test_config(const std::filesystem::path& dir);
// Writes `config` as YAML (for the real binary) and returns the file's path.
std::filesystem::path write_config(const ServerConfig& config, const std::filesystem::path& file);

Client connect_insecure(int port, const std::string& token);

// `sessions` sessions "<prefix>NNNN" of `windows` windows each, residuals spread in [-1, 1].
std::vector<ResidualRecord> make_records(const std::string& fingerprint,
                                         const std::string& statistic, int sessions, int windows,
                                         std::uint64_t seed, const std::string& prefix = "s");

std::string read_file(const std::filesystem::path& path);

// Runs `command` through the shell; returns its exit status (-1 if it did not exit) and what
// it printed on both streams.
std::pair<int, std::string> run_shell(const std::string& command);

// load_config of a file in `dir` holding `database`, `insecure: true` and then `extra` (YAML).
ServerConfig load_config_text(const TempDir& dir, const std::string& database,
                              const std::string& extra = "");

// Writes into `db` the store of the previous release (tests/calibration/data/schema_v1.sql:
// schema 1, 144 residuals, versions and an alias); throws when SQLite refuses it.
void write_previous_release_store(const std::filesystem::path& db);

// First column of the first row of `sql` on the database file, as an integer or text.
std::int64_t sql_int(const std::filesystem::path& db, const std::string& sql);
std::string sql_text(const std::filesystem::path& db, const std::string& sql);

// Statements that take a PostgreSQL store of this build's schema (6) back to schema 3 as
// migration 3 left it (windows by name in the table `residuals`, partitioned by day into
// residuals_<day>), so that a test can run the upgrades on a database of that schema with
// data in it.
const std::vector<std::string>& postgres_schema_3();

// Statements that take a SQLite store of this build's schema (6) back to schema 5: the tag
// lists on the summary rows become session_tags rows again.
const std::vector<std::string>& sqlite_schema_5();

// A running in-process server with its own database.
struct TestServer {
  TempDir dir;
  ServerConfig config = test_config(dir.path());
  std::unique_ptr<CalibrationServer> server = std::make_unique<CalibrationServer>(config);
  Client vehicle = connect_insecure(server->port(), kVehicleToken);
  Client op = connect_insecure(server->port(), kOperatorToken);
  std::int64_t rows() const { return sql_int(config.database, "SELECT count(*) FROM residuals"); }
  std::int64_t versions() const {
    return sql_int(config.database, "SELECT count(*) FROM versions");
  }
};

}  // namespace clearcert::calibration::testing
