#include "postgres/session_summaries.hpp"

#include <algorithm>
#include <utility>
#include <variant>

namespace clearcert::calibration::postgres {

const std::vector<std::string_view>& session_summary_migration() {
  static const std::vector<std::string_view> kStatements = {
      R"sql(CREATE TABLE session_summaries (
            fingerprint TEXT COLLATE "C" NOT NULL,
            statistic TEXT COLLATE "C" NOT NULL,
            session TEXT COLLATE "C" NOT NULL,
            windows BIGINT NOT NULL,
            unit_score DOUBLE PRECISION NOT NULL,      -- max over windows of m̂ − h_c
            coverage_slack DOUBLE PRECISION NOT NULL,  -- min over windows of d* − m̂
            first_plan_time DOUBLE PRECISION NOT NULL,
            last_plan_time DOUBLE PRECISION NOT NULL,
            PRIMARY KEY (fingerprint, statistic, session)))sql",
      // Every distinct site and city among a session's windows (a TagSelection keeps a
      // session when any of its windows carries the tag).
      R"sql(CREATE TABLE session_tags (
            fingerprint TEXT COLLATE "C" NOT NULL,
            statistic TEXT COLLATE "C" NOT NULL,
            tag_key TEXT COLLATE "C" NOT NULL,
            value TEXT COLLATE "C" NOT NULL,
            session TEXT COLLATE "C" NOT NULL,
            PRIMARY KEY (fingerprint, statistic, tag_key, value, session)))sql",
      // a − b as IEEE rounds it. PostgreSQL raises an error where the difference of two
      // finite doubles overflows; the writer's C++ gets ±inf there. That needs opposite signs
      // and both magnitudes ≥ 2^960, where halving both is exact and rounding commutes with it.
      R"sql(CREATE FUNCTION clearcert_ieee_minus(a float8, b float8) RETURNS float8
            LANGUAGE sql IMMUTABLE STRICT AS $$
            SELECT CASE
              WHEN sign(a) = sign(b) OR least(abs(a), abs(b)) < power(2::float8, 960) THEN a - b
              WHEN abs(a / 2 - b / 2) >= power(2::float8, 1023) THEN
                CASE WHEN a > b THEN 'Infinity'::float8 ELSE '-Infinity'::float8 END
              ELSE 2 * (a / 2 - b / 2) END $$)sql",
      // The back-fill of every session stored before.
      R"sql(INSERT INTO session_summaries
            SELECT fingerprint, statistic, session, COUNT(*),
                   MAX(clearcert_ieee_minus(plan_time_margin, realized_certified_margin)),
                   MIN(clearcert_ieee_minus(realized_distance, plan_time_margin)),
                   MIN(plan_time), MAX(plan_time)
            FROM residuals GROUP BY fingerprint, statistic, session)sql",
      R"sql(INSERT INTO session_tags
            SELECT DISTINCT fingerprint, statistic, 'site', site, session FROM residuals)sql",
      R"sql(INSERT INTO session_tags
            SELECT DISTINCT fingerprint, statistic, 'city', city, session FROM residuals)sql",
  };
  return kStatements;
}

const std::vector<std::string_view>& session_tag_array_migration() {
  static const std::vector<std::string_view> kStatements = {
      R"sql(ALTER TABLE session_summaries
            ADD COLUMN sites TEXT[] COLLATE "C" NOT NULL DEFAULT '{}',
            ADD COLUMN cities TEXT[] COLLATE "C" NOT NULL DEFAULT '{}')sql",
      R"sql(UPDATE session_summaries s
            SET sites = COALESCE(t.sites, '{}'), cities = COALESCE(t.cities, '{}')
            FROM (SELECT session_id,
                         array_agg(value ORDER BY value) FILTER (WHERE tag_key = 'site') AS sites,
                         array_agg(value ORDER BY value) FILTER (WHERE tag_key = 'city') AS cities
                  FROM session_tags GROUP BY session_id) t
            WHERE s.id = t.session_id)sql",
      R"sql(DROP TABLE session_tags)sql",
  };
  return kStatements;
}

SessionSummaries read_session_summaries(Connection& c, const std::string& fingerprint,
                                        const std::string& statistic,
                                        const SessionSelection& selection) {
  std::string sql =
      "SELECT session, windows, unit_score, coverage_slack FROM session_summaries s "
      "WHERE fingerprint = $1 AND statistic = $2 AND windows > 0 ";
  // windows > 0: schema 3 made a new session's row before its windows, in the same transaction.
  Params p;
  p.text(fingerprint).text(statistic);
  if (const auto* list = std::get_if<SessionList>(&selection)) {
    ArrayParam listed(kText, list->sessions.size());
    for (const std::string& s : list->sessions) listed.add(std::string_view(s));
    sql.append("AND session = ANY ($3) ");
    p.array(kTextArray, std::move(listed));
  } else if (const auto* tag = std::get_if<TagSelection>(&selection)) {
    // Column names cannot be bound; the key (site or city, validated) picks one of two.
    sql.append(tag->key == "city" ? "AND $3 = ANY (cities) " : "AND $3 = ANY (sites) ");
    p.text(tag->value);
  } else if (const auto* range = std::get_if<TimeRange>(&selection)) {
    sql.append("AND first_plan_time >= $3 AND last_plan_time < $4 ");
    p.float8(range->start).float8(range->end);
  }
  // Sorted here, not by the server: at 10^6 rows PostgreSQL's sort spills to disk (the names
  // share a long prefix), and sorting views of the result costs less (docs/benchmarks.md,
  // "FreezeVersion's sort"). The names are copied in their final order, so that what reads
  // them next (the version's session set) reads memory in order.
  const Result r = c.exec(sql, p);
  std::vector<std::pair<std::string_view, int>> by_name(static_cast<std::size_t>(r.rows()));
  for (int i = 0; i < r.rows(); ++i) by_name[static_cast<std::size_t>(i)] = {r.text(i, 0), i};
  std::sort(by_name.begin(), by_name.end());  // byte order: the "C" collation of the key
  SessionSummaries out;
  out.sessions.reserve(by_name.size());
  out.summaries.reserve(by_name.size());
  for (const auto& [name, i] : by_name) {
    out.sessions.emplace_back(name);
    out.summaries.push_back(
        {static_cast<std::uint64_t>(r.int64(i, 1)), r.float8(i, 2), r.float8(i, 3)});
  }
  return out;
}

NumberedSessionSummaries read_session_summaries_by_id(Connection& c, const std::string& fingerprint,
                                                      const std::string& statistic,
                                                      const TimeRange& range, std::uint64_t after,
                                                      std::span<const std::uint64_t> ids) {
  // Both arms are ranges of the unique index on id (a BitmapOr): the fingerprint's older
  // sessions are not read.
  ArrayParam listed(kInt8, ids.size());
  for (const std::uint64_t id : ids) listed.add(static_cast<std::int64_t>(id));
  const Result r = c.exec(
      "SELECT id, session, windows, unit_score, coverage_slack FROM session_summaries "
      "WHERE (id > $5 OR id = ANY ($6)) AND fingerprint = $1 AND statistic = $2 "
      "AND windows > 0 AND first_plan_time >= $3 AND last_plan_time < $4 ORDER BY id",
      Params()
          .text(fingerprint)
          .text(statistic)
          .float8(range.start)
          .float8(range.end)
          .int64(static_cast<std::int64_t>(after))
          .array(kInt8Array, std::move(listed)));
  NumberedSessionSummaries out;
  // In the caller's snapshot: every visible session up to it was in the read above.
  const Result newest = c.exec("SELECT coalesce(max(id), 0) FROM session_summaries");
  out.newest = static_cast<std::uint64_t>(newest.int64(0, 0));
  out.ids.reserve(static_cast<std::size_t>(r.rows()));
  out.sessions.reserve(static_cast<std::size_t>(r.rows()));
  out.summaries.reserve(static_cast<std::size_t>(r.rows()));
  for (int i = 0; i < r.rows(); ++i) {
    out.ids.push_back(static_cast<std::uint64_t>(r.int64(i, 0)));
    out.sessions.emplace_back(r.text(i, 1));
    out.summaries.push_back(
        {static_cast<std::uint64_t>(r.int64(i, 2)), r.float8(i, 3), r.float8(i, 4)});
  }
  return out;
}

}  // namespace clearcert::calibration::postgres
