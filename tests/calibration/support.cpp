#include "support.hpp"

#include <spdlog/spdlog.h>
#include <sqlite3.h>
#include <stdlib.h>
#include <sys/wait.h>

#include <cstdio>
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

std::pair<int, std::string> run_shell(const std::string& command) {
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return {-1, "popen failed"};
  std::string out;
  char buffer[4096];
  while (std::fgets(buffer, sizeof buffer, pipe)) out += buffer;
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

ServerConfig load_config_text(const TempDir& dir, const std::string& database,
                              const std::string& extra) {
  const std::filesystem::path path = dir.path() / "c.yaml";
  std::ofstream(path) << "database: \"" << database << "\"\ninsecure: true\n" << extra;
  return load_config(path);
}

void write_previous_release_store(const std::filesystem::path& db) {
  const std::string dump = read_file(std::filesystem::path(CLEARCERT_SOURCE_DIR) /
                                     "tests/calibration/data/schema_v1.sql");
  sqlite3* h = nullptr;
  const bool opened = sqlite3_open(db.c_str(), &h) == SQLITE_OK;
  const bool loaded =
      opened && sqlite3_exec(h, dump.c_str(), nullptr, nullptr, nullptr) == SQLITE_OK;
  const std::string message = h ? sqlite3_errmsg(h) : "out of memory";
  sqlite3_close(h);
  if (!loaded) throw std::runtime_error("schema_v1.sql into " + db.string() + ": " + message);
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

const std::vector<std::string>& sqlite_schema_5() {
  static const std::vector<std::string> kStatements = {
      R"sql(CREATE TABLE session_tags (
            partition_id INTEGER NOT NULL, tag_key TEXT NOT NULL, value TEXT NOT NULL,
            session_id INTEGER NOT NULL,
            PRIMARY KEY (partition_id, tag_key, value, session_id)) WITHOUT ROWID)sql",
      // Each list split at its line feeds: (rest, value) peels one value per step.
      R"sql(WITH RECURSIVE split (partition_id, session_id, tag_key, rest, value) AS (
              SELECT partition_id, session_id, 'site', sites, NULL FROM session_summaries
              UNION ALL
              SELECT partition_id, session_id, 'city', cities, NULL FROM session_summaries
              UNION ALL
              SELECT partition_id, session_id, tag_key, substr(rest, instr(rest, char(10)) + 1),
                     substr(rest, 1, instr(rest, char(10)) - 1)
              FROM split WHERE rest <> '')
            INSERT INTO session_tags
            SELECT partition_id, tag_key, value, session_id FROM split WHERE value IS NOT NULL)sql",
      "ALTER TABLE session_summaries DROP COLUMN sites",
      "ALTER TABLE session_summaries DROP COLUMN cities",
      "DELETE FROM schema_migrations WHERE version = 6",
      "PRAGMA user_version = 5",
  };
  return kStatements;
}

const std::vector<std::string>& postgres_schema_3() {
  static const std::vector<std::string> kStatements = {
      // Migration 6 (tags on the summary row) back to the tag table of migration 4.
      R"sql(CREATE TABLE session_tags (
            tag_key TEXT COLLATE "C" NOT NULL, value TEXT COLLATE "C" NOT NULL,
            session_id BIGINT NOT NULL, PRIMARY KEY (tag_key, value, session_id)))sql",
      R"sql(INSERT INTO session_tags
            SELECT 'site', v, id FROM session_summaries, unnest(sites) AS v
            UNION ALL SELECT 'city', v, id FROM session_summaries, unnest(cities) AS v)sql",
      "ALTER TABLE session_summaries DROP COLUMN sites, DROP COLUMN cities",
      "DELETE FROM schema_migrations WHERE version = 6",
      // Migration 5 (the coverage monitor's tables).
      "DROP TABLE monitors",
      "DROP TABLE monitor_units",
      "DELETE FROM schema_migrations WHERE version = 5",
      // Migration 4 (integer keys).
      R"sql(CREATE TABLE residuals_v3 (
            fingerprint TEXT COLLATE "C" NOT NULL, statistic TEXT COLLATE "C" NOT NULL,
            session TEXT COLLATE "C" NOT NULL, window_index BIGINT NOT NULL,
            vehicle TEXT NOT NULL, plan_time_margin DOUBLE PRECISION NOT NULL,
            realized_certified_margin DOUBLE PRECISION NOT NULL,
            realized_distance DOUBLE PRECISION NOT NULL, plan_time DOUBLE PRECISION NOT NULL,
            site TEXT COLLATE "C" NOT NULL, city TEXT COLLATE "C" NOT NULL,
            received_at_unix_ms BIGINT NOT NULL, day BIGINT NOT NULL,
            PRIMARY KEY (fingerprint, statistic, session, window_index, day))
            PARTITION BY RANGE (day))sql",
      R"sql(DO $$ DECLARE d bigint; BEGIN
              FOR d IN SELECT DISTINCT day FROM residual_windows LOOP
                EXECUTE format('CREATE TABLE %I PARTITION OF residuals_v3 '
                               'FOR VALUES FROM (%s) TO (%s)', 'residuals_' || d, d, d + 1);
              END LOOP;
            END $$)sql",
      "INSERT INTO residuals_v3 SELECT * FROM residuals",
      "DROP VIEW residuals",
      "DROP TABLE residual_windows",
      "ALTER TABLE residuals_v3 RENAME TO residuals",
      "ALTER INDEX residuals_v3_pkey RENAME TO residuals_pkey",
      R"sql(CREATE TABLE session_tags_v3 (
            fingerprint TEXT COLLATE "C" NOT NULL, statistic TEXT COLLATE "C" NOT NULL,
            tag_key TEXT COLLATE "C" NOT NULL, value TEXT COLLATE "C" NOT NULL,
            session TEXT COLLATE "C" NOT NULL,
            PRIMARY KEY (fingerprint, statistic, tag_key, value, session)))sql",
      R"sql(INSERT INTO session_tags_v3
            SELECT s.fingerprint, s.statistic, t.tag_key, t.value, s.session
            FROM session_tags t JOIN session_summaries s ON s.id = t.session_id)sql",
      "DROP TABLE session_tags",
      "ALTER TABLE session_tags_v3 RENAME TO session_tags",
      "ALTER INDEX session_tags_v3_pkey RENAME TO session_tags_pkey",
      "ALTER TABLE session_summaries DROP COLUMN id, DROP COLUMN last_window",
      R"sql(CREATE OR REPLACE FUNCTION clearcert_residual_partition(d bigint) RETURNS void
            LANGUAGE plpgsql AS $$
            BEGIN
              PERFORM pg_advisory_xact_lock(1668047713, 2);
              EXECUTE format('CREATE TABLE IF NOT EXISTS %I PARTITION OF residuals '
                             'FOR VALUES FROM (%s) TO (%s)', 'residuals_' || d, d, d + 1);
            END $$)sql",
      "DELETE FROM schema_migrations WHERE version = 4",
  };
  return kStatements;
}

}  // namespace clearcert::calibration::testing
