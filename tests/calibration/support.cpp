#include "support.hpp"

#include <spdlog/spdlog.h>
#include <sqlite3.h>
#include <stdlib.h>

#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

namespace clearcert::calibration::testing {

TempDir::TempDir() {
  std::string pattern =
      (std::filesystem::temp_directory_path() / "clearcert-calib-XXXXXX").string();
  if (!mkdtemp(pattern.data())) throw std::runtime_error("mkdtemp failed");
  path_ = pattern;
}

TempDir::~TempDir() {
  std::error_code ignored;
  std::filesystem::remove_all(path_, ignored);
}

ServerConfig test_config(const std::filesystem::path& dir) {
  ServerConfig c;
  c.listen = "127.0.0.1:0";
  c.database = dir / "calibration.db";
  c.insecure = true;
  c.tokens = {{"test-vehicle", Role::kVehicle, token_hash(kVehicleToken)},
              {"test-operator", Role::kOperator, token_hash(kOperatorToken)}};
  c.log_level = "warn";
  spdlog::set_level(spdlog::level::warn);  // the in-process server logs through spdlog
  return c;
}

std::filesystem::path write_config(const ServerConfig& c, const std::filesystem::path& file) {
  std::ofstream out(file);
  out << "listen: \"" << c.listen << "\"\n"
      << "database: \"" << c.database.string() << "\"\n"
      << "insecure: " << (c.insecure ? "true" : "false") << "\n";
  if (!c.metrics_listen.empty()) out << "metrics_listen: \"" << c.metrics_listen << "\"\n";
  if (!c.insecure) {
    out << "tls:\n  certificate: \"" << c.tls_certificate.string() << "\"\n  key: \""
        << c.tls_key.string() << "\"\n";
  }
  out << "tokens:\n";
  for (const TokenEntry& t : c.tokens) {
    out << "  - name: " << t.name
        << "\n    role: " << (t.role == Role::kOperator ? "operator" : "vehicle")
        << "\n    sha256: " << t.sha256 << "\n";
  }
  if (!c.monitor.aliases.empty()) {
    out << "monitor:\n  aliases: [";
    for (std::size_t i = 0; i < c.monitor.aliases.size(); ++i) {
      out << (i > 0 ? ", " : "") << c.monitor.aliases[i];
    }
    out << "]\n  delta: " << c.monitor.delta << "\n  quiet_seconds: " << c.monitor.quiet_seconds
        << "\n  interval_seconds: " << c.monitor.interval_seconds
        << "\n  canary_sessions: " << c.monitor.canary_sessions << "\n";
  }
  out << "limits:\n  max_message_bytes: " << c.max_message_bytes
      << "\n  max_batch_records: " << c.max_batch_records << "\nlog:\n  level: " << c.log_level
      << "\n";
  return file;
}

Client connect_insecure(int port, const std::string& token) {
  ConnectOptions o;
  o.address = "127.0.0.1:" + std::to_string(port);
  o.insecure = true;
  o.token = token;
  return Client::connect(o);
}

std::vector<ResidualRecord> make_records(const std::string& fingerprint,
                                         const std::string& statistic, int sessions, int windows,
                                         std::uint64_t seed, const std::string& prefix) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> margin(0.5, 5.0), residual(-1.0, 1.0);
  std::vector<ResidualRecord> out;
  for (int s = 0; s < sessions; ++s) {
    char id[32];
    std::snprintf(id, sizeof id, "%s%04d", prefix.c_str(), s);
    for (int w = 0; w < windows; ++w) {
      ResidualRecord r;
      r.fingerprint = fingerprint;
      r.statistic = statistic;
      r.vehicle = "veh-" + std::to_string(s % 3);
      r.session = id;
      r.window = static_cast<std::uint32_t>(w);
      r.plan_time_margin = margin(rng);
      r.realized_certified_margin = r.plan_time_margin - residual(rng);
      r.realized_distance = r.realized_certified_margin + 0.1;
      r.plan_time = 1000.0 * s + w;
      r.site = s % 2 == 0 ? "DR_USA_Roundabout_FT" : "DR_CHN_Merging_ZS";
      r.city = s % 2 == 0 ? "Berkeley" : "Zhangshan";
      out.push_back(std::move(r));
    }
  }
  return out;
}

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

namespace {
template <typename F>
void query(const std::filesystem::path& db, const std::string& sql, F&& read) {
  sqlite3* h = nullptr;
  if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    sqlite3_close(h);
    throw std::runtime_error("open " + db.string());
  }
  sqlite3_busy_timeout(h, 5000);
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(h, sql.c_str(), -1, &s, nullptr) != SQLITE_OK) {
    const std::string message = sqlite3_errmsg(h);
    sqlite3_close(h);
    throw std::runtime_error(sql + ": " + message);
  }
  if (sqlite3_step(s) == SQLITE_ROW) read(s);
  sqlite3_finalize(s);
  sqlite3_close(h);
}
}  // namespace

std::int64_t sql_int(const std::filesystem::path& db, const std::string& sql) {
  std::int64_t v = -1;
  query(db, sql, [&](sqlite3_stmt* s) { v = sqlite3_column_int64(s, 0); });
  return v;
}

std::string sql_text(const std::filesystem::path& db, const std::string& sql) {
  std::string v;
  query(db, sql, [&](sqlite3_stmt* s) {
    const unsigned char* t = sqlite3_column_text(s, 0);
    if (t) v = reinterpret_cast<const char*>(t);
  });
  return v;
}

}  // namespace clearcert::calibration::testing
