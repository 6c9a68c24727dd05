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

void SessionRun::start(std::int64_t partition, std::int64_t session) {
  partition_ = partition;
  session_ = session;
}

void SessionRun::add(const ResidualRecord& r) {
  windows_.add(r.plan_time_margin, r.realized_certified_margin, r.realized_distance, r.plan_time);
  // A run has one or two distinct tags: a linear search beats any set.
  for (const auto& tag : {std::pair<std::string_view, std::string_view>{"site", r.site},
                          std::pair<std::string_view, std::string_view>{"city", r.city}}) {
    if (std::find(tags_.begin(), tags_.end(), tag) == tags_.end()) tags_.push_back(tag);
  }
}

void SessionRun::flush(Connection& writer) {
  if (windows_.windows > 0) {
    Use s(writer.prepare(
        "INSERT INTO session_summaries (partition_id, session_id, windows, unit_score, "
        "coverage_slack, first_plan_time, last_plan_time) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7) "
        "ON CONFLICT (partition_id, session_id) DO UPDATE SET "
        "windows = windows + excluded.windows, "
        "unit_score = max(unit_score, excluded.unit_score), "
        "coverage_slack = min(coverage_slack, excluded.coverage_slack), "
        "first_plan_time = min(first_plan_time, excluded.first_plan_time), "
        "last_plan_time = max(last_plan_time, excluded.last_plan_time)"));
    s->bind(1, partition_)
        .bind(2, session_)
        .bind(3, static_cast<std::int64_t>(windows_.windows))
        .bind(4, windows_.unit_score)
        .bind(5, windows_.coverage_slack)
        .bind(6, windows_.first_plan_time)
        .bind(7, windows_.last_plan_time);
    s->run();
    Statement& tag = writer.prepare(
        "INSERT INTO session_tags (partition_id, tag_key, value, session_id) "
        "VALUES (?1, ?2, ?3, ?4) ON CONFLICT DO NOTHING");
    for (const auto& [key, value] : tags_) {
      Use t(tag);
      t->bind(1, partition_).bind_view(2, key).bind_view(3, value).bind(4, session_);
      t->run();
    }
  }
  windows_ = {};
  tags_.clear();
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
    sql.append(
        "AND EXISTS (SELECT 1 FROM session_tags t WHERE t.partition_id = ?1 AND t.tag_key = ?2 "
        "AND t.value = ?3 AND t.session_id = a.session_id) ");
  } else if (range) {
    sql.append("AND a.first_plan_time >= ?2 AND a.last_plan_time < ?3 ");
  }
  sql.append("ORDER BY s.session");
  Use s(c.prepare(sql));
  s->bind(1, partition);
  if (tag) s->bind(2, tag->key).bind(3, tag->value);
  if (range) s->bind(2, range->start).bind(3, range->end);
  while (s->step()) {
    out.sessions.emplace_back(s->text(0));
    out.summaries.push_back(read_summary(*s, 1));
  }
  return out;
}

}  // namespace clearcert::calibration::sqlite
