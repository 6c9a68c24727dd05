// Configuration of clearcert-calibration (deploy/calibration.yaml documents every key).
// Relative paths are resolved against the directory of the configuration file.
#pragma once

#include <cstddef>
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

struct ServerConfig {
  std::string listen = "127.0.0.1:50051";  // port 0: an ephemeral port (see CalibrationServer)
  // A SQLite file path, or a "postgresql://" / "postgres://" URI (open_store.hpp) kept as is.
  std::filesystem::path database;
  // PostgreSQL only: a libpq password file (~/.pgpass format); a URI may not hold a password.
  std::filesystem::path database_password_file;
  bool insecure = false;  // plaintext, local development only
  std::filesystem::path tls_certificate;
  std::filesystem::path tls_key;
  std::vector<TokenEntry> tokens;
  std::size_t max_message_bytes = 8u << 20;
  std::size_t max_batch_records = 10'000;
  // Raw windows of a session are deleted this many days after the UTC day it was first stored
  // on (docs/calibration-service.md, "Retention"); 0 keeps them forever.
  int retention_days = 0;
  std::string log_level = "info";
  // HOST:PORT of the Prometheus /metrics endpoint (port 0: ephemeral); empty: no endpoint.
  std::string metrics_listen;
};

// Throws clearcert::InvalidArgument naming the key (e.g. "tokens[2].sha256").
ServerConfig load_config(const std::filesystem::path& path);

// SHA-256 of `token` in lowercase hex: what a config stores for it.
std::string token_hash(const std::string& token);

}  // namespace clearcert::calibration
