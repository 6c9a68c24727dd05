// SQLite store -> PostgreSQL store (migrate_store.hpp). The source is read through its tables
// (docs/calibration-service.md, "Schema (SQLite, migration 2)"): residuals by partition and
// session ids, which are mapped back to their names; alias history in rowid order, which the
// target's identity ids then follow. The target is written with COPY FROM STDIN (binary), one
// COPY per table, all in one transaction, rather than through the store's ingest: that one
// stamps received_at with the time of the insert. Residuals go by name into a temporary table,
// and from there under their sessions' ids (derived_fills).
#include "clearcert/calibration/migrate_store.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <string_view>
#include <system_error>
#include <vector>

#include "clearcert/calibration/postgres_store.hpp"
#include "clearcert/calibration/sqlite_store.hpp"
#include "clearcert/error.hpp"
#include "postgres/connection.hpp"
#include "postgres/copy_in.hpp"
#include "postgres/residual_partitions.hpp"
#include "session_codec.hpp"
#include "sqlite/connection.hpp"

namespace clearcert::calibration {
namespace {

using postgres::ArrayParam;
using postgres::CopyIn;
using postgres::Params;
using sqlite::Use;

constexpr std::string_view kFlag = "--migrate-from";

// The PostgreSQL schema version this file fills completely. When the PostgreSQL store gets a
// new schema migration, the copy refuses to run until this file copies or fills what that
// migration adds and this number follows it: a copy that left empty a table the store
// maintains would be wrong, and silently so.
constexpr int kCopiedPostgresSchema = 6;

// The residuals are copied by name into a temporary table first, since their target rows are
// keyed by session ids that do not exist yet (migration 4). Then, in the same transaction:
// every copied session's summary row (ids handed out in name order) with its day and tags, from
// its windows; its windows under its id. The copied fingerprints had no row in the target
// before (check_target), so each statement fills their part from scratch.
const std::vector<std::string>& derived_fills() {
  static const std::vector<std::string> kFills = {
      R"sql(INSERT INTO session_summaries (fingerprint, statistic, session, windows, unit_score,
              coverage_slack, first_plan_time, last_plan_time, last_window, first_day, sites,
              cities)
            SELECT fingerprint, statistic, session, COUNT(*),
                   MAX(clearcert_ieee_minus(plan_time_margin, realized_certified_margin)),
                   MIN(clearcert_ieee_minus(realized_distance, plan_time_margin)),
                   MIN(plan_time), MAX(plan_time), MAX(window_index), MIN(day),
                   array_agg(DISTINCT site ORDER BY site),
                   array_agg(DISTINCT city ORDER BY city)
            FROM migrated_residuals GROUP BY fingerprint, statistic, session
            ORDER BY fingerprint, statistic, session)sql",
      R"sql(INSERT INTO residual_windows (session_id, window_index, day, plan_time_margin,
              realized_certified_margin, realized_distance, plan_time, received_at_unix_ms,
              vehicle, site, city)
            SELECT s.id, r.window_index, r.day, r.plan_time_margin, r.realized_certified_margin,
                   r.realized_distance, r.plan_time, r.received_at_unix_ms, r.vehicle, r.site,
                   r.city
            FROM migrated_residuals r JOIN session_summaries s ON s.fingerprint = r.fingerprint
              AND s.statistic = r.statistic AND s.session = r.session
            ORDER BY s.id, r.window_index)sql",
  };
  return kFills;
}

// Opens the source as the server does (its migrations: a newer schema is refused, an older one
// brought up to date), then a connection of our own for the snapshot.
std::unique_ptr<sqlite::Connection> open_source(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw InvalidArgument(std::string(kFlag), path.string() + ": no such SQLite database file");
  }
  try {
    open_sqlite_store(path).reset();
    auto c = std::make_unique<sqlite::Connection>(path, 5000);
    c->exec("PRAGMA cache_size=-65536");
    return c;
  } catch (const StoreError& e) {
    throw InvalidArgument(std::string(kFlag),
                          path.string() + " is not a readable calibration store: " + e.what());
  }
}

std::vector<std::string> source_fingerprints(sqlite::Connection& c) {
  Use s(
      c.prepare("SELECT fingerprint FROM partitions UNION SELECT fingerprint FROM versions "
                "UNION SELECT fingerprint FROM aliases UNION SELECT fingerprint FROM alias_history "
                "UNION SELECT fingerprint FROM monitors "
                "ORDER BY 1"));
  std::vector<std::string> out;
  while (s->step()) out.emplace_back(s->text(0));
  return out;
}

ArrayParam text_array(const std::vector<std::string>& values) {
  ArrayParam a(postgres::kText, values.size());
  for (const std::string& v : values) a.add(std::string_view(v));
  return a;
}

// The target is at the schema this file fills, and holds nothing of `fingerprints`.
void check_target(postgres::Connection& c, const std::vector<std::string>& fingerprints) {
  if (postgres_schema_version() != kCopiedPostgresSchema) {
    throw StoreError("this build's PostgreSQL schema is version " +
                     std::to_string(postgres_schema_version()) + ", the migration copies version " +
                     std::to_string(kCopiedPostgresSchema) + " (src/migrate_store.cpp)");
  }
  const std::int64_t schema =
      c.run("SELECT COALESCE(MAX(version), 0) FROM schema_migrations").int64(0, 0);
  if (schema != kCopiedPostgresSchema) {
    throw StoreError(c.name() + " has schema version " + std::to_string(schema) +
                     ", this build writes " + std::to_string(kCopiedPostgresSchema));
  }
  for (const char* table :
       {"residuals", "versions", "version_counters", "aliases", "alias_history", "monitors"}) {
    std::string sql = "SELECT f FROM unnest($1::text[]) AS u(f) WHERE EXISTS (SELECT 1 FROM ";
    sql.append(table).append(" t WHERE t.fingerprint = u.f) ORDER BY f LIMIT 4");
    const postgres::Result r =
        c.run(sql, Params().array(postgres::kTextArray, text_array(fingerprints)));
    if (r.rows() == 0) continue;
    std::string message = c.name() + " already holds " + table + " of fingerprint ";
    for (int i = 0; i < std::min(r.rows(), 3); ++i) {
      message.append(i > 0 ? ", " : "").append(r.text(i, 0));
    }
    message += r.rows() > 3 ? " and more" : "";
    message += "; the copy is not idempotent, so it only goes into a database without them";
    throw StoreError(message);
  }
}

// Copies versions with their quantiles and session sets, numbers as they were.
void copy_versions(sqlite::Connection& s, postgres::Connection& c, MigrationReport& report) {
  {
    CopyIn copy(c, "versions",
                "fingerprint, version, statistic, units, windows, created_at_unix_ms, note, "
                "selection");
    Use q(s.prepare(
        "SELECT fingerprint, version, statistic, units, windows, created_at_unix_ms, note, "
        "selection FROM versions ORDER BY fingerprint, version"));
    while (q->step()) {
      copy.row(8).text(q->text(0)).int64(q->int64(1)).text(q->text(2)).int64(q->int64(3));
      copy.int64(q->int64(4)).int64(q->int64(5)).text(q->text(6)).text(q->text(7));
    }
    report.versions = copy.finish();
  }
  {
    CopyIn copy(c, "version_quantiles", "fingerprint, version, eta, k, q_hat");
    Use q(
        s.prepare("SELECT fingerprint, version, eta, k, q_hat FROM version_quantiles "
                  "ORDER BY fingerprint, version, eta"));
    while (q->step()) {
      copy.row(5).text(q->text(0)).int64(q->int64(1)).float8(q->real(2));
      if (q->is_null(3)) {
        copy.null();
      } else {
        copy.int64(q->int64(3));
      }
      copy.float8(q->real(4));
    }
    report.version_quantiles = copy.finish();
  }
  {
    CopyIn copy(c, "version_sessions", "fingerprint, version, sessions");
    Use q(s.prepare(
        "SELECT fingerprint, version, sessions FROM version_sessions ORDER BY fingerprint, "
        "version"));
    while (q->step()) {
      // Decoded and encoded again: a corrupt set stops the copy here, not a later freeze.
      const std::vector<std::string> sessions = decode_sessions(q->text(2), "sqlite");
      report.set_sessions += sessions.size();
      copy.row(3).text(q->text(0)).int64(q->int64(1)).text(encode_sessions(sessions));
    }
    report.version_sessions = copy.finish();
  }
}

// Each fingerprint's counter at its highest copied version, so the next freeze gets max + 1.
// Written before the versions: a concurrent freeze of one of these fingerprints on another
// server then waits on the row lock and numbers after the copy.
void set_counters(postgres::Connection& c, const std::map<std::string, std::int64_t>& last,
                  MigrationReport& report) {
  if (last.empty()) return;
  ArrayParam names(postgres::kText, last.size());
  ArrayParam numbers(postgres::kInt8, last.size());
  for (const auto& [fingerprint, version] : last) {
    names.add(std::string_view(fingerprint));
    numbers.add(version);
  }
  report.version_counters = c.run(
                                 "INSERT INTO version_counters (fingerprint, last_version) "
                                 "SELECT * FROM unnest($1::text[], $2::int8[])",
                                 Params()
                                     .array(postgres::kTextArray, std::move(names))
                                     .array(postgres::kInt8Array, std::move(numbers)))
                                .affected();
}

std::map<std::string, std::int64_t> last_versions(sqlite::Connection& s) {
  std::map<std::string, std::int64_t> out;
  Use q(s.prepare("SELECT fingerprint, MAX(version) FROM versions GROUP BY fingerprint"));
  while (q->step()) out[std::string(q->text(0))] = q->int64(1);
  return out;
}

void copy_aliases(sqlite::Connection& s, postgres::Connection& c, MigrationReport& report) {
  {
    CopyIn copy(c, "aliases", "fingerprint, alias, version, updated_at_unix_ms");
    Use q(
        s.prepare("SELECT fingerprint, alias, version, updated_at_unix_ms FROM aliases "
                  "ORDER BY fingerprint, alias"));
    while (q->step()) {
      copy.row(4).text(q->text(0)).text(q->text(1)).int64(q->int64(2)).int64(q->int64(3));
    }
    report.aliases = copy.finish();
  }
  CopyIn copy(c, "alias_history",
              "fingerprint, alias, version, previous_version, changed_at_unix_ms");
  Use q(
      s.prepare("SELECT fingerprint, alias, version, previous_version, changed_at_unix_ms "
                "FROM alias_history ORDER BY rowid"));
  while (q->step()) {
    copy.row(5).text(q->text(0)).text(q->text(1)).int64(q->int64(2));
    if (q->is_null(3)) {
      copy.null();
    } else {
      copy.int64(q->int64(3));
    }
    copy.int64(q->int64(4));
  }
  report.alias_history = copy.finish();
}

// The coverage monitor's records and units (migration 4), as they are: its state is opaque
// here, and the units keep their order.
void copy_monitors(sqlite::Connection& s, postgres::Connection& c, MigrationReport& report) {
  {
    CopyIn copy(c, "monitors",
                "fingerprint, alias, version, revision, calibration, state, updated_at_unix_ms");
    Use q(s.prepare(
        "SELECT fingerprint, alias, version, revision, calibration, state, updated_at_unix_ms "
        "FROM monitors ORDER BY fingerprint, alias, version"));
    while (q->step()) {
      copy.row(7).text(q->text(0)).text(q->text(1)).int64(q->int64(2)).int64(q->int64(3));
      copy.text(q->text(4)).text(q->text(5)).int64(q->int64(6));
    }
    report.monitors = copy.finish();
  }
  CopyIn copy(c, "monitor_units", "fingerprint, alias, version, seq, session, unit_score");
  Use q(s.prepare(
      "SELECT fingerprint, alias, version, seq, session, unit_score FROM monitor_units "
      "ORDER BY fingerprint, alias, version, seq"));
  while (q->step()) {
    copy.row(6).text(q->text(0)).text(q->text(1)).int64(q->int64(2)).int64(q->int64(3));
    copy.text(q->text(4)).float8(q->real(5));
  }
  report.monitor_units = copy.finish();
}

// In the target's key order, so its primary key grows at its right edge. The source's indexes
// give that order without a sort (partitions and sessions by name, then a seek for each
// session's windows); CROSS JOIN holds SQLite to that loop order, which it would otherwise
// trade for a scan of the windows and a sort of all of them.
void copy_residuals(sqlite::Connection& s, postgres::Connection& c, MigrationReport& report) {
  std::int64_t expected = 0;
  {
    Use n(s.prepare("SELECT count(*) FROM residual_windows"));
    if (n->step()) expected = n->int64(0);
  }
  {
    // Retired sessions keep a summary but no windows; the fills below derive summaries from
    // windows, so they would be lost.
    Use r(s.prepare("SELECT count(*) FROM sessions WHERE retired <> 0"));
    if (r->step() && r->int64(0) > 0) {
      throw StoreError("the source has " + std::to_string(r->int64(0)) +
                       " sessions retired by retention; copying them is not supported yet");
    }
  }
  {
    // Each session keeps its day (its partition in the target), which must exist first.
    Use days(s.prepare("SELECT DISTINCT first_day FROM sessions ORDER BY 1"));
    while (days->step()) postgres::ensure_partition(c, days->int64(0));
  }
  c.run(R"sql(CREATE TEMPORARY TABLE migrated_residuals (
           fingerprint TEXT COLLATE "C" NOT NULL, statistic TEXT COLLATE "C" NOT NULL,
           session TEXT COLLATE "C" NOT NULL, window_index BIGINT NOT NULL, vehicle TEXT NOT NULL,
           plan_time_margin DOUBLE PRECISION NOT NULL,
           realized_certified_margin DOUBLE PRECISION NOT NULL,
           realized_distance DOUBLE PRECISION NOT NULL, plan_time DOUBLE PRECISION NOT NULL,
           site TEXT COLLATE "C" NOT NULL, city TEXT COLLATE "C" NOT NULL,
           received_at_unix_ms BIGINT NOT NULL, day BIGINT NOT NULL) ON COMMIT DROP)sql");
  CopyIn copy(c, "migrated_residuals",
              "fingerprint, statistic, session, window_index, vehicle, plan_time_margin, "
              "realized_certified_margin, realized_distance, plan_time, site, city, "
              "received_at_unix_ms, day");
  Use q(s.prepare(
      "SELECT p.fingerprint, p.statistic, s.session, w.window_index, w.vehicle, "
      "w.plan_time_margin, w.realized_certified_margin, w.realized_distance, w.plan_time, "
      "w.site, w.city, w.received_at_unix_ms, s.first_day "
      "FROM partitions p CROSS JOIN sessions s CROSS JOIN residual_windows w "
      "WHERE s.partition_id = p.id AND w.partition_id = p.id AND w.session_id = s.id "
      "ORDER BY p.fingerprint, p.statistic, s.session, w.window_index"));
  while (q->step()) {
    copy.row(13).text(q->text(0)).text(q->text(1)).text(q->text(2)).int64(q->int64(3));
    copy.text(q->text(4)).float8(q->real(5)).float8(q->real(6)).float8(q->real(7));
    copy.float8(q->real(8)).text(q->text(9)).text(q->text(10)).int64(q->int64(11));
    copy.int64(q->int64(12));
  }
  report.residuals = copy.finish();
  if (static_cast<std::int64_t>(report.residuals) != expected) {
    throw StoreError("the source holds " + std::to_string(expected) + " residual windows, " +
                     std::to_string(report.residuals) +
                     " of them with a known partition and "
                     "session");
  }
}

}  // namespace

MigrationReport migrate_sqlite_to_postgres(const std::filesystem::path& sqlite,
                                           const std::string& uri, const StoreOptions& options) {
  if (!is_postgres_uri(uri)) {
    throw InvalidArgument(std::string(kFlag),
                          "copies into a PostgreSQL database: the configured database must be a "
                          "postgresql:// URI, not " +
                              uri);
  }
  const auto start = std::chrono::steady_clock::now();
  std::unique_ptr<sqlite::Connection> source = open_source(sqlite);
  MigrationReport report;
  try {
    // The target's schema, as a server of this build would create or migrate it.
    PostgresOptions postgres;
    postgres.password_file = options.password_file;
    postgres.connections = 1;
    open_postgres_store(uri, postgres).reset();

    postgres::Connection target(uri, options.password_file);
    sqlite::Transaction snapshot(*source, sqlite::Transaction::Kind::kRead);
    postgres::Transaction tx(target);
    const std::vector<std::string> fingerprints = source_fingerprints(*source);
    report.fingerprints = fingerprints.size();
    check_target(target, fingerprints);
    set_counters(target, last_versions(*source), report);
    copy_versions(*source, target, report);
    copy_aliases(*source, target, report);
    copy_monitors(*source, target, report);
    copy_residuals(*source, target, report);
    for (const std::string& fill : derived_fills()) target.run(fill);
    tx.commit();
  } catch (const StoreError& e) {
    std::string message(kFlag);
    message.append(" ").append(sqlite.string()).append(": nothing was copied: ").append(e.what());
    throw StoreError(message);
  }
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

std::string describe(const MigrationReport& r) {
  std::string out;
  auto line = [&](std::string_view table, std::uint64_t rows) {
    out.append(table).append(" ").append(std::to_string(rows)).append("\n");
  };
  line("fingerprints", r.fingerprints);
  line("residuals", r.residuals);
  line("versions", r.versions);
  line("version_quantiles", r.version_quantiles);
  line("version_sessions", r.version_sessions);
  line("version_sessions.sessions", r.set_sessions);
  line("version_counters", r.version_counters);
  line("aliases", r.aliases);
  line("alias_history", r.alias_history);
  line("monitors", r.monitors);
  line("monitor_units", r.monitor_units);
  char tail[96];
  std::snprintf(tail, sizeof tail, "seconds %.3f\nresiduals_per_second %.0f\n", r.seconds,
                r.seconds > 0 ? static_cast<double>(r.residuals) / r.seconds : 0.0);
  out.append(tail);
  return out;
}

}  // namespace clearcert::calibration
