#include "sqlite/session_summaries.hpp"

#include <algorithm>
#include <variant>

namespace clearcert::calibration::sqlite {

const std::vector<std::string_view>& session_summary_migration() {
  static const std::vector<std::string_view> kStatements = {
      // One row per session with windows. The plan-time range serves TimeRange selections.
      R"sql(CREATE TABLE session_summaries (
            partition_id INTEGER NOT NULL,
            session_id INTEGER NOT NULL,
            windows INTEGER NOT NULL,
            unit_score REAL NOT NULL,       -- max over windows of m̂ − h_c
            coverage_slack REAL NOT NULL,   -- min over windows of d* − m̂
            first_plan_time REAL NOT NULL,
            last_plan_time REAL NOT NULL,
            PRIMARY KEY (partition_id, session_id)) WITHOUT ROWID)sql",
      // Every distinct site and city among a session's windows: a TagSelection keeps a
      // session when any of its windows carries the tag.
      R"sql(CREATE TABLE session_tags (
            partition_id INTEGER NOT NULL,
            tag_key TEXT NOT NULL,  -- 'site' or 'city'
            value TEXT NOT NULL,
            session_id INTEGER NOT NULL,
            PRIMARY KEY (partition_id, tag_key, value, session_id)) WITHOUT ROWID)sql",
      // SQLite subtracts REALs as IEEE doubles, as the writer's window_residual does.
      R"sql(INSERT INTO session_summaries
            SELECT partition_id, session_id, COUNT(*),
                   MAX(plan_time_margin - realized_certified_margin),
                   MIN(realized_distance - plan_time_margin), MIN(plan_time), MAX(plan_time)
            FROM residual_windows GROUP BY partition_id, session_id)sql",
      R"sql(INSERT INTO session_tags
            SELECT DISTINCT partition_id, 'site', site, session_id FROM residual_windows)sql",
      R"sql(INSERT INTO session_tags
            SELECT DISTINCT partition_id, 'city', city, session_id FROM residual_windows)sql",
  };
  return kStatements;
}

namespace {

// Fills `column` of every summary row from its session_tags rows of `key`, in one pass over
// the tags in key order (a correlated lookup per summary would scan a partition's tags for each
// session: the table's key leads with the value, not the session).
std::string tag_lists_from_rows(std::string_view column, std::string_view key) {
  std::string sql = "UPDATE session_summaries SET ";
  sql.append(column).append(R"sql( = t.list FROM (
      SELECT partition_id, session_id, group_concat(value || char(10), '') AS list
      FROM (SELECT partition_id, session_id, value FROM session_tags
            WHERE tag_key = ')sql");
  sql.append(key).append(R"sql(' ORDER BY partition_id, session_id, value)
      GROUP BY partition_id, session_id) AS t
      WHERE session_summaries.partition_id = t.partition_id
        AND session_summaries.session_id = t.session_id)sql");
  return sql;
}

}  // namespace

const std::vector<std::string_view>& tags_on_summary_migration() {
  static const std::string kSites = tag_lists_from_rows("sites", "site");
  static const std::string kCities = tag_lists_from_rows("cities", "city");
  static const std::vector<std::string_view> kStatements = {
      R"sql(ALTER TABLE session_summaries ADD COLUMN sites TEXT NOT NULL DEFAULT '')sql",
      R"sql(ALTER TABLE session_summaries ADD COLUMN cities TEXT NOT NULL DEFAULT '')sql",
      kSites,
      kCities,
      R"sql(DROP TABLE session_tags)sql",
  };
  return kStatements;
}

namespace {

// The tag list (session_summaries.hpp) of `values`.
std::string tag_list(std::vector<std::string_view> values) {
  std::sort(values.begin(), values.end());  // byte order, as PostgreSQL's arrays
  values.erase(std::unique(values.begin(), values.end()), values.end());
  std::string out;
  for (std::string_view v : values) {
    out.append(v);
    out.push_back('\n');
  }
  return out;
}

// A tag list's values, viewing `list`.
void append_tags(std::string_view list, std::vector<std::string_view>& out) {
  while (!list.empty()) {
    const std::size_t end = list.find('\n');
    out.push_back(list.substr(0, end));
    list.remove_prefix(end == std::string_view::npos ? list.size() : end + 1);
  }
}

// `list` with the run's tags added; `list` as it is when it has them all.
std::string merged(const std::string& list, const std::vector<std::string_view>& run) {
  std::vector<std::string_view> all;
  append_tags(list, all);
  const std::size_t stored = all.size();
  for (std::string_view v : run) {
    if (std::find(all.begin(), all.end(), v) == all.end()) all.push_back(v);
  }
  return all.size() == stored ? list : tag_list(std::move(all));
}

void add_distinct(std::vector<std::string_view>& tags, std::string_view value,
                  std::string_view key) {
  // A run has one or two distinct tags: a linear search beats any set.
  if (std::find(tags.begin(), tags.end(), value) != tags.end()) return;
  if (value.find('\n') != std::string_view::npos) {
    throw StoreError("sqlite: " + std::string(key) + " must not contain a line feed");
  }
  tags.push_back(value);
}

}  // namespace

void SessionRun::start(std::int64_t partition, std::int64_t session, std::string_view sites,
                       std::string_view cities) {
  partition_ = partition;
  session_ = session;
  stored_sites_.assign(sites);
  stored_cities_.assign(cities);
}

void SessionRun::add(const ResidualRecord& r) {
  windows_.add(r.plan_time_margin, r.realized_certified_margin, r.realized_distance, r.plan_time);
  add_distinct(sites_, r.site, "site");
  add_distinct(cities_, r.city, "city");
}

void SessionRun::flush(Connection& writer) {
  if (windows_.windows > 0) {
    Use s(writer.prepare(
        "INSERT INTO session_summaries (partition_id, session_id, windows, unit_score, "
        "coverage_slack, first_plan_time, last_plan_time, sites, cities) "
        "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9) "
        "ON CONFLICT (partition_id, session_id) DO UPDATE SET "
        "windows = windows + excluded.windows, "
        "unit_score = max(unit_score, excluded.unit_score), "
        "coverage_slack = min(coverage_slack, excluded.coverage_slack), "
        "first_plan_time = min(first_plan_time, excluded.first_plan_time), "
        "last_plan_time = max(last_plan_time, excluded.last_plan_time), "
        "sites = excluded.sites, cities = excluded.cities"));
    // The writer read the lists in this transaction and is the only writer: the union is
    // computed here and written whole.
    const std::string sites = merged(stored_sites_, sites_);
    const std::string cities = merged(stored_cities_, cities_);
    s->bind(1, partition_)
        .bind(2, session_)
        .bind(3, static_cast<std::int64_t>(windows_.windows))
        .bind(4, windows_.unit_score)
        .bind(5, windows_.coverage_slack)
        .bind(6, windows_.first_plan_time)
        .bind(7, windows_.last_plan_time)
        .bind_view(8, sites)
        .bind_view(9, cities);
    s->run();
  }
  windows_ = {};
  sites_.clear();
  cities_.clear();
}

namespace {

SessionSummary read_summary(const Statement& s, int first) {
  return {static_cast<std::uint64_t>(s.int64(first)), s.real(first + 1), s.real(first + 2)};
}

}  // namespace

SessionSummaries read_session_summaries(Connection& c, std::int64_t partition,
                                        const SessionSelection& selection) {
  SessionSummaries out;
  if (const auto* list = std::get_if<SessionList>(&selection)) {
    std::vector<std::string> sessions = list->sessions;
    std::sort(sessions.begin(), sessions.end());
    sessions.erase(std::unique(sessions.begin(), sessions.end()), sessions.end());
    Statement& find = c.prepare(
        "SELECT a.windows, a.unit_score, a.coverage_slack FROM sessions s "
        "JOIN session_summaries a ON a.partition_id = s.partition_id AND a.session_id = s.id "
        "WHERE s.partition_id = ?1 AND s.session = ?2");
    for (std::string& session : sessions) {
      Use f(find);
      f->bind(1, partition).bind(2, session);
      if (!f->step()) continue;
      out.summaries.push_back(read_summary(*f, 0));
      out.sessions.push_back(std::move(session));
    }
    return out;
  }
  constexpr std::string_view kColumns =
      "SELECT s.session, a.windows, a.unit_score, a.coverage_slack FROM session_summaries a "
      "JOIN sessions s ON s.id = a.session_id WHERE a.partition_id = ?1 ";
  std::string sql(kColumns);
  const auto* tag = std::get_if<TagSelection>(&selection);
  const auto* range = std::get_if<TimeRange>(&selection);
  if (tag) {
    // Column names cannot be bound; the key (validated: site or city) picks the column.
    sql.append(tag->key == "city" ? "AND instr(char(10) || a.cities, "
                                  : "AND instr(char(10) || a.sites, ");
    sql.append("char(10) || ?2 || char(10)) > 0 ");
  } else if (range) {
    sql.append("AND a.first_plan_time >= ?2 AND a.last_plan_time < ?3 ");
  }
  sql.append("ORDER BY s.session");
  Use s(c.prepare(sql));
  s->bind(1, partition);
  if (tag) s->bind(2, tag->value);
  if (range) s->bind(2, range->start).bind(3, range->end);
  while (s->step()) {
    out.sessions.emplace_back(s->text(0));
    out.summaries.push_back(read_summary(*s, 1));
  }
  return out;
}

NumberedSessionSummaries read_session_summaries_by_id(Connection& c, std::int64_t partition,
                                                      const TimeRange& range, std::uint64_t after,
                                                      std::span<const std::uint64_t> ids) {
  constexpr std::string_view kColumns =
      "SELECT a.session_id, s.session, a.windows, a.unit_score, a.coverage_slack "
      "FROM session_summaries a JOIN sessions s ON s.id = a.session_id "
      "WHERE a.partition_id = ?1 AND a.first_plan_time >= ?2 AND a.last_plan_time < ?3 ";
  NumberedSessionSummaries out;
  auto read = [&](Statement& s) {
    s.bind(1, partition).bind(2, range.start).bind(3, range.end);
    while (s.step()) {
      out.ids.push_back(static_cast<std::uint64_t>(s.int64(0)));
      out.sessions.emplace_back(s.text(1));
      out.summaries.push_back(read_summary(s, 2));
    }
  };
  // The listed ids up to `after` first, the range above it next: ascending as a whole.
  std::vector<std::uint64_t> below(ids.begin(), ids.end());
  std::sort(below.begin(), below.end());
  below.erase(std::unique(below.begin(), below.end()), below.end());
  below.erase(std::upper_bound(below.begin(), below.end(), after), below.end());
  Statement& one = c.prepare(std::string(kColumns) + "AND a.session_id = ?4");
  for (const std::uint64_t id : below) {
    Use s(one);
    s->bind(4, static_cast<std::int64_t>(id));
    read(*s);
  }
  Use s(c.prepare(std::string(kColumns) + "AND a.session_id > ?4 ORDER BY a.session_id"));
  s->bind(4, static_cast<std::int64_t>(after));
  read(*s);
  return out;
}

}  // namespace clearcert::calibration::sqlite
