#include "postgres/monitor_tables.hpp"

namespace clearcert::calibration::postgres {

const std::vector<std::string_view>& monitor_migration() {
  static const std::vector<std::string_view> kStatements = {
      R"sql(CREATE TABLE monitors (
            fingerprint TEXT COLLATE "C" NOT NULL,
            alias TEXT COLLATE "C" NOT NULL,
            version BIGINT NOT NULL,
            revision BIGINT NOT NULL,
            calibration TEXT NOT NULL,
            state TEXT NOT NULL,
            updated_at_unix_ms BIGINT NOT NULL,
            PRIMARY KEY (fingerprint, alias, version)))sql",
      R"sql(CREATE TABLE monitor_units (
            fingerprint TEXT COLLATE "C" NOT NULL,
            alias TEXT COLLATE "C" NOT NULL,
            version BIGINT NOT NULL,
            seq BIGINT NOT NULL,
            session TEXT COLLATE "C" NOT NULL,
            unit_score DOUBLE PRECISION NOT NULL,
            PRIMARY KEY (fingerprint, alias, version, seq),
            UNIQUE (fingerprint, alias, version, session)))sql",
  };
  return kStatements;
}

std::optional<MonitorRecord> load_monitor(Connection& c, const std::string& fingerprint,
                                          const std::string& alias, std::uint64_t version,
                                          bool with_units) {
  const auto number = static_cast<std::int64_t>(version);
  const Result head = c.exec(
      "SELECT revision, calibration, state, updated_at_unix_ms FROM monitors "
      "WHERE fingerprint = $1 AND alias = $2 AND version = $3",
      Params().text(fingerprint).text(alias).int64(number));
  if (head.rows() == 0) return std::nullopt;
  MonitorRecord r;
  r.fingerprint = fingerprint;
  r.alias = alias;
  r.version = version;
  r.revision = static_cast<std::uint64_t>(head.int64(0, 0));
  r.calibration = head.text(0, 1);
  r.state = head.text(0, 2);
  r.updated_at_unix_ms = head.int64(0, 3);
  if (with_units) {
    const Result units = c.exec(
        "SELECT session, unit_score FROM monitor_units "
        "WHERE fingerprint = $1 AND alias = $2 AND version = $3 ORDER BY seq",
        Params().text(fingerprint).text(alias).int64(number));
    r.units.reserve(static_cast<std::size_t>(units.rows()));
    for (int i = 0; i < units.rows(); ++i) {
      r.units.push_back({std::string(units.text(i, 0)), units.float8(i, 1)});
    }
  }
  return r;
}

bool save_monitor(Connection& c, const MonitorRecord& record,
                  std::span<const MonitorUnit> new_units, std::int64_t now_unix_ms) {
  const auto number = static_cast<std::int64_t>(record.version);
  const Result saved =
      record.revision == 0
          ? c.exec(
                "INSERT INTO monitors (fingerprint, alias, version, revision, calibration, "
                "state, updated_at_unix_ms) VALUES ($1, $2, $3, 1, $4, $5, $6) "
                "ON CONFLICT DO NOTHING",
                Params()
                    .text(record.fingerprint)
                    .text(record.alias)
                    .int64(number)
                    .text(record.calibration)
                    .text(record.state)
                    .int64(now_unix_ms))
          : c.exec(
                "UPDATE monitors SET revision = revision + 1, state = $5, "
                "updated_at_unix_ms = $6 WHERE fingerprint = $1 AND alias = $2 AND "
                "version = $3 AND revision = $4",
                Params()
                    .text(record.fingerprint)
                    .text(record.alias)
                    .int64(number)
                    .int64(static_cast<std::int64_t>(record.revision))
                    .text(record.state)
                    .int64(now_unix_ms));
  if (saved.affected() != 1) return false;
  if (new_units.empty()) return true;
  const Result last = c.exec(
      "SELECT COALESCE(MAX(seq), 0) FROM monitor_units "
      "WHERE fingerprint = $1 AND alias = $2 AND version = $3",
      Params().text(record.fingerprint).text(record.alias).int64(number));
  const std::int64_t first_seq = last.int64(0, 0) + 1;
  ArrayParam sessions(kText, new_units.size());
  ArrayParam scores(kFloat8, new_units.size());
  for (const MonitorUnit& u : new_units) {
    sessions.add(std::string_view(u.session));
    scores.add(u.unit_score);
  }
  c.exec(
      "INSERT INTO monitor_units (fingerprint, alias, version, seq, session, unit_score) "
      "SELECT $1, $2, $3, $4 + ord - 1, s, u "
      "FROM unnest($5::text[], $6::float8[]) WITH ORDINALITY AS t(s, u, ord)",
      Params()
          .text(record.fingerprint)
          .text(record.alias)
          .int64(number)
          .int64(first_seq)
          .array(kTextArray, std::move(sessions))
          .array(kFloat8Array, std::move(scores)));
  return true;
}

std::vector<std::pair<std::string, std::uint64_t>> alias_targets(Connection& c,
                                                                 const std::string& alias) {
  const Result r =
      c.exec("SELECT fingerprint, version FROM aliases WHERE alias = $1 ORDER BY fingerprint",
             Params().text(alias));
  std::vector<std::pair<std::string, std::uint64_t>> out;
  for (int i = 0; i < r.rows(); ++i) {
    out.emplace_back(std::string(r.text(i, 0)), static_cast<std::uint64_t>(r.int64(i, 1)));
  }
  return out;
}

}  // namespace clearcert::calibration::postgres
