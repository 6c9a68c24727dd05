#include "postgres/residual_partitions.hpp"

#include <string>

namespace clearcert::calibration::postgres {

const std::vector<std::string_view>& residual_partition_migration() {
  static const std::vector<std::string_view> kStatements = {
      R"sql(ALTER TABLE session_summaries
            ADD COLUMN first_day BIGINT NOT NULL DEFAULT 0,
            ADD COLUMN retired BOOLEAN NOT NULL DEFAULT false)sql",
      R"sql(UPDATE session_summaries s SET first_day = d.day
            FROM (SELECT fingerprint, statistic, session,
                         MIN(received_at_unix_ms) / 86400000 AS day
                  FROM residuals GROUP BY fingerprint, statistic, session) d
            WHERE s.fingerprint = d.fingerprint AND s.statistic = d.statistic
              AND s.session = d.session)sql",
      R"sql(CREATE INDEX session_summaries_live_by_day ON session_summaries (first_day)
            WHERE NOT retired)sql",
      R"sql(ALTER TABLE residuals RENAME TO residuals_unpartitioned)sql",
      R"sql(ALTER INDEX residuals_pkey RENAME TO residuals_unpartitioned_pkey)sql",
      R"sql(CREATE TABLE residuals (
            fingerprint TEXT COLLATE "C" NOT NULL,
            statistic TEXT COLLATE "C" NOT NULL,
            session TEXT COLLATE "C" NOT NULL,
            window_index BIGINT NOT NULL,
            vehicle TEXT NOT NULL,
            plan_time_margin DOUBLE PRECISION NOT NULL,
            realized_certified_margin DOUBLE PRECISION NOT NULL,
            realized_distance DOUBLE PRECISION NOT NULL,
            plan_time DOUBLE PRECISION NOT NULL,
            site TEXT COLLATE "C" NOT NULL,
            city TEXT COLLATE "C" NOT NULL,
            received_at_unix_ms BIGINT NOT NULL,
            day BIGINT NOT NULL,  -- session_summaries.first_day of the session
            PRIMARY KEY (fingerprint, statistic, session, window_index, day))
            PARTITION BY RANGE (day))sql",
      // Lock key: the store's advisory class ("clca"), purpose 2 (1 is the migration lock).
      R"sql(CREATE FUNCTION clearcert_residual_partition(d bigint) RETURNS void
            LANGUAGE plpgsql AS $$
            BEGIN
              PERFORM pg_advisory_xact_lock(1668047713, 2);
              EXECUTE format('CREATE TABLE IF NOT EXISTS %I PARTITION OF residuals '
                             'FOR VALUES FROM (%s) TO (%s)', 'residuals_' || d, d, d + 1);
            END $$)sql",
      R"sql(SELECT clearcert_residual_partition(d)
            FROM (SELECT DISTINCT first_day FROM session_summaries) AS u(d))sql",
      R"sql(INSERT INTO residuals
            SELECT r.*, s.first_day FROM residuals_unpartitioned r
            JOIN session_summaries s ON s.fingerprint = r.fingerprint
              AND s.statistic = r.statistic AND s.session = r.session)sql",
      // Every window has its session's summary (migration 2 and ingest keep them); should one
      // not, the migration stops here, rolled back, rather than drop the window.
      R"sql(DO $$ BEGIN
              IF (SELECT count(*) FROM residuals_unpartitioned) <>
                 (SELECT count(*) FROM residuals) THEN
                RAISE EXCEPTION 'migration 3: residual windows without a session summary';
              END IF;
            END $$)sql",
      R"sql(DROP TABLE residuals_unpartitioned)sql",
  };
  return kStatements;
}

void ensure_partition(Connection& c, std::int64_t day) {
  c.exec("SELECT clearcert_residual_partition($1)", Params().int64(day));
}

RetireResult retire_days_before(Connection& c, std::int64_t first_kept_day) {
  RetireResult out;
  // The summaries' window counts are the windows stored: no count over the partitions.
  const Result retired = c.exec(
      "UPDATE session_summaries SET retired = true WHERE NOT retired AND first_day < $1 "
      "RETURNING windows",
      Params().int64(first_kept_day));
  out.sessions = static_cast<std::uint64_t>(retired.rows());
  for (int i = 0; i < retired.rows(); ++i)
    out.windows += static_cast<std::uint64_t>(retired.int64(i, 0));
  const Result partitions = c.exec(
      "SELECT p.relname FROM pg_inherits i JOIN pg_class p ON p.oid = i.inhrelid "
      "WHERE i.inhparent = 'residual_windows'::regclass ORDER BY 1");
  for (int i = 0; i < partitions.rows(); ++i) {
    const std::string name(partitions.text(i, 0));
    constexpr std::string_view kPrefix = "residual_windows_";
    if (name.rfind(kPrefix, 0) != 0) continue;
    // Only the partitions clearcert_residual_partition makes: residual_windows_<day>.
    const std::string digits = name.substr(kPrefix.size());
    if (digits.empty() || digits.find_first_not_of("-0123456789") != std::string::npos) continue;
    const std::int64_t day = std::stoll(digits);
    if (day >= first_kept_day) continue;
    std::string drop = "DROP TABLE \"";
    drop.append(name).append("\"");
    c.run(drop);
  }
  return out;
}

}  // namespace clearcert::calibration::postgres
