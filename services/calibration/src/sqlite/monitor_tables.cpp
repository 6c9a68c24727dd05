#include "sqlite/monitor_tables.hpp"

namespace clearcert::calibration::sqlite {

const std::vector<std::string_view>& monitor_migration() {
  static const std::vector<std::string_view> kStatements = {
      R"sql(CREATE TABLE monitors (
            fingerprint TEXT NOT NULL,
            alias TEXT NOT NULL,
            version INTEGER NOT NULL,
            revision INTEGER NOT NULL,
            calibration TEXT NOT NULL,
            state TEXT NOT NULL,
            updated_at_unix_ms INTEGER NOT NULL,
            PRIMARY KEY (fingerprint, alias, version)) WITHOUT ROWID)sql",
      R"sql(CREATE TABLE monitor_units (
            fingerprint TEXT NOT NULL,
            alias TEXT NOT NULL,
            version INTEGER NOT NULL,
            seq INTEGER NOT NULL,
            session TEXT NOT NULL,
            unit_score REAL NOT NULL,
            PRIMARY KEY (fingerprint, alias, version, seq),
            UNIQUE (fingerprint, alias, version, session)) WITHOUT ROWID)sql",
  };
  return kStatements;
}

std::optional<MonitorRecord> load_monitor(Connection& c, const std::string& fingerprint,
                                          const std::string& alias, std::uint64_t version,
                                          bool with_units) {
  MonitorRecord r;
  {
    Use s(
        c.prepare("SELECT revision, calibration, state, updated_at_unix_ms FROM monitors "
                  "WHERE fingerprint = ?1 AND alias = ?2 AND version = ?3"));
    s->bind(1, fingerprint).bind(2, alias).bind(3, static_cast<std::int64_t>(version));
    if (!s->step()) return std::nullopt;
    r.revision = static_cast<std::uint64_t>(s->int64(0));
    r.calibration = s->text(1);
    r.state = s->text(2);
    r.updated_at_unix_ms = s->int64(3);
  }
  r.fingerprint = fingerprint;
  r.alias = alias;
  r.version = version;
  if (with_units) {
    Use s(
        c.prepare("SELECT session, unit_score FROM monitor_units "
                  "WHERE fingerprint = ?1 AND alias = ?2 AND version = ?3 ORDER BY seq"));
    s->bind(1, fingerprint).bind(2, alias).bind(3, static_cast<std::int64_t>(version));
    while (s->step()) r.units.push_back({std::string(s->text(0)), s->real(1)});
  }
  return r;
}

bool save_monitor(Connection& writer, const MonitorRecord& record,
                  std::span<const MonitorUnit> new_units, std::int64_t now_unix_ms) {
  const auto version = static_cast<std::int64_t>(record.version);
  std::int64_t first_seq = 0;
  if (record.revision == 0) {
    Use s(writer.prepare(
        "INSERT INTO monitors (fingerprint, alias, version, revision, calibration, state, "
        "updated_at_unix_ms) VALUES (?1, ?2, ?3, 1, ?4, ?5, ?6) ON CONFLICT DO NOTHING"));
    s->bind(1, record.fingerprint).bind(2, record.alias).bind(3, version);
    s->bind(4, record.calibration).bind(5, record.state).bind(6, now_unix_ms);
    s->run();
  } else {
    Use s(writer.prepare(
        "UPDATE monitors SET revision = revision + 1, state = ?5, updated_at_unix_ms = ?6 "
        "WHERE fingerprint = ?1 AND alias = ?2 AND version = ?3 AND revision = ?4"));
    s->bind(1, record.fingerprint).bind(2, record.alias).bind(3, version);
    s->bind(4, static_cast<std::int64_t>(record.revision)).bind(5, record.state);
    s->bind(6, now_unix_ms);
    s->run();
  }
  if (sqlite3_changes(writer.handle()) != 1) return false;
  {
    Use s(
        writer.prepare("SELECT COALESCE(MAX(seq), 0) FROM monitor_units "
                       "WHERE fingerprint = ?1 AND alias = ?2 AND version = ?3"));
    s->bind(1, record.fingerprint).bind(2, record.alias).bind(3, version);
    s->step();
    first_seq = s->int64(0) + 1;
  }
  Statement& insert = writer.prepare(
      "INSERT INTO monitor_units (fingerprint, alias, version, seq, session, unit_score) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6)");
  for (std::size_t i = 0; i < new_units.size(); ++i) {
    Use s(insert);
    s->bind(1, record.fingerprint).bind(2, record.alias).bind(3, version);
    s->bind(4, first_seq + static_cast<std::int64_t>(i)).bind(5, new_units[i].session);
    s->bind(6, new_units[i].unit_score);
    s->run();
  }
  return true;
}

std::vector<std::pair<std::string, std::uint64_t>> alias_targets(Connection& c,
                                                                 const std::string& alias) {
  Use s(
      c.prepare("SELECT fingerprint, version FROM aliases WHERE alias = ?1 ORDER BY fingerprint"));
  s->bind(1, alias);
  std::vector<std::pair<std::string, std::uint64_t>> out;
  while (s->step()) out.emplace_back(s->text(0), static_cast<std::uint64_t>(s->int64(1)));
  return out;
}

}  // namespace clearcert::calibration::sqlite
