#include "postgres/residual_windows.hpp"

#include <algorithm>
#include <numeric>
#include <string>
#include <tuple>

#include "clearcert/error.hpp"
#include "postgres/copy_in.hpp"
#include "session_summary.hpp"

namespace clearcert::calibration::postgres {

const std::vector<std::string_view>& residual_window_migration() {
  static const std::vector<std::string_view> kStatements = {
      // Ids in the heap's order for the rows there are, then in arrival order.
      R"sql(ALTER TABLE session_summaries ADD COLUMN id BIGINT GENERATED ALWAYS AS IDENTITY)sql",
      R"sql(ALTER TABLE session_summaries ADD CONSTRAINT session_summaries_id UNIQUE (id))sql",
      // The highest window stored: a batch looks up only its windows at or below it.
      R"sql(ALTER TABLE session_summaries ADD COLUMN last_window BIGINT NOT NULL DEFAULT -1)sql",
      // Fixed-width columns first, so that no row carries alignment padding.
      R"sql(CREATE TABLE residual_windows (
            session_id BIGINT NOT NULL,  -- session_summaries.id
            window_index BIGINT NOT NULL,
            day BIGINT NOT NULL,         -- session_summaries.first_day of the session
            plan_time_margin DOUBLE PRECISION NOT NULL,
            realized_certified_margin DOUBLE PRECISION NOT NULL,
            realized_distance DOUBLE PRECISION NOT NULL,
            plan_time DOUBLE PRECISION NOT NULL,
            received_at_unix_ms BIGINT NOT NULL,
            vehicle TEXT NOT NULL,
            site TEXT COLLATE "C" NOT NULL,
            city TEXT COLLATE "C" NOT NULL,
            PRIMARY KEY (session_id, window_index, day))
            PARTITION BY RANGE (day))sql",
      // Same lock, now making partitions of residual_windows.
      R"sql(CREATE OR REPLACE FUNCTION clearcert_residual_partition(d bigint) RETURNS void
            LANGUAGE plpgsql AS $$
            BEGIN
              PERFORM pg_advisory_xact_lock(1668047713, 2);
              EXECUTE format('CREATE TABLE IF NOT EXISTS %I PARTITION OF residual_windows '
                             'FOR VALUES FROM (%s) TO (%s)', 'residual_windows_' || d, d, d + 1);
            END $$)sql",
      R"sql(SELECT clearcert_residual_partition(d)
            FROM (SELECT DISTINCT day FROM residuals) AS u(d))sql",
      R"sql(INSERT INTO residual_windows
            SELECT s.id, r.window_index, r.day, r.plan_time_margin, r.realized_certified_margin,
                   r.realized_distance, r.plan_time, r.received_at_unix_ms, r.vehicle, r.site,
                   r.city
            FROM residuals r
            JOIN session_summaries s ON s.fingerprint = r.fingerprint
              AND s.statistic = r.statistic AND s.session = r.session
            ORDER BY s.id, r.window_index)sql",
      // As in migration 3: a window without a summary stops the migration, rolled back.
      R"sql(DO $$ BEGIN
              IF (SELECT count(*) FROM residuals) <> (SELECT count(*) FROM residual_windows) THEN
                RAISE EXCEPTION 'migration 4: residual windows without a session summary';
              END IF;
            END $$)sql",
      R"sql(UPDATE session_summaries s SET last_window = m.w
            FROM (SELECT session_id, MAX(window_index) AS w FROM residual_windows
                  GROUP BY session_id) m
            WHERE s.id = m.session_id)sql",
      R"sql(DROP TABLE residuals)sql",
      // Tags by session id: a new session's tags go in at the right end of their (key, value).
      R"sql(CREATE TABLE session_tags_by_id (
            tag_key TEXT COLLATE "C" NOT NULL,
            value TEXT COLLATE "C" NOT NULL,
            session_id BIGINT NOT NULL,  -- session_summaries.id
            PRIMARY KEY (tag_key, value, session_id)))sql",
      R"sql(INSERT INTO session_tags_by_id
            SELECT t.tag_key, t.value, s.id FROM session_tags t
            JOIN session_summaries s ON s.fingerprint = t.fingerprint
              AND s.statistic = t.statistic AND s.session = t.session
            ORDER BY 1, 2, 3)sql",
      R"sql(DROP TABLE session_tags)sql",
      R"sql(ALTER TABLE session_tags_by_id RENAME TO session_tags)sql",
      R"sql(ALTER INDEX session_tags_by_id_pkey RENAME TO session_tags_pkey)sql",
      // The rows with their names, in the columns of the table before (operators' SQL).
      R"sql(CREATE VIEW residuals AS
            SELECT s.fingerprint, s.statistic, s.session, w.window_index, w.vehicle,
                   w.plan_time_margin, w.realized_certified_margin, w.realized_distance,
                   w.plan_time, w.site, w.city, w.received_at_unix_ms, w.day
            FROM residual_windows w JOIN session_summaries s ON s.id = w.session_id)sql",
  };
  return kStatements;
}

namespace {

// What the store reads back for a value: −0.0 as 0.0, as SQLite does (postgres_store.cpp).
double as_read(double value) { return value == 0 ? 0.0 : value; }

// Byte order (std::string compares as unsigned char): the "C" collation of the keys.
int compare_session(const ResidualRecord& a, const ResidualRecord& b) {
  if (const int k = a.fingerprint.compare(b.fingerprint)) return k;
  if (const int k = a.statistic.compare(b.statistic)) return k;
  return a.session.compare(b.session);
}

// One session of the batch: its records are order[begin, end), by window.
struct Run {
  std::size_t begin = 0;
  std::size_t end = 0;
  std::int64_t id = 0;
  std::int64_t day = 0;
  bool create = false;  // its row is to be made (1.)
  bool known = false;   // its row was made (1.) or read (2.)
  bool retired = false;
  std::int64_t last_window = -1;                // the highest window stored before the batch (2.)
  SessionAccumulator stored;                    // what the windows to store add to its summary
  std::vector<std::string_view> sites, cities;  // their distinct tags, sorted
};

// $11 and $12 hold each session's tags as an array literal (connection.hpp, array_literal).
const std::string kSessionRows =
    "INSERT INTO session_summaries (fingerprint, statistic, session, windows, unit_score, "
    "coverage_slack, first_plan_time, last_plan_time, last_window, first_day, sites, cities) "
    "SELECT f, s, se, n, score, slack, t0, t1, w, $10, si::text[], ci::text[] "
    "FROM unnest($1::text[], $2::text[], $3::text[], $4::int8[], $5::float8[], $6::float8[], "
    "$7::float8[], $8::float8[], $9::int8[], $11::text[], $12::text[]) "
    "AS u(f, s, se, n, score, slack, t0, t1, w, si, ci) ";
const std::string kMade = "RETURNING fingerprint, statistic, session, id";

// Sessions taken as new: if one is stored, the INSERT fails with unique_violation.
const std::string kCreateNew = kSessionRows + kMade;
constexpr std::string_view kUniqueViolation = "23505";

// Sessions that may be stored: those come back in no row.
const std::string kCreate =
    kSessionRows + "ON CONFLICT (fingerprint, statistic, session) DO NOTHING " + kMade;

const std::string kLock =
    "SELECT a.fingerprint, a.statistic, a.session, a.id, a.first_day, a.retired::int4, "
    "a.last_window "
    "FROM session_summaries a JOIN unnest($1::text[], $2::text[], $3::text[]) AS u(f, s, se) "
    "ON a.fingerprint = u.f AND a.statistic = u.s AND a.session = u.se "
    "ORDER BY a.fingerprint, a.statistic, a.session FOR NO KEY UPDATE OF a";

// A probe of the primary key per window, whatever the planner estimates for the arrays (a
// LATERAL subquery with LIMIT is not flattened into a join that could scan a partition), and
// only the window's day partition (run-time pruning on u.d).
const std::string kStoredAlready =
    "SELECT u.id, u.w FROM unnest($1::int8[], $2::int8[], $3::int8[]) AS u(id, w, d) "
    "CROSS JOIN LATERAL (SELECT 1 FROM residual_windows r WHERE r.session_id = u.id "
    "AND r.window_index = u.w AND r.day = u.d LIMIT 1) AS stored";

// A session's tags change only when a window brings one it did not have (rarely).
const std::string kAddToSessions =
    "UPDATE session_summaries a SET windows = a.windows + u.n, "
    "unit_score = GREATEST(a.unit_score, u.score), "
    "coverage_slack = LEAST(a.coverage_slack, u.slack), "
    "first_plan_time = LEAST(a.first_plan_time, u.t0), "
    "last_plan_time = GREATEST(a.last_plan_time, u.t1), "
    "last_window = GREATEST(a.last_window, u.w), "
    "sites = CASE WHEN u.si::text[] <@ a.sites THEN a.sites ELSE ARRAY(SELECT DISTINCT x "
    "FROM unnest(a.sites || (u.si::text[] COLLATE \"C\")) AS x ORDER BY x) END, "
    "cities = CASE WHEN u.ci::text[] <@ a.cities THEN a.cities ELSE ARRAY(SELECT DISTINCT x "
    "FROM unnest(a.cities || (u.ci::text[] COLLATE \"C\")) AS x ORDER BY x) END "
    "FROM unnest($1::int8[], $2::int8[], $3::float8[], $4::float8[], $5::float8[], "
    "$6::float8[], $7::int8[], $8::text[], $9::text[]) "
    "AS u(id, n, score, slack, t0, t1, w, si, ci) WHERE a.id = u.id";

constexpr std::string_view kColumns =
    "session_id, window_index, day, plan_time_margin, realized_certified_margin, "
    "realized_distance, plan_time, received_at_unix_ms, vehicle, site, city";

}  // namespace

SubmitResult append_windows(Connection& c, std::span<const ResidualRecord> records,
                            std::int64_t today, std::int64_t now, KnownSessions& known,
                            SessionLookup lookup) {
  const std::size_t n = records.size();
  // Records by key; equal keys stay in batch order, so the first of them is the one kept.
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  const auto by_key = [&](std::uint32_t a, std::uint32_t b) {
    const int k = compare_session(records[a], records[b]);
    return k != 0 ? k < 0 : records[a].window < records[b].window;
  };
  // A shipper sends a session's windows in order: then the batch is sorted already.
  if (!std::is_sorted(order.begin(), order.end(), by_key)) {
    std::stable_sort(order.begin(), order.end(), by_key);
  }
  std::vector<char> keep(n, 0);  // by record: to be stored
  std::vector<Run> runs;
  for (std::size_t i = 0; i < n; ++i) {
    const ResidualRecord& r = records[order[i]];
    if (i == 0 || compare_session(r, records[order[i - 1]]) != 0) {
      runs.emplace_back();
      runs.back().begin = i;
      keep[order[i]] = 1;
    } else {
      keep[order[i]] = r.window != records[order[i - 1]].window ? 1 : 0;
    }
    runs.back().end = i + 1;
  }
  auto accumulate = [&](Run& run) {
    run.stored = {};
    run.sites.clear();
    run.cities.clear();
    try {
      const ResidualRecord* last = nullptr;  // a session's windows mostly share their tags
      for (std::size_t i = run.begin; i < run.end; ++i) {
        if (!keep[order[i]]) continue;
        const ResidualRecord& r = records[order[i]];
        run.stored.add(r.plan_time_margin, r.realized_certified_margin, r.realized_distance,
                       r.plan_time);
        if (last == nullptr || r.site != last->site) run.sites.emplace_back(r.site);
        if (last == nullptr || r.city != last->city) run.cities.emplace_back(r.city);
        last = &r;
      }
    } catch (const InvalidArgument& e) {  // a value the service's validation refuses (NaN)
      throw StoreError(c.name() + ": " + e.what());
    }
    for (auto* tags : {&run.sites, &run.cities}) {
      std::sort(tags->begin(), tags->end());  // byte order: the columns' "C" collation
      tags->erase(std::unique(tags->begin(), tags->end()), tags->end());
    }
  };
  for (Run& run : runs) accumulate(run);
  auto first = [&](const Run& run) -> const ResidualRecord& { return records[order[run.begin]]; };
  auto run_of = [&](std::string_view f, std::string_view s, std::string_view se) -> Run& {
    const auto at = std::lower_bound(runs.begin(), runs.end(), std::tie(f, s, se),
                                     [&](const Run& run, const auto& key) {
                                       const ResidualRecord& r = first(run);
                                       return std::tie(r.fingerprint, r.statistic, r.session) < key;
                                     });
    if (at == runs.end() || first(*at).fingerprint != f || first(*at).statistic != s ||
        first(*at).session != se) {
      throw StoreError(c.name() + ": a session row for a session not in the batch");
    }
    return *at;
  };
  // The names of the sessions `selected` keeps, as the first three parameters.
  auto keys = [&](auto selected) {
    std::size_t m = 0;
    for (const Run& run : runs) m += selected(run) ? 1 : 0;
    ArrayParam f(kText, m), s(kText, m), se(kText, m);
    for (const Run& run : runs) {
      if (!selected(run)) continue;
      f.add(std::string_view(first(run).fingerprint));
      s.add(std::string_view(first(run).statistic));
      se.add(std::string_view(first(run).session));
    }
    Params p;
    p.array(kTextArray, std::move(f))
        .array(kTextArray, std::move(s))
        .array(kTextArray, std::move(se));
    return p;
  };

  std::vector<std::uint64_t> session_keys;
  session_keys.reserve(runs.size());
  for (Run& run : runs) {
    const ResidualRecord& r = first(run);
    session_keys.push_back(KnownSessions::key(r.fingerprint, r.statistic, r.session));
    run.create = lookup == SessionLookup::kChecked || !known.contains(session_keys.back());
  }
  auto missed = [&](const char* why) {
    known.forget(session_keys);
    throw HintMissed(c.name() + ": " + why);
  };

  // 1. New sessions, with the summary of all their windows (rows in key order).
  std::size_t creating = 0;
  for (const Run& run : runs) creating += run.create ? 1 : 0;
  if (creating > 0) {
    const std::size_t m = creating;
    ArrayParam windows(kInt8, m), scores(kFloat8, m), slacks(kFloat8, m), firsts(kFloat8, m),
        lasts(kFloat8, m), highest(kInt8, m), sites(kText, m), cities(kText, m);
    for (const Run& run : runs) {
      if (!run.create) continue;
      sites.add(array_literal(run.sites));
      cities.add(array_literal(run.cities));
      highest.add(std::int64_t{records[order[run.end - 1]].window});
      windows.add(static_cast<std::int64_t>(run.stored.windows));
      scores.add(run.stored.unit_score);
      slacks.add(run.stored.coverage_slack);
      firsts.add(run.stored.first_plan_time);
      lasts.add(run.stored.last_plan_time);
    }
    Params p = keys([](const Run& run) { return run.create; });
    p.array(kInt8Array, std::move(windows))
        .array(kFloat8Array, std::move(scores))
        .array(kFloat8Array, std::move(slacks))
        .array(kFloat8Array, std::move(firsts))
        .array(kFloat8Array, std::move(lasts))
        .array(kInt8Array, std::move(highest))
        .int64(today)
        .array(kTextArray, std::move(sites))
        .array(kTextArray, std::move(cities));
    const bool checked = lookup == SessionLookup::kChecked;
    const Result made = [&] {
      try {
        return c.exec(checked ? kCreate : kCreateNew, p);
      } catch (const Error& e) {
        if (!checked && e.sqlstate() == kUniqueViolation) missed("a session thought new is stored");
        throw;
      }
    }();
    if (!checked && static_cast<std::size_t>(made.rows()) != creating) {
      throw StoreError(c.name() + ": an INSERT of new sessions made a different count");
    }
    for (int i = 0; i < made.rows(); ++i) {
      Run& run = run_of(made.text(i, 0), made.text(i, 1), made.text(i, 2));
      run.known = true;
      run.id = made.int64(i, 3);
      run.day = today;
    }
  }

  // 2. and 3. The sessions stored before: locked, and their windows already stored found.
  std::vector<std::size_t> existing;  // indexes into runs, by id
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (!runs[i].known) existing.push_back(i);
  }
  if (!existing.empty()) {
    const Result locked = c.exec(kLock, keys([](const Run& run) { return !run.known; }));
    if (static_cast<std::size_t>(locked.rows()) != existing.size()) {
      if (lookup == SessionLookup::kByHint) missed("a session thought stored is not");
      throw StoreError(c.name() + ": a session of the batch has no summary row");
    }
    std::size_t probes = 0;
    for (int i = 0; i < locked.rows(); ++i) {
      Run& run = run_of(locked.text(i, 0), locked.text(i, 1), locked.text(i, 2));
      run.known = true;
      run.id = locked.int64(i, 3);
      run.day = locked.int64(i, 4);
      run.retired = locked.int64(i, 5) != 0;
      run.last_window = locked.int64(i, 6);
      for (std::size_t j = run.begin; j < run.end; ++j) {
        // A retired session's windows are gone on purpose: nothing sent now is new.
        if (run.retired) keep[order[j]] = 0;
        probes += keep[order[j]] && records[order[j]].window <= run.last_window ? 1 : 0;
      }
    }
    std::sort(existing.begin(), existing.end(),
              [&](std::size_t a, std::size_t b) { return runs[a].id < runs[b].id; });
    if (probes > 0) {
      ArrayParam ids(kInt8, probes), windows(kInt8, probes), days(kInt8, probes);
      for (const std::size_t e : existing) {
        const Run& run = runs[e];
        for (std::size_t j = run.begin; j < run.end; ++j) {
          if (!keep[order[j]] || records[order[j]].window > run.last_window) continue;
          ids.add(run.id);
          windows.add(std::int64_t{records[order[j]].window});
          days.add(run.day);
        }
      }
      const Result found = c.exec(kStoredAlready, Params()
                                                      .array(kInt8Array, std::move(ids))
                                                      .array(kInt8Array, std::move(windows))
                                                      .array(kInt8Array, std::move(days)));
      for (int i = 0; i < found.rows(); ++i) {
        const std::int64_t id = found.int64(i, 0);
        const auto e =
            std::lower_bound(existing.begin(), existing.end(), id,
                             [&](std::size_t x, std::int64_t v) { return runs[x].id < v; });
        if (e == existing.end() || runs[*e].id != id) {
          throw StoreError(c.name() + ": a stored window of a session not in the batch");
        }
        const Run& run = runs[*e];
        const auto w = static_cast<std::uint32_t>(found.int64(i, 1));
        // The kept record of a window is the first of its window in the run.
        const auto at = std::lower_bound(
            order.begin() + static_cast<std::ptrdiff_t>(run.begin),
            order.begin() + static_cast<std::ptrdiff_t>(run.end), w,
            [&](std::uint32_t x, std::uint32_t v) { return records[x].window < v; });
        if (at != order.begin() + static_cast<std::ptrdiff_t>(run.end)) keep[*at] = 0;
      }
    }
    for (const std::size_t e : existing) accumulate(runs[e]);
  }

  // Every session of the batch has its row now (if the caller's commit fails, the next batch
  // finds the hint wrong).
  known.add(session_keys);

  // 4. The windows to store, in key order.
  std::uint64_t stored = 0;
  for (const char k : keep) stored += k ? 1 : 0;
  if (stored == 0) return {0, n};
  {
    CopyIn copy(c, "residual_windows", kColumns);
    for (const Run& run : runs) {
      for (std::size_t j = run.begin; j < run.end; ++j) {
        if (!keep[order[j]]) continue;
        const ResidualRecord& r = records[order[j]];
        copy.row(11).int64(run.id).int64(std::int64_t{r.window}).int64(run.day);
        copy.float8(as_read(r.plan_time_margin))
            .float8(as_read(r.realized_certified_margin))
            .float8(as_read(r.realized_distance))
            .float8(as_read(r.plan_time));
        copy.int64(now).text(r.vehicle).text(r.site).text(r.city);
      }
    }
    if (copy.finish() != stored) throw StoreError(c.name() + ": COPY stored a different count");
  }

  // 5. The summaries and tags of the sessions stored before.
  std::size_t updated = 0;
  for (const std::size_t e : existing) updated += runs[e].stored.windows > 0 ? 1 : 0;
  if (updated == 0) return {stored, n - stored};
  ArrayParam ids(kInt8, updated), windows(kInt8, updated), scores(kFloat8, updated),
      slacks(kFloat8, updated), firsts(kFloat8, updated), lasts(kFloat8, updated),
      highest(kInt8, updated), sites(kText, updated), cities(kText, updated);
  for (const std::size_t e : existing) {  // by id: the rows' lock order does not matter, held
    const Run& run = runs[e];
    if (run.stored.windows == 0) continue;
    // The batch's highest window is stored now, or was (then GREATEST keeps last_window).
    highest.add(std::int64_t{records[order[run.end - 1]].window});
    ids.add(run.id);
    windows.add(static_cast<std::int64_t>(run.stored.windows));
    scores.add(run.stored.unit_score);
    slacks.add(run.stored.coverage_slack);
    firsts.add(run.stored.first_plan_time);
    lasts.add(run.stored.last_plan_time);
    sites.add(array_literal(run.sites));
    cities.add(array_literal(run.cities));
  }
  // Its result is not needed: it goes out with the COMMIT (Connection::defer_exec).
  c.defer_exec(kAddToSessions, Params()
                                   .array(kInt8Array, std::move(ids))
                                   .array(kInt8Array, std::move(windows))
                                   .array(kFloat8Array, std::move(scores))
                                   .array(kFloat8Array, std::move(slacks))
                                   .array(kFloat8Array, std::move(firsts))
                                   .array(kFloat8Array, std::move(lasts))
                                   .array(kInt8Array, std::move(highest))
                                   .array(kTextArray, std::move(sites))
                                   .array(kTextArray, std::move(cities)));
  return {stored, n - stored};
}

}  // namespace clearcert::calibration::postgres
