#include "clearcert/calibration/config.hpp"

#include <openssl/evp.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>

#include "clearcert/calibration/address_list.hpp"
#include "clearcert/calibration/open_store.hpp"
#include "clearcert/error.hpp"
#include "validation.hpp"

namespace clearcert::calibration {
namespace {

template <typename T>
T read(const YAML::Node& node, const std::string& field, T fallback) {
  if (!node) return fallback;
  try {
    return node.as<T>();
  } catch (const YAML::Exception& e) {
    throw InvalidArgument(field, "cannot read: " + std::string(e.what()));
  }
}

std::filesystem::path resolve(const std::filesystem::path& base, const std::string& value) {
  if (value.empty()) return {};
  const std::filesystem::path p(value);
  return p.is_absolute() ? p : base / p;
}

bool is_sha256_hex(const std::string& s) {
  return s.size() == 64 && std::all_of(s.begin(), s.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
         });
}

}  // namespace

std::string token_hash(const std::string& token) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_Digest(token.data(), token.size(), digest, &length, EVP_sha256(), nullptr);
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (unsigned int i = 0; i < length; ++i) {
    out += kHex[digest[i] >> 4];
    out += kHex[digest[i] & 15];
  }
  return out;
}

ServerConfig load_config(const std::filesystem::path& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path.string());
  } catch (const YAML::Exception& e) {
    throw InvalidArgument("config", path.string() + ": " + e.what());
  }
  const std::filesystem::path base = std::filesystem::absolute(path).parent_path();
  ServerConfig c;
  c.listen = read<std::string>(root["listen"], "listen", c.listen);
  check_listen_address(c.listen, "listen", /*allow_unix=*/true);
  c.metrics_listen = read<std::string>(root["metrics_listen"], "metrics_listen", "");
  if (!c.metrics_listen.empty())
    check_listen_address(c.metrics_listen, "metrics_listen", /*allow_unix=*/false);
  const std::string database = read<std::string>(root["database"], "database", "");
  require(!database.empty(), "database", "must be set");
  // A URI is not a path: resolving it against the config's directory would mangle it.
  c.database =
      is_postgres_uri(database) ? std::filesystem::path(database) : resolve(base, database);
  require(!database_uri_has_password(database), "database",
          "a PostgreSQL URI must not hold a password; use database_password_file");
  c.database_password_file = resolve(
      base, read<std::string>(root["database_password_file"], "database_password_file", ""));
  require(c.database_password_file.empty() || is_postgres_uri(database), "database_password_file",
          "is for a PostgreSQL database (a postgresql:// URI)");
  if (root["database_connections"]) {
    require(is_postgres_uri(database), "database_connections",
            "is for a PostgreSQL database (a postgresql:// URI)");
    c.database_connections =
        read<int>(root["database_connections"], "database_connections", c.database_connections);
    require(c.database_connections >= 1 && c.database_connections <= 1000, "database_connections",
            "must be a whole number in [1, 1000]");
  }
  c.ingest_workers = read<int>(root["ingest_workers"], "ingest_workers", c.ingest_workers);
  require(c.ingest_workers >= 1 && c.ingest_workers <= 1024, "ingest_workers",
          "must be a whole number in [1, 1024]");
  c.insecure = read<bool>(root["insecure"], "insecure", false);
  if (const YAML::Node tls = root["tls"]) {
    c.tls_certificate = resolve(base, read<std::string>(tls["certificate"], "tls.certificate", ""));
    c.tls_key = resolve(base, read<std::string>(tls["key"], "tls.key", ""));
  }
  if (!c.insecure) {
    require(!c.tls_certificate.empty(), "tls.certificate",
            "must be set unless insecure: true (local development only)");
    require(!c.tls_key.empty(), "tls.key", "must be set unless insecure: true");
  }
  if (const YAML::Node tokens = root["tokens"]) {
    require(tokens.IsSequence(), "tokens", "must be a list");
    for (std::size_t i = 0; i < tokens.size(); ++i) {
      const std::string at = "tokens[" + std::to_string(i) + "]";
      TokenEntry t;
      t.name = read<std::string>(tokens[i]["name"], at + ".name", "");
      const std::string role = read<std::string>(tokens[i]["role"], at + ".role", "");
      require(role == "vehicle" || role == "operator", at + ".role",
              "must be \"vehicle\" or \"operator\"");
      t.role = role == "operator" ? Role::kOperator : Role::kVehicle;
      t.sha256 = read<std::string>(tokens[i]["sha256"], at + ".sha256", "");
      require(is_sha256_hex(t.sha256), at + ".sha256",
              "must be the SHA-256 of the token in 64 lowercase hex digits");
      c.tokens.push_back(std::move(t));
    }
  }
  if (const YAML::Node limits = root["limits"]) {
    c.max_message_bytes = read<std::size_t>(limits["max_message_bytes"], "limits.max_message_bytes",
                                            c.max_message_bytes);
    c.max_batch_records = read<std::size_t>(limits["max_batch_records"], "limits.max_batch_records",
                                            c.max_batch_records);
  }
  require(c.max_message_bytes >= 1024 && c.max_message_bytes <= (1u << 30),
          "limits.max_message_bytes", "must be in [1 KiB, 1 GiB]");
  require(c.max_batch_records >= 1, "limits.max_batch_records", "must be at least 1");
  c.retention_days = read<int>(root["retention_days"], "retention_days", c.retention_days);
  require(c.retention_days >= 0 && c.retention_days <= 36'500, "retention_days",
          "must be a whole number of days in [0, 36500] (0 keeps every window)");
  if (const YAML::Node m = root["monitor"]) {
    MonitorConfig& mc = c.monitor;
    if (const YAML::Node aliases = m["aliases"]) {
      require(aliases.IsSequence(), "monitor.aliases", "must be a list of alias names");
      for (std::size_t i = 0; i < aliases.size(); ++i) {
        const std::string at = "monitor.aliases[" + std::to_string(i) + "]";
        mc.aliases.push_back(read<std::string>(aliases[i], at, ""));
        validate_alias(mc.aliases.back(), at, /*allow_latest=*/false);
      }
    }
    mc.delta = read<double>(m["delta"], "monitor.delta", mc.delta);
    require(mc.delta > 0 && mc.delta < 1, "monitor.delta", "must be in (0, 1)");
    mc.jump_rate = read<double>(m["jump_rate"], "monitor.jump_rate", mc.jump_rate);
    require(mc.jump_rate > 0 && mc.jump_rate < 1, "monitor.jump_rate", "must be in (0, 1)");
    mc.rho = read<double>(m["rho"], "monitor.rho", mc.rho);
    require(std::isfinite(mc.rho) && mc.rho >= 0, "monitor.rho", "must be finite and >= 0");
    mc.quiet_seconds = read<double>(m["quiet_seconds"], "monitor.quiet_seconds", mc.quiet_seconds);
    require(std::isfinite(mc.quiet_seconds) && mc.quiet_seconds >= 0 &&
                mc.quiet_seconds <= 86'400,
            "monitor.quiet_seconds", "must be in [0, 86400]");
    mc.interval_seconds =
        read<double>(m["interval_seconds"], "monitor.interval_seconds", mc.interval_seconds);
    require(std::isfinite(mc.interval_seconds) && mc.interval_seconds >= 0.01 &&
                mc.interval_seconds <= 3600,
            "monitor.interval_seconds", "must be in [0.01, 3600]");
    mc.canary_sessions =
        read<std::uint64_t>(m["canary_sessions"], "monitor.canary_sessions", mc.canary_sessions);
    require(mc.canary_sessions <= 1'000'000, "monitor.canary_sessions",
            "must be at most 1000000");
    require(mc.canary_sessions == 0 ||
                std::find(mc.aliases.begin(), mc.aliases.end(), "canary") == mc.aliases.end(),
            "monitor.canary_sessions",
            "must be 0 while alias canary is monitored (an alarm would move what it follows)");
  }
  if (const YAML::Node log = root["log"])
    c.log_level = read<std::string>(log["level"], "log.level", c.log_level);
  return c;
}

}  // namespace clearcert::calibration
