#include "clearcert/calibration/config.hpp"

#include <openssl/evp.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "clearcert/calibration/address_list.hpp"
#include "clearcert/calibration/open_store.hpp"
#include "clearcert/calibration/validation.hpp"
#include "clearcert/config/yaml_section.hpp"
#include "clearcert/error.hpp"

namespace clearcert::calibration {
namespace {

using config::present;
using config::YamlSection;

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

std::vector<TokenEntry> read_tokens(const YAML::Node& tokens) {
  std::vector<TokenEntry> out;
  if (!present(tokens)) return out;
  require(tokens.IsSequence(), "tokens", "must be a list");
  std::map<std::string, std::size_t> hashes, names;
  for (std::size_t i = 0; i < tokens.size(); ++i) {
    const std::string at = "tokens[" + std::to_string(i) + "]";
    YamlSection entry(tokens[i], at);
    TokenEntry t;
    entry.read("name", t.name);
    std::string role;
    entry.read("role", role);
    require(role == "vehicle" || role == "operator", at + ".role",
            "must be \"vehicle\" or \"operator\"");
    t.role = role == "operator" ? Role::kOperator : Role::kVehicle;
    entry.read("sha256", t.sha256);
    require(is_sha256_hex(t.sha256), at + ".sha256",
            "must be the SHA-256 of the token in 64 lowercase hex digits");
    entry.finish();
    // One token, one role: with two entries the first would win unseen.
    const auto [hash, new_hash] = hashes.emplace(t.sha256, i);
    require(new_hash, at + ".sha256", "is also tokens[" + std::to_string(hash->second) + "]'s");
    if (!t.name.empty()) {
      const auto [name, new_name] = names.emplace(t.name, i);
      require(new_name, at + ".name",
              "\"" + t.name + "\" is also tokens[" + std::to_string(name->second) +
                  "]'s: the logs name a caller by it");
    }
    out.push_back(std::move(t));
  }
  return out;
}

void read_monitor(YamlSection m, MonitorConfig& mc) {
  const YAML::Node aliases = m.lookup("aliases");
  if (present(aliases)) {
    require(aliases.IsSequence(), "monitor.aliases", "must be a list of alias names");
    for (std::size_t i = 0; i < aliases.size(); ++i) {
      const std::string at = "monitor.aliases[" + std::to_string(i) + "]";
      require(aliases[i].IsScalar(), at, "must be an alias name");
      mc.aliases.push_back(aliases[i].Scalar());
      validate_alias(mc.aliases.back(), at, /*allow_latest=*/false);
    }
  }
  m.read("delta", mc.delta);
  require(mc.delta > 0 && mc.delta < 1, "monitor.delta", "must be in (0, 1)");
  m.read("jump_rate", mc.jump_rate);
  require(mc.jump_rate > 0 && mc.jump_rate < 1, "monitor.jump_rate", "must be in (0, 1)");
  m.read("rho", mc.rho);
  require(std::isfinite(mc.rho) && mc.rho >= 0, "monitor.rho", "must be finite and >= 0");
  m.read("quiet_seconds", mc.quiet_seconds);
  require(std::isfinite(mc.quiet_seconds) && mc.quiet_seconds >= 0 && mc.quiet_seconds <= 86'400,
          "monitor.quiet_seconds", "must be in [0, 86400]");
  m.read("interval_seconds", mc.interval_seconds);
  require(std::isfinite(mc.interval_seconds) && mc.interval_seconds >= 0.01 &&
              mc.interval_seconds <= 3600,
          "monitor.interval_seconds", "must be in [0.01, 3600]");
  m.read("canary_sessions", mc.canary_sessions);
  require(mc.canary_sessions <= 1'000'000, "monitor.canary_sessions", "must be at most 1000000");
  require(mc.canary_sessions == 0 ||
              std::find(mc.aliases.begin(), mc.aliases.end(), "canary") == mc.aliases.end(),
          "monitor.canary_sessions",
          "must be 0 while alias canary is monitored (an alarm would move what it follows)");
  m.finish();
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
  const YAML::Node root = config::load_yaml_file(path);
  const std::filesystem::path base = std::filesystem::absolute(path).parent_path();
  YamlSection top(root, "");
  ServerConfig c;
  top.read("listen", c.listen);
  check_listen_address(c.listen, "listen", /*allow_unix=*/true);
  top.read("metrics_listen", c.metrics_listen);
  if (!c.metrics_listen.empty())
    check_listen_address(c.metrics_listen, "metrics_listen", /*allow_unix=*/false);
  std::string database;
  top.read("database", database);
  require(!database.empty(), "database", "must be set");
  // A URI is not a path: resolving it against the config's directory would mangle it.
  c.database =
      is_postgres_uri(database) ? std::filesystem::path(database) : resolve(base, database);
  require(!database_uri_has_password(database), "database",
          "a PostgreSQL URI must not hold a password; use database_password_file");
  top.read_path("database_password_file", c.database_password_file, base);
  require(c.database_password_file.empty() || is_postgres_uri(database), "database_password_file",
          "is for a PostgreSQL database (a postgresql:// URI)");
  if (present(top.lookup("database_connections"))) {
    require(is_postgres_uri(database), "database_connections",
            "is for a PostgreSQL database (a postgresql:// URI)");
    top.read("database_connections", c.database_connections);
    require(c.database_connections >= 1 && c.database_connections <= 1000, "database_connections",
            "must be a whole number in [1, 1000]");
  }
  top.read("ingest_workers", c.ingest_workers);
  require(c.ingest_workers >= 1 && c.ingest_workers <= 1024, "ingest_workers",
          "must be a whole number in [1, 1024]");
  top.read("insecure", c.insecure);
  YamlSection tls = top.section("tls");
  tls.read_path("certificate", c.tls_certificate, base);
  tls.read_path("key", c.tls_key, base);
  tls.finish();
  if (!c.insecure) {
    require(!c.tls_certificate.empty(), "tls.certificate",
            "must be set unless insecure: true (local development only)");
    require(!c.tls_key.empty(), "tls.key", "must be set unless insecure: true");
  }
  c.tokens = read_tokens(top.lookup("tokens"));
  YamlSection limits = top.section("limits");
  limits.read("max_message_bytes", c.max_message_bytes);
  limits.read("max_batch_records", c.max_batch_records);
  limits.finish();
  require(c.max_message_bytes >= 1024 && c.max_message_bytes <= (1u << 30),
          "limits.max_message_bytes", "must be in [1 KiB, 1 GiB]");
  require(c.max_batch_records >= 1, "limits.max_batch_records", "must be at least 1");
  top.read("retention_days", c.retention_days);
  require(c.retention_days >= 0 && c.retention_days <= 36'500, "retention_days",
          "must be a whole number of days in [0, 36500] (0 keeps every window)");
  read_monitor(top.section("monitor"), c.monitor);
  YamlSection log = top.section("log");
  log.read("level", c.log_level);
  log.finish();
  config::validate_log_level(c.log_level, "log.level");
  top.finish();
  return c;
}

}  // namespace clearcert::calibration
