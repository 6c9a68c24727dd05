// Configuration of clearcert-calibration (deploy/calibration.yaml documents every key).
// Relative paths are resolved against the directory of the configuration file.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace clearcert::calibration {

enum class Role { kVehicle, kOperator };

// A bearer token, stored only as the SHA-256 of the token (64 lowercase hex digits).
struct TokenEntry {
  std::string name;  // who holds it, for logs
  Role role = Role::kVehicle;
  std::string sha256;
};

// The coverage monitor and its drift alarm (docs/calibration-service.md, "Coverage monitor").
struct MonitorConfig {
  std::vector<std::string> aliases;  // followed on every fingerprint; empty: no monitor
  double delta = 0.01;       // alarm when the test martingale reaches 1/δ; δ ∈ (0, 1)
  double jump_rate = 0.01;   // the Simple Jumper's J ∈ (0, 1)
  double rho = 0;            // certification margin ρ ≥ 0 of the certificate-rate counts
  double quiet_seconds = 60;    // a session is a unit once no window came for this long
  double interval_seconds = 5;  // between passes
  // On an alarm, freeze a candidate version from the latest this-many monitored sessions and
  // point alias `canary` at it; 0: never.
  std::uint64_t canary_sessions = 0;
};

struct ServerConfig {
  std::string listen = "127.0.0.1:50051";  // port 0: an ephemeral port (see CalibrationServer)
  // A SQLite file path, or a "postgresql://" / "postgres://" URI (open_store.hpp) kept as is.
  std::filesystem::path database;
  // PostgreSQL only: a libpq password file (~/.pgpass format); a URI may not hold a password.
  std::filesystem::path database_password_file;
  // PostgreSQL only: the connections this server keeps to the database (its calls share them;
  // the change listener holds one more).
  int database_connections = 4;
  bool insecure = false;  // plaintext, local development only
  std::filesystem::path tls_certificate;
  std::filesystem::path tls_key;
  std::vector<TokenEntry> tokens;
  std::size_t max_message_bytes = 8u << 20;
  std::size_t max_batch_records = 10'000;
  // SubmitResiduals batches stored at once; the others wait, parsed (docs/calibration-service.md).
  // On PostgreSQL, more workers than database_connections only wait for a connection.
  int ingest_workers = 16;
  // Raw windows of a session are deleted this many days after the UTC day it was first stored
  // on (docs/calibration-service.md, "Retention"); 0 keeps them forever.
  int retention_days = 0;
  std::string log_level = "info";
  // HOST:PORT of the Prometheus /metrics endpoint (port 0: ephemeral); empty: no endpoint.
  std::string metrics_listen;
  MonitorConfig monitor;
};

// Throws clearcert::InvalidArgument naming the key (e.g. "tokens[2].sha256").
ServerConfig load_config(const std::filesystem::path& path);

// SHA-256 of `token` in lowercase hex: what a config stores for it.
std::string token_hash(const std::string& token);

}  // namespace clearcert::calibration
