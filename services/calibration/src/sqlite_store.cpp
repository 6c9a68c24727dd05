// ResidualStore on SQLite. Schema: docs/calibration-service.md ("Schema"). Every statement is
// prepared once per connection and bound; writes run on the one writer connection under a
// mutex, each call in one BEGIN IMMEDIATE transaction; reads lease a pooled connection.
#include "clearcert/calibration/sqlite_store.hpp"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string_view>
#include <vector>

#include "clearcert/error.hpp"
#include "retention.hpp"
#include "session_codec.hpp"
#include "sqlite/checkpointer.hpp"
#include "sqlite/connection.hpp"
#include "sqlite/monitor_tables.hpp"
#include "sqlite/session_summaries.hpp"

namespace clearcert::calibration {
namespace {

using sqlite::Connection;
using sqlite::Statement;
using sqlite::Transaction;
using sqlite::Use;

struct Migration {
  int version;
  std::string_view description;
  std::vector<std::string_view> statements;
};

// Append only: a released migration never changes; a new schema is a new entry.
const std::vector<Migration>& migrations() {
  static const std::vector<Migration> kMigrations = {
      {1,
       "residuals, immutable versions, aliases",
       {R"sql(CREATE TABLE residuals (
            fingerprint TEXT NOT NULL,
            statistic TEXT NOT NULL,
            session TEXT NOT NULL,
            window_index INTEGER NOT NULL,
            vehicle TEXT NOT NULL,
            plan_time_margin REAL NOT NULL,
            realized_certified_margin REAL NOT NULL,
            realized_distance REAL NOT NULL,
            plan_time REAL NOT NULL,
            site TEXT NOT NULL,
            city TEXT NOT NULL,
            received_at_unix_ms INTEGER NOT NULL,
            PRIMARY KEY (fingerprint, statistic, session, window_index)) WITHOUT ROWID)sql",
        R"sql(CREATE TABLE versions (
            fingerprint TEXT NOT NULL,
            version INTEGER NOT NULL,
            statistic TEXT NOT NULL,
            units INTEGER NOT NULL,
            windows INTEGER NOT NULL,
            created_at_unix_ms INTEGER NOT NULL,
            note TEXT NOT NULL,
            selection TEXT NOT NULL,
            PRIMARY KEY (fingerprint, version)) WITHOUT ROWID)sql",
        R"sql(CREATE INDEX versions_by_statistic ON versions (fingerprint, statistic, version))sql",
        R"sql(CREATE TABLE version_quantiles (
            fingerprint TEXT NOT NULL,
            version INTEGER NOT NULL,
            eta REAL NOT NULL,
            k INTEGER,
            q_hat REAL NOT NULL,
            PRIMARY KEY (fingerprint, version, eta),
            FOREIGN KEY (fingerprint, version) REFERENCES versions (fingerprint, version))
            WITHOUT ROWID)sql",
        R"sql(CREATE TABLE version_sessions (
            fingerprint TEXT NOT NULL,
            version INTEGER NOT NULL,
            sessions BLOB NOT NULL,  -- front-coded, see encode_sessions
            PRIMARY KEY (fingerprint, version),
            FOREIGN KEY (fingerprint, version) REFERENCES versions (fingerprint, version))
            WITHOUT ROWID)sql",
        R"sql(CREATE TABLE aliases (
            fingerprint TEXT NOT NULL,
            alias TEXT NOT NULL,
            version INTEGER NOT NULL,
            updated_at_unix_ms INTEGER NOT NULL,
            PRIMARY KEY (fingerprint, alias),
            FOREIGN KEY (fingerprint, version) REFERENCES versions (fingerprint, version))
            WITHOUT ROWID)sql",
        R"sql(CREATE TABLE alias_history (
            fingerprint TEXT NOT NULL,
            alias TEXT NOT NULL,
            version INTEGER NOT NULL,
            previous_version INTEGER,
            changed_at_unix_ms INTEGER NOT NULL))sql",
        // Immutability of versions, enforced by the database as well as by the code.
        R"sql(CREATE TRIGGER versions_no_update BEFORE UPDATE ON versions
            BEGIN SELECT RAISE(ABORT, 'calibration versions are immutable'); END)sql",
        R"sql(CREATE TRIGGER versions_no_delete BEFORE DELETE ON versions
            BEGIN SELECT RAISE(ABORT, 'calibration versions are immutable'); END)sql",
        R"sql(CREATE TRIGGER version_quantiles_no_update BEFORE UPDATE ON version_quantiles
            BEGIN SELECT RAISE(ABORT, 'calibration versions are immutable'); END)sql",
        R"sql(CREATE TRIGGER version_quantiles_no_delete BEFORE DELETE ON version_quantiles
            BEGIN SELECT RAISE(ABORT, 'calibration versions are immutable'); END)sql",
        R"sql(CREATE TRIGGER version_sessions_no_update BEFORE UPDATE ON version_sessions
            BEGIN SELECT RAISE(ABORT, 'calibration versions are immutable'); END)sql",
        R"sql(CREATE TRIGGER version_sessions_no_delete BEFORE DELETE ON version_sessions
            BEGIN SELECT RAISE(ABORT, 'calibration versions are immutable'); END)sql"}},
      // Residual keys become small integers. A text key (fingerprint, statistic, session,
      // window) puts each new session of a batch at its own place in the B-tree: about 6 us of
      // CPU per row in SQLite alone. Integer ids handed out in arrival order append instead
      // (about 2.5 us). The view keeps the old shape for operators' SQL.
      {2,
       "residual keys as partition and session ids",
       {R"sql(CREATE TABLE partitions (
            id INTEGER PRIMARY KEY,
            fingerprint TEXT NOT NULL,
            statistic TEXT NOT NULL,
            UNIQUE (fingerprint, statistic)))sql",
        R"sql(CREATE TABLE sessions (
            id INTEGER PRIMARY KEY,
            partition_id INTEGER NOT NULL REFERENCES partitions (id),
            session TEXT NOT NULL,
            UNIQUE (partition_id, session)))sql",
        // No foreign key on the hot table: the writer takes both ids from the tables above in
        // the same transaction, and a check per row would cost a lookup per row.
        R"sql(CREATE TABLE residual_windows (
            partition_id INTEGER NOT NULL,
            session_id INTEGER NOT NULL,
            window_index INTEGER NOT NULL,
            vehicle TEXT NOT NULL,
            plan_time_margin REAL NOT NULL,
            realized_certified_margin REAL NOT NULL,
            realized_distance REAL NOT NULL,
            plan_time REAL NOT NULL,
            site TEXT NOT NULL,
            city TEXT NOT NULL,
            received_at_unix_ms INTEGER NOT NULL,
            PRIMARY KEY (partition_id, session_id, window_index)) WITHOUT ROWID)sql",
        R"sql(INSERT INTO partitions (fingerprint, statistic)
            SELECT DISTINCT fingerprint, statistic FROM residuals ORDER BY 1, 2)sql",
        R"sql(INSERT INTO sessions (partition_id, session)
            SELECT DISTINCT p.id, r.session FROM residuals r
            JOIN partitions p ON p.fingerprint = r.fingerprint AND p.statistic = r.statistic
            ORDER BY 1, 2)sql",
        R"sql(INSERT INTO residual_windows
            SELECT p.id, s.id, r.window_index, r.vehicle, r.plan_time_margin,
                   r.realized_certified_margin, r.realized_distance, r.plan_time, r.site,
                   r.city, r.received_at_unix_ms
            FROM residuals r
            JOIN partitions p ON p.fingerprint = r.fingerprint AND p.statistic = r.statistic
            JOIN sessions s ON s.partition_id = p.id AND s.session = r.session)sql",
        R"sql(DROP TABLE residuals)sql",
        R"sql(CREATE VIEW residuals AS
            SELECT p.fingerprint, p.statistic, s.session, w.window_index, w.vehicle,
                   w.plan_time_margin, w.realized_certified_margin, w.realized_distance,
                   w.plan_time, w.site, w.city, w.received_at_unix_ms
            FROM residual_windows w
            JOIN partitions p ON p.id = w.partition_id
            JOIN sessions s ON s.id = w.session_id)sql"}},
      // A freeze reads one row per session instead of every window (session_summaries.hpp).
      {3, "per-session summaries and tags", sqlite::session_summary_migration()},
      // Retention: a session belongs to the UTC day its first window was stored on (days since
      // the epoch); a retired session's windows are deleted, its id, summary and tags stay.
      // Existing sessions get the day of their earliest stored window.
      {4,
       "session days and retirement, for retention",
       {R"sql(ALTER TABLE sessions ADD COLUMN first_day INTEGER NOT NULL DEFAULT 0)sql",
        R"sql(ALTER TABLE sessions ADD COLUMN retired INTEGER NOT NULL DEFAULT 0)sql",
        R"sql(UPDATE sessions SET first_day = COALESCE(
            (SELECT MIN(received_at_unix_ms) / 86400000 FROM residual_windows w
             WHERE w.partition_id = sessions.partition_id AND w.session_id = sessions.id), 0))sql",
        R"sql(CREATE INDEX sessions_live_by_day ON sessions (first_day) WHERE retired = 0)sql"}},
      // The coverage monitor's records and the units it took (sqlite/monitor_tables.hpp).
      {5, "coverage monitor", sqlite::monitor_migration()},
      // A new session wrote its summary and two session_tags rows (its site and its city);
      // the tags now go on the summary row (sqlite/session_summaries.hpp).
      {6, "session tags on the summary row", sqlite::tags_on_summary_migration()},
  };
  return kMigrations;
}

std::int64_t now_unix_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

void configure(Connection& c) {
  c.exec("PRAGMA journal_mode=WAL");
  c.exec("PRAGMA synchronous=FULL");  // an acknowledged commit is on disk
  c.exec("PRAGMA foreign_keys=ON");
}

// What a read connection of the pool serves: a lookup (an alias, a version) reads a few pages;
// a scan (a fingerprint's windows or summaries, a version's session list, a monitor's units)
// reads many in one transaction and revisits index pages, so its cache is larger. In WAL mode
// a connection drops its cache when it begins a read after another connection's commit
// (pagerBeginReadTransaction), and dropping a full 64 MiB cache takes milliseconds: lookups
// keep SQLite's default cache, on connections of their own. No memory map, for the same
// reason: SQLite unmaps the file at that moment too, which took 15–30 ms for the pages one
// scan of 250 MB had touched (docs/benchmarks.md, "Lookups after scans on SQLite").
enum class ReadKind { kLookup, kScan };

void configure_reader(Connection& c, ReadKind kind) {
  if (kind == ReadKind::kScan) c.exec("PRAGMA cache_size=-65536");
}

// The schema version the database holds: 0 before its first migration.
std::int64_t schema_version(Connection& c) {
  Transaction tx(c, Transaction::Kind::kRead);
  {
    Use t(c.prepare(
        "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = 'schema_migrations'"));
    if (!t->step() || t->int64(0) == 0) return 0;
  }
  Use q(c.prepare("SELECT COALESCE(MAX(version), 0) FROM schema_migrations"));
  return q->step() ? q->int64(0) : 0;
}

void migrate(Connection& c) {
  // A store at this build's schema opens without the write lock. A live server's writer holds
  // it nearly all the time under ingest, and a BEGIN IMMEDIATE waiting for it could see it
  // taken again at each commit until the busy timeout (clearcert-calibration --migrate-from
  // on a live store, say).
  if (schema_version(c) == migrations().back().version) return;
  c.exec(
      "CREATE TABLE IF NOT EXISTS schema_migrations (version INTEGER PRIMARY KEY, "
      "description TEXT NOT NULL, applied_at_unix_ms INTEGER NOT NULL)");
  Transaction tx(c, Transaction::Kind::kWrite);
  std::int64_t current = 0;
  {
    Use q(c.prepare("SELECT COALESCE(MAX(version), 0) FROM schema_migrations"));
    if (q->step()) current = q->int64(0);
  }
  const int latest = migrations().back().version;
  if (current > latest) {
    throw StoreError("sqlite: database schema version " + std::to_string(current) +
                     " is newer than this build's " + std::to_string(latest));
  }
  for (const Migration& m : migrations()) {
    if (m.version <= current) continue;
    for (std::string_view sql : m.statements) c.exec(sql);
    Use record(
        c.prepare("INSERT INTO schema_migrations (version, description, applied_at_unix_ms) "
                  "VALUES (?1, ?2, ?3)"));
    record->bind(1, std::int64_t{m.version}).bind(2, m.description).bind(3, now_unix_ms());
    record->run();
    c.exec("PRAGMA user_version=" + std::to_string(m.version));
  }
  tx.commit();
}

constexpr std::string_view kVersionColumns =
    "SELECT fingerprint, version, statistic, units, windows, created_at_unix_ms, note, selection "
    "FROM versions ";

VersionInfo read_version_row(const Statement& s) {
  VersionInfo v;
  v.fingerprint = s.text(0);
  v.version = static_cast<std::uint64_t>(s.int64(1));
  v.statistic = s.text(2);
  v.n = static_cast<std::uint64_t>(s.int64(3));
  v.windows = static_cast<std::uint64_t>(s.int64(4));
  v.created_at_unix_ms = s.int64(5);
  v.note = s.text(6);
  v.selection = s.text(7);
  return v;
}

// The id of the partition (fingerprint, statistic), nullopt before its first residual.
std::optional<std::int64_t> find_partition(Connection& c, const std::string& fingerprint,
                                           const std::string& statistic) {
  Use s(c.prepare("SELECT id FROM partitions WHERE fingerprint = ?1 AND statistic = ?2"));
  s->bind(1, fingerprint).bind(2, statistic);
  if (!s->step()) return std::nullopt;
  return s->int64(0);
}

class SqliteStore final : public ResidualStore {
 public:
  SqliteStore(std::filesystem::path path, const SqliteOptions& options)
      : path_(std::move(path)),
        busy_timeout_ms_(static_cast<int>(options.busy_timeout.count())),
        clock_(options.clock_unix_ms ? options.clock_unix_ms : now_unix_ms),
        writer_(path_, busy_timeout_ms_) {
    try {
      configure(writer_);  // SQLite reads the file first here
    } catch (const StoreError& e) {
      throw StoreError(path_.string() + ": " + e.what());  // "file is not a database"
    }
    migrate(writer_);
    // Each batch of a group runs in a savepoint, and SQLite keeps the first image of every
    // page a savepoint changes in a sub-journal. Past 64 KiB that journal spills to a
    // temporary file: two writes a page on the writer. In memory it holds what one batch
    // changes (about 0.6 MB for 1 000 rows of new sessions) and is emptied at each RELEASE.
    // It only undoes a savepoint: no crash recovery reads it. Set after the migrations, so
    // that their sorts over whole tables may still spill to disk.
    writer_.exec("PRAGMA temp_store=MEMORY");
    checkpointer_ = std::make_unique<sqlite::Checkpointer>(
        path_, writer_,
        sqlite::CheckpointPolicy{options.checkpoint_after_pages, options.checkpoint_inline_pages});
  }

  // Group commit: concurrent batches that arrive while a commit is in flight are written by
  // the next leader in ONE transaction and one fsync, each inside its own savepoint, so every
  // batch stays all-or-nothing and every caller returns only once its rows are durable.
  SubmitResult append_residuals(std::span<const ResidualRecord> records) override {
    PendingBatch me;
    me.records = records;
    std::unique_lock lock(queue_mutex_);
    queue_.push_back(&me);
    while (!me.done) {
      if (leader_active_) {
        queue_cv_.wait(lock);
        continue;
      }
      leader_active_ = true;
      std::vector<PendingBatch*> group;
      group.swap(queue_);
      lock.unlock();
      commit_group(group);
      lock.lock();
      for (PendingBatch* b : group) b->done = true;
      leader_active_ = false;
      queue_cv_.notify_all();
    }
    if (me.error) std::rethrow_exception(me.error);
    return me.result;
  }

  WindowSet list_windows(const std::string& fingerprint, const std::string& statistic,
                         const SessionSelection& selection) override {
    Lease c(*this, ReadKind::kScan);
    Transaction tx(*c, Transaction::Kind::kRead);
    WindowSet out;
    const std::optional<std::int64_t> partition = find_partition(*c, fingerprint, statistic);
    if (partition) {
      if (const auto* list = std::get_if<SessionList>(&selection)) {
        out = listed_windows(*c, *partition, list->sessions);
      } else {
        out = partition_windows(*c, *partition, selection);
      }
    }
    tx.commit();
    return out;
  }

  SessionSummaries list_session_summaries(const std::string& fingerprint,
                                          const std::string& statistic,
                                          const SessionSelection& selection) override {
    Lease c(*this, ReadKind::kScan);
    Transaction tx(*c, Transaction::Kind::kRead);
    const std::optional<std::int64_t> partition = find_partition(*c, fingerprint, statistic);
    SessionSummaries out;
    if (partition) out = sqlite::read_session_summaries(*c, *partition, selection);
    tx.commit();
    return out;
  }

  NumberedSessionSummaries list_session_summaries_by_id(
      const std::string& fingerprint, const std::string& statistic, const TimeRange& range,
      std::uint64_t after, std::span<const std::uint64_t> ids) override {
    Lease c(*this, ReadKind::kScan);
    Transaction tx(*c, Transaction::Kind::kRead);
    const std::optional<std::int64_t> partition = find_partition(*c, fingerprint, statistic);
    NumberedSessionSummaries out;
    if (partition) {
      out = sqlite::read_session_summaries_by_id(*c, *partition, range, after, ids);
    }
    {
      Use newest(c->prepare("SELECT coalesce(max(id), 0) FROM sessions"));
      newest->step();
      out.newest = static_cast<std::uint64_t>(newest->int64(0));
    }
    tx.commit();
    return out;
  }

  std::uint64_t create_version(const VersionInfo& v) override {
    std::lock_guard lock(write_mutex_);
    Transaction tx(writer_, Transaction::Kind::kWrite);
    std::int64_t number = 1;
    {
      Use next(writer_.prepare(
          "SELECT COALESCE(MAX(version), 0) + 1 FROM versions WHERE fingerprint = ?1"));
      next->bind(1, v.fingerprint);
      if (next->step()) number = next->int64(0);
    }
    {
      Use insert(writer_.prepare(
          "INSERT INTO versions (fingerprint, version, statistic, units, windows, "
          "created_at_unix_ms, note, selection) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)"));
      insert->bind(1, v.fingerprint)
          .bind(2, number)
          .bind(3, v.statistic)
          .bind(4, static_cast<std::int64_t>(v.n))
          .bind(5, static_cast<std::int64_t>(v.windows))
          .bind(6, v.created_at_unix_ms)
          .bind(7, v.note)
          .bind(8, v.selection);
      insert->run();
    }
    Statement& quantile = writer_.prepare(
        "INSERT INTO version_quantiles (fingerprint, version, eta, k, q_hat) "
        "VALUES (?1, ?2, ?3, ?4, ?5)");
    for (const Quantile& q : v.quantiles) {
      Use s(quantile);
      s->bind(1, v.fingerprint).bind(2, number).bind(3, q.eta).bind(5, q.q_hat);
      if (q.k) {
        s->bind(4, static_cast<std::int64_t>(*q.k));
      } else {
        s->bind_null(4);
      }
      s->run();
    }
    {
      Use sessions(writer_.prepare(
          "INSERT INTO version_sessions (fingerprint, version, sessions) VALUES (?1, ?2, ?3)"));
      sessions->bind(1, v.fingerprint).bind(2, number).bind_blob(3, encode_sessions(v.sessions));
      sessions->run();
    }
    tx.commit();
    return static_cast<std::uint64_t>(number);
  }

  std::optional<VersionInfo> get_version(const std::string& fingerprint,
                                         std::uint64_t version) override {
    Lease c(*this);
    Transaction tx(*c, Transaction::Kind::kRead);
    Use s(c->prepare(std::string(kVersionColumns) + "WHERE fingerprint = ?1 AND version = ?2"));
    s->bind(1, fingerprint).bind(2, static_cast<std::int64_t>(version));
    std::optional<VersionInfo> out;
    if (s->step()) out = with_quantiles(*c, read_version_row(*s));
    return out;
  }

  std::optional<VersionInfo> latest_version(const std::string& fingerprint,
                                            const std::optional<std::string>& statistic) override {
    Lease c(*this);
    Transaction tx(*c, Transaction::Kind::kRead);
    std::optional<VersionInfo> out;
    if (statistic) {
      Use s(c->prepare(std::string(kVersionColumns) +
                       "WHERE fingerprint = ?1 AND statistic = ?2 ORDER BY version DESC LIMIT 1"));
      s->bind(1, fingerprint).bind(2, *statistic);
      if (s->step()) out = read_version_row(*s);
    } else {
      Use s(c->prepare(std::string(kVersionColumns) +
                       "WHERE fingerprint = ?1 ORDER BY version DESC LIMIT 1"));
      s->bind(1, fingerprint);
      if (s->step()) out = read_version_row(*s);
    }
    if (out) out = with_quantiles(*c, std::move(*out));
    return out;
  }

  std::vector<VersionInfo> list_versions(const std::string& fingerprint) override {
    Lease c(*this);
    Transaction tx(*c, Transaction::Kind::kRead);
    std::vector<VersionInfo> out;
    {
      Use s(c->prepare(std::string(kVersionColumns) + "WHERE fingerprint = ?1 ORDER BY version"));
      s->bind(1, fingerprint);
      while (s->step()) out.push_back(read_version_row(*s));
    }
    for (VersionInfo& v : out) v = with_quantiles(*c, std::move(v));
    return out;
  }

  std::vector<std::string> version_sessions(const std::string& fingerprint,
                                            std::uint64_t version) override {
    Lease c(*this, ReadKind::kScan);
    Transaction tx(*c, Transaction::Kind::kRead);
    Use s(c->prepare(
        "SELECT sessions FROM version_sessions WHERE fingerprint = ?1 AND version = ?2"));
    s->bind(1, fingerprint).bind(2, static_cast<std::int64_t>(version));
    if (!s->step()) throw NotFound("version " + std::to_string(version) + " not found");
    return decode_sessions(s->text(0), "sqlite");
  }

  std::optional<std::uint64_t> set_alias(const std::string& fingerprint, const std::string& alias,
                                         std::uint64_t version) override {
    std::lock_guard lock(write_mutex_);
    Transaction tx(writer_, Transaction::Kind::kWrite);
    {
      Use exists(writer_.prepare("SELECT 1 FROM versions WHERE fingerprint = ?1 AND version = ?2"));
      exists->bind(1, fingerprint).bind(2, static_cast<std::int64_t>(version));
      if (!exists->step()) {
        throw NotFound("version " + std::to_string(version) + " of fingerprint " + fingerprint +
                       " does not exist");
      }
    }
    const std::optional<std::uint64_t> previous = alias_of(writer_, fingerprint, alias);
    const std::int64_t now = clock_();
    {
      Use upsert(writer_.prepare(
          "INSERT INTO aliases (fingerprint, alias, version, updated_at_unix_ms) "
          "VALUES (?1, ?2, ?3, ?4) ON CONFLICT (fingerprint, alias) DO UPDATE SET "
          "version = excluded.version, updated_at_unix_ms = excluded.updated_at_unix_ms"));
      upsert->bind(1, fingerprint).bind(2, alias).bind(3, static_cast<std::int64_t>(version));
      upsert->bind(4, now);
      upsert->run();
    }
    {
      Use history(writer_.prepare(
          "INSERT INTO alias_history (fingerprint, alias, version, previous_version, "
          "changed_at_unix_ms) VALUES (?1, ?2, ?3, ?4, ?5)"));
      history->bind(1, fingerprint).bind(2, alias).bind(3, static_cast<std::int64_t>(version));
      if (previous) {
        history->bind(4, static_cast<std::int64_t>(*previous));
      } else {
        history->bind_null(4);
      }
      history->bind(5, now);
      history->run();
    }
    tx.commit();
    return previous;
  }

  std::optional<std::uint64_t> get_alias(const std::string& fingerprint,
                                         const std::string& alias) override {
    Lease c(*this);
    Transaction tx(*c, Transaction::Kind::kRead);
    return alias_of(*c, fingerprint, alias);
  }

  std::vector<std::pair<std::string, std::uint64_t>> list_aliases(
      const std::string& fingerprint) override {
    Lease c(*this);
    Transaction tx(*c, Transaction::Kind::kRead);
    Use s(c->prepare("SELECT alias, version FROM aliases WHERE fingerprint = ?1 ORDER BY alias"));
    s->bind(1, fingerprint);
    std::vector<std::pair<std::string, std::uint64_t>> out;
    while (s->step()) out.emplace_back(s->text(0), static_cast<std::uint64_t>(s->int64(1)));
    return out;
  }

  std::optional<MonitorRecord> load_monitor(const std::string& fingerprint,
                                            const std::string& alias, std::uint64_t version,
                                            bool with_units) override {
    Lease c(*this, ReadKind::kScan);
    Transaction tx(*c, Transaction::Kind::kRead);
    return sqlite::load_monitor(*c, fingerprint, alias, version, with_units);
  }

  bool save_monitor(const MonitorRecord& record,
                    std::span<const MonitorUnit> new_units) override {
    std::lock_guard lock(write_mutex_);
    Transaction tx(writer_, Transaction::Kind::kWrite);
    if (!sqlite::save_monitor(writer_, record, new_units, clock_())) return false;
    tx.commit();
    return true;
  }

  std::vector<std::pair<std::string, std::uint64_t>> alias_targets(
      const std::string& alias) override {
    Lease c(*this);
    Transaction tx(*c, Transaction::Kind::kRead);
    return sqlite::alias_targets(*c, alias);
  }

  StoreStats stats() override {
    StoreStats out;
    {
      Lease c(*this);
      Transaction tx(*c, Transaction::Kind::kRead);
      Use s(c->prepare(
          "SELECT fingerprint, MAX(version) FROM versions GROUP BY fingerprint ORDER BY 1"));
      while (s->step()) {
        out.versions.emplace_back(s->text(0), static_cast<std::uint64_t>(s->int64(1)));
      }
    }
    std::uint64_t bytes = 0;
    for (const char* suffix : {"", "-wal"}) {
      std::error_code ec;
      const auto size = std::filesystem::file_size(path_.string() + suffix, ec);
      if (!ec) bytes += size;
    }
    out.bytes = bytes;
    return out;
  }

  // Each batch of sessions is one transaction, so appends (which wait for the writer) are
  // held up for one batch at a time, not for the whole pass.
  RetireResult retire_windows_before(std::int64_t first_kept_day) override {
    constexpr std::int64_t kSessionsPerTransaction = 256;
    RetireResult out;
    for (;;) {
      std::lock_guard lock(write_mutex_);
      Transaction tx(writer_, Transaction::Kind::kWrite);
      std::vector<std::pair<std::int64_t, std::int64_t>> batch;  // (partition, session)
      {
        Use s(writer_.prepare(
            "SELECT partition_id, id FROM sessions WHERE retired = 0 AND first_day < ?1 "
            "ORDER BY first_day LIMIT ?2"));
        s->bind(1, first_kept_day).bind(2, kSessionsPerTransaction);
        while (s->step()) batch.emplace_back(s->int64(0), s->int64(1));
      }
      if (batch.empty()) return out;
      Statement& drop = writer_.prepare(
          "DELETE FROM residual_windows WHERE partition_id = ?1 AND session_id = ?2");
      Statement& retire = writer_.prepare("UPDATE sessions SET retired = 1 WHERE id = ?1");
      for (const auto& [partition, session] : batch) {
        {
          Use d(drop);
          d->bind(1, partition).bind(2, session);
          d->run();
          out.windows += static_cast<std::uint64_t>(sqlite3_changes(writer_.handle()));
        }
        Use r(retire);
        r->bind(1, session);
        r->run();
      }
      tx.commit();
      out.sessions += batch.size();
    }
  }

 private:
  struct PendingBatch {
    std::span<const ResidualRecord> records;
    SubmitResult result;
    std::exception_ptr error;
    bool done = false;
  };

  // The id of a partition (fingerprint, statistic) and of a session in it, made on first use
  // inside the caller's transaction (a rolled-back batch takes its new ids with it).
  std::int64_t partition_id(std::string_view fingerprint, std::string_view statistic) {
    {
      Use find(
          writer_.prepare("SELECT id FROM partitions WHERE fingerprint = ?1 AND statistic = ?2"));
      find->bind_view(1, fingerprint).bind_view(2, statistic);
      if (find->step()) return find->int64(0);
    }
    Use add(writer_.prepare("INSERT INTO partitions (fingerprint, statistic) VALUES (?1, ?2)"));
    add->bind_view(1, fingerprint).bind_view(2, statistic);
    add->run();
    return sqlite3_last_insert_rowid(writer_.handle());
  }

  // A new session belongs to `day` (the batch's day of arrival) from now on. `run` starts
  // with the session's stored tag lists.
  struct SessionId {
    std::int64_t id = 0;
    bool retired = false;
  };
  SessionId start_run(std::int64_t partition, std::string_view session, std::int64_t day,
                      sqlite::SessionRun& run) {
    {
      Use find(
          writer_.prepare("SELECT s.id, s.retired, a.sites, a.cities FROM sessions s "
                          "LEFT JOIN session_summaries a ON a.partition_id = s.partition_id "
                          "AND a.session_id = s.id WHERE s.partition_id = ?1 AND s.session = ?2"));
      find->bind(1, partition).bind_view(2, session);
      if (find->step()) {
        const SessionId found{find->int64(0), find->int64(1) != 0};
        run.start(partition, found.id, find->text(2), find->text(3));  // NULL reads as ""
        return found;
      }
    }
    Use add(writer_.prepare(
        "INSERT INTO sessions (partition_id, session, first_day) VALUES (?1, ?2, ?3)"));
    add->bind(1, partition).bind_view(2, session).bind(3, day);
    add->run();
    const SessionId made{sqlite3_last_insert_rowid(writer_.handle()), false};
    run.start(partition, made.id, {}, {});
    return made;
  }

  void insert_batch(PendingBatch& b, std::int64_t received) {
    Statement& insert = writer_.prepare(
        "INSERT INTO residual_windows (partition_id, session_id, window_index, vehicle, "
        "plan_time_margin, realized_certified_margin, realized_distance, plan_time, site, city, "
        "received_at_unix_ms) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11) "
        "ON CONFLICT DO NOTHING");
    // A batch holds runs of one session's windows: the ids are looked up once per run.
    const ResidualRecord* run = nullptr;
    std::int64_t partition = 0;
    SessionId session;
    sqlite::SessionRun inserted;  // what the run adds to its session's summary
    for (const ResidualRecord& r : b.records) {
      const bool same_partition =
          run && r.fingerprint == run->fingerprint && r.statistic == run->statistic;
      if (!same_partition) partition = partition_id(r.fingerprint, r.statistic);
      if (!same_partition || r.session != run->session) {
        inserted.flush(writer_);
        session = start_run(partition, r.session, utc_day(received), inserted);
      }
      run = &r;
      if (session.retired) {  // its windows are gone on purpose: nothing sent now is new
        ++b.result.duplicates;
        continue;
      }
      Use s(insert);  // the records outlive the step: bind their strings without copies
      s->bind(1, partition)
          .bind(2, session.id)
          .bind(3, std::int64_t{r.window})
          .bind_view(4, r.vehicle)
          .bind(5, r.plan_time_margin)
          .bind(6, r.realized_certified_margin)
          .bind(7, r.realized_distance)
          .bind(8, r.plan_time)
          .bind_view(9, r.site)
          .bind_view(10, r.city)
          .bind(11, received);
      s->run();
      if (sqlite3_changes(writer_.handle()) > 0) {
        ++b.result.stored;
        inserted.add(r);
      } else {
        ++b.result.duplicates;
      }
    }
    inserted.flush(writer_);
  }

  void commit_group(const std::vector<PendingBatch*>& group) {
    const std::int64_t received = clock_();
    std::lock_guard lock(write_mutex_);
    try {
      Transaction tx(writer_, Transaction::Kind::kWrite);
      for (PendingBatch* b : group) {
        Use(writer_.prepare("SAVEPOINT batch"))->run();
        try {
          insert_batch(*b, received);
          Use(writer_.prepare("RELEASE batch"))->run();
        } catch (const StoreError&) {
          b->error = std::current_exception();
          b->result = {};
          Use(writer_.prepare("ROLLBACK TO batch"))->run();
          Use(writer_.prepare("RELEASE batch"))->run();
        }
      }
      tx.commit();
    } catch (const StoreError&) {
      // Nothing of the group is stored: every batch fails.
      for (PendingBatch* b : group) {
        if (!b->error) b->error = std::current_exception();
        b->result = {};
      }
    }
  }

  // A read connection of `kind` borrowed from its pool for one call.
  class Lease {
   public:
    explicit Lease(SqliteStore& store, ReadKind kind = ReadKind::kLookup)
        : store_(store), pool_(kind == ReadKind::kScan ? store.scan_pool_ : store.lookup_pool_) {
      std::lock_guard lock(store_.pool_mutex_);
      if (!pool_.empty()) {
        c_ = std::move(pool_.back());
        pool_.pop_back();
      }
      if (!c_) {
        c_ = std::make_unique<Connection>(store_.path_, store_.busy_timeout_ms_);
        configure_reader(*c_, kind);
      }
    }
    ~Lease() {
      std::lock_guard lock(store_.pool_mutex_);
      pool_.push_back(std::move(c_));
    }
    Connection& operator*() { return *c_; }
    Connection* operator->() { return c_.get(); }

   private:
    SqliteStore& store_;
    std::vector<std::unique_ptr<Connection>>& pool_;
    std::unique_ptr<Connection> c_;
  };

  // What read_window reads: the first columns of every window query.
  static constexpr std::string_view kWindowColumns =
      "SELECT session_id, window_index, plan_time_margin, realized_certified_margin, "
      "realized_distance";

  static StoredWindow read_window(const Statement& s, std::size_t unit) {
    return {unit, static_cast<std::uint32_t>(s.int64(1)), s.real(2), s.real(3), s.real(4)};
  }

  // The listed sessions that have windows, one index lookup and one range scan each.
  static WindowSet listed_windows(Connection& c, std::int64_t partition,
                                  std::vector<std::string> sessions) {
    std::sort(sessions.begin(), sessions.end());
    sessions.erase(std::unique(sessions.begin(), sessions.end()), sessions.end());
    Statement& find = c.prepare("SELECT id FROM sessions WHERE partition_id = ?1 AND session = ?2");
    Statement& rows =
        c.prepare(std::string(kWindowColumns) +
                  " FROM residual_windows WHERE partition_id = ?1 AND session_id = ?2 "
                  "ORDER BY window_index");
    WindowSet out;
    for (std::string& session : sessions) {
      std::int64_t id = 0;
      {
        Use f(find);
        f->bind(1, partition).bind(2, session);
        if (!f->step()) continue;
        id = f->int64(0);
      }
      Use r(rows);
      r->bind(1, partition).bind(2, id);
      bool first = true;
      while (r->step()) {
        if (first) out.sessions.push_back(std::move(session));
        first = false;
        out.windows.push_back(read_window(*r, out.sessions.size() - 1));
      }
    }
    return out;
  }

  // Every session of the partition that the selection (all, a tag, a time range) keeps, in
  // name order. Session ids follow arrival, not names, and a seek per session would cost more
  // than all the rest, so: the names come in order from their index, the windows in id order
  // from one sequential scan, and a counting sort puts them in name order.
  static WindowSet partition_windows(Connection& c, std::int64_t partition,
                                     const SessionSelection& selection) {
    WindowSet out;
    std::vector<std::pair<std::int64_t, std::size_t>> by_id;  // (session id, unit), by id
    {
      // Sized up front: on this VM a page fault costs more than the row that touches it.
      Use s(c.prepare("SELECT COUNT(*) FROM sessions WHERE partition_id = ?1"));
      s->bind(1, partition);
      const auto sessions = static_cast<std::size_t>(s->step() ? s->int64(0) : 0);
      out.sessions.reserve(sessions);
      by_id.reserve(sessions);
    }
    {
      Use s(c.prepare("SELECT id, session FROM sessions WHERE partition_id = ?1 ORDER BY session"));
      s->bind(1, partition);
      while (s->step()) {
        by_id.emplace_back(s->int64(0), out.sessions.size());
        out.sessions.emplace_back(s->text(1));
      }
    }
    std::sort(by_id.begin(), by_id.end());

    // One pass in id order. StoredWindow::unit holds the position in by_id for now.
    const auto* tag = std::get_if<TagSelection>(&selection);
    const auto* range = std::get_if<TimeRange>(&selection);
    // Column names cannot be bound; the tag key picks one of two fixed statements.
    const std::string filter = tag     ? (tag->key == "city" ? ", city" : ", site")
                               : range ? ", plan_time"
                                       : "";
    const std::size_t n = by_id.size();
    std::vector<std::size_t> count(n, 0);
    std::vector<char> kept(n, tag || range ? 0 : 1);
    std::vector<double> earliest(range ? n : 0, std::numeric_limits<double>::infinity());
    std::vector<double> latest(range ? n : 0, -std::numeric_limits<double>::infinity());
    std::vector<StoredWindow> rows;
    rows.reserve(n);
    {
      Use s(c.prepare(std::string(kWindowColumns) + filter +
                      " FROM residual_windows WHERE partition_id = ?1 "
                      "ORDER BY session_id, window_index"));
      s->bind(1, partition);
      std::size_t p = 0;
      while (s->step()) {
        const std::int64_t id = s->int64(0);
        while (p < n && by_id[p].first < id) ++p;  // ids ascend: a merge, no search
        if (p == n || by_id[p].first != id) {
          throw StoreError("sqlite: a residual window of unknown session id " + std::to_string(id));
        }
        rows.push_back(read_window(*s, p));
        ++count[p];
        if (tag && s->text(5) == tag->value) kept[p] = 1;
        if (range) {
          earliest[p] = std::min(earliest[p], s->real(5));
          latest[p] = std::max(latest[p], s->real(5));
        }
      }
    }
    if (range) {
      for (std::size_t p = 0; p < n; ++p) {
        kept[p] = earliest[p] >= range->start && latest[p] < range->end;
      }
    }

    // Where each kept session's windows start, in name order; drop the others.
    std::vector<std::size_t> position(n);  // unit -> position in by_id
    for (std::size_t p = 0; p < n; ++p) position[by_id[p].second] = p;
    std::vector<std::size_t> first(n);     // by position
    std::vector<std::size_t> renumber(n);  // by position
    std::size_t units = 0;
    std::size_t total = 0;
    for (std::size_t u = 0; u < n; ++u) {
      const std::size_t p = position[u];
      if (!kept[p] || count[p] == 0) continue;
      renumber[p] = units;
      first[p] = total;
      total += count[p];
      if (units != u) out.sessions[units] = std::move(out.sessions[u]);
      ++units;
    }
    out.sessions.resize(units);
    // A session's windows come in window order, so filling its slots in order keeps it.
    out.windows.resize(total);
    for (StoredWindow& w : rows) {
      const std::size_t p = w.unit;
      if (!kept[p]) continue;
      w.unit = renumber[p];
      out.windows[first[p]++] = w;
    }
    return out;
  }

  static std::optional<std::uint64_t> alias_of(Connection& c, const std::string& fingerprint,
                                               const std::string& alias) {
    Use s(c.prepare("SELECT version FROM aliases WHERE fingerprint = ?1 AND alias = ?2"));
    s->bind(1, fingerprint).bind(2, alias);
    if (!s->step()) return std::nullopt;
    return static_cast<std::uint64_t>(s->int64(0));
  }

  static VersionInfo with_quantiles(Connection& c, VersionInfo v) {
    Use s(c.prepare(
        "SELECT eta, k, q_hat FROM version_quantiles WHERE fingerprint = ?1 AND version = ?2 "
        "ORDER BY eta DESC"));
    s->bind(1, v.fingerprint).bind(2, static_cast<std::int64_t>(v.version));
    while (s->step()) {
      Quantile q;
      q.eta = s->real(0);
      if (!s->is_null(1)) q.k = static_cast<std::uint64_t>(s->int64(1));
      q.q_hat = s->real(2);
      v.quantiles.push_back(q);
    }
    return v;
  }

  std::filesystem::path path_;
  int busy_timeout_ms_;
  std::function<std::int64_t()> clock_;
  std::mutex write_mutex_;
  Connection writer_;
  std::unique_ptr<sqlite::Checkpointer> checkpointer_;  // after writer_: removed before it
  std::mutex pool_mutex_;
  std::vector<std::unique_ptr<Connection>> lookup_pool_, scan_pool_;  // by ReadKind
  std::mutex queue_mutex_;  // the group-commit queue
  std::condition_variable queue_cv_;
  std::vector<PendingBatch*> queue_;
  bool leader_active_ = false;
};

}  // namespace

std::unique_ptr<ResidualStore> open_sqlite_store(const std::filesystem::path& database,
                                                 const SqliteOptions& options) {
  return std::make_unique<SqliteStore>(database, options);
}

void backup_sqlite_database(const std::filesystem::path& database,
                            const std::filesystem::path& destination) {
  // Opening a missing file would create it, and the backup of that empty database succeed.
  require(std::filesystem::is_regular_file(database), "database",
          database.string() + " does not exist: nothing to back up");
  Connection source(database, 5000);
  bool store = false;
  try {
    store = schema_version(source) > 0;
  } catch (const StoreError&) {  // "file is not a database"
  }
  require(store, "database", database.string() + " is not a calibration store");
  // Into a file beside the destination, renamed once complete: a backup cut short is never
  // taken for one.
  const std::filesystem::path partial = destination.string() + ".partial";
  std::filesystem::remove(partial);
  {
    Connection target(partial, 5000);
    sqlite3_backup* backup = sqlite3_backup_init(target.handle(), "main", source.handle(), "main");
    if (!backup) sqlite::fail(target.handle(), "backup_init");
    // One step copies everything inside one read transaction: in WAL mode it does not block
    // writers, and (unlike a copy in several steps) it cannot be restarted forever by them.
    int rc;
    while ((rc = sqlite3_backup_step(backup, -1)) == SQLITE_BUSY || rc == SQLITE_LOCKED) {
      sqlite3_sleep(5);
    }
    sqlite3_backup_finish(backup);
    if (rc != SQLITE_DONE) sqlite::fail(target.handle(), "backup_step");
  }
  std::filesystem::rename(partial, destination);
}

int sqlite_schema_version() { return migrations().back().version; }

}  // namespace clearcert::calibration
