// ResidualStore on PostgreSQL. The schema mirrors the SQLite store's (docs/calibration-service.md,
// "Schema") with text keys in the "C" collation, so every ORDER BY is byte order, as SQLite's
// memcmp. Every call leases one pooled connection and runs one transaction: writes in READ
// COMMITTED (a conflicting concurrent insert waits for the other transaction, then counts as a
// duplicate), reads in REPEATABLE READ READ ONLY (one snapshot for all their statements).
// Creating a version and moving an alias NOTIFY the other servers on the database in their
// transaction (postgres/listener.hpp). When the server cannot be reached, calls throw
// StoreUnavailable; pooled connections are made again, and the schema migrated, when a call
// finds it back.
#include "clearcert/calibration/postgres_store.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <limits>
#include <mutex>
#include <optional>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <unordered_map>
#include <vector>

#include "postgres/connection.hpp"
#include "postgres/listener.hpp"
#include "postgres/monitor_tables.hpp"
#include "postgres/residual_partitions.hpp"
#include "postgres/residual_windows.hpp"
#include "postgres/session_summaries.hpp"
#include "retention.hpp"
#include "session_codec.hpp"

namespace clearcert::calibration {
namespace {

using postgres::ArrayParam;
using postgres::Connection;
using postgres::Params;
using postgres::Result;
using postgres::Transaction;

struct Migration {
  int version;
  std::string_view description;
  std::vector<std::string_view> statements;
};

// Append only: a released migration never changes; a new schema is a new entry.
const std::vector<Migration>& migrations() {
  static const std::vector<Migration> kMigrations = {
      {1,
       "residuals, immutable versions, version counters, aliases",
       {R"sql(CREATE TABLE residuals (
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
            PRIMARY KEY (fingerprint, statistic, session, window_index)))sql",
        R"sql(CREATE TABLE versions (
            fingerprint TEXT COLLATE "C" NOT NULL,
            version BIGINT NOT NULL,
            statistic TEXT COLLATE "C" NOT NULL,
            units BIGINT NOT NULL,
            windows BIGINT NOT NULL,
            created_at_unix_ms BIGINT NOT NULL,
            note TEXT NOT NULL,
            selection TEXT NOT NULL,
            PRIMARY KEY (fingerprint, version)))sql",
        R"sql(CREATE INDEX versions_by_statistic ON versions (fingerprint, statistic, version))sql",
        // The last version number of each fingerprint. Its row lock, held from the increment
        // to the commit, serializes concurrent freezes of one fingerprint across servers; a
        // rolled-back freeze rolls its increment back too, so numbers have no gaps.
        R"sql(CREATE TABLE version_counters (
            fingerprint TEXT COLLATE "C" PRIMARY KEY,
            last_version BIGINT NOT NULL))sql",
        R"sql(CREATE TABLE version_quantiles (
            fingerprint TEXT COLLATE "C" NOT NULL,
            version BIGINT NOT NULL,
            eta DOUBLE PRECISION NOT NULL,
            k BIGINT,
            q_hat DOUBLE PRECISION NOT NULL,
            PRIMARY KEY (fingerprint, version, eta),
            FOREIGN KEY (fingerprint, version) REFERENCES versions (fingerprint, version)))sql",
        R"sql(CREATE TABLE version_sessions (
            fingerprint TEXT COLLATE "C" NOT NULL,
            version BIGINT NOT NULL,
            sessions BYTEA NOT NULL,  -- front-coded, see session_codec.hpp
            PRIMARY KEY (fingerprint, version),
            FOREIGN KEY (fingerprint, version) REFERENCES versions (fingerprint, version)))sql",
        R"sql(CREATE TABLE aliases (
            fingerprint TEXT COLLATE "C" NOT NULL,
            alias TEXT COLLATE "C" NOT NULL,
            version BIGINT NOT NULL,
            updated_at_unix_ms BIGINT NOT NULL,
            PRIMARY KEY (fingerprint, alias),
            FOREIGN KEY (fingerprint, version) REFERENCES versions (fingerprint, version)))sql",
        R"sql(CREATE TABLE alias_history (
            id BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
            fingerprint TEXT COLLATE "C" NOT NULL,
            alias TEXT COLLATE "C" NOT NULL,
            version BIGINT NOT NULL,
            previous_version BIGINT,
            changed_at_unix_ms BIGINT NOT NULL))sql",
        // Immutability of versions, enforced by the database as well as by the code.
        R"sql(CREATE FUNCTION clearcert_versions_immutable() RETURNS trigger
            LANGUAGE plpgsql AS $$
            BEGIN RAISE EXCEPTION 'calibration versions are immutable'; END $$)sql",
        R"sql(CREATE TRIGGER versions_immutable BEFORE UPDATE OR DELETE ON versions
            FOR EACH ROW EXECUTE FUNCTION clearcert_versions_immutable())sql",
        R"sql(CREATE TRIGGER versions_no_truncate BEFORE TRUNCATE ON versions
            FOR EACH STATEMENT EXECUTE FUNCTION clearcert_versions_immutable())sql",
        R"sql(CREATE TRIGGER version_quantiles_immutable BEFORE UPDATE OR DELETE
            ON version_quantiles
            FOR EACH ROW EXECUTE FUNCTION clearcert_versions_immutable())sql",
        R"sql(CREATE TRIGGER version_quantiles_no_truncate BEFORE TRUNCATE ON version_quantiles
            FOR EACH STATEMENT EXECUTE FUNCTION clearcert_versions_immutable())sql",
        R"sql(CREATE TRIGGER version_sessions_immutable BEFORE UPDATE OR DELETE
            ON version_sessions
            FOR EACH ROW EXECUTE FUNCTION clearcert_versions_immutable())sql",
        R"sql(CREATE TRIGGER version_sessions_no_truncate BEFORE TRUNCATE ON version_sessions
            FOR EACH STATEMENT EXECUTE FUNCTION clearcert_versions_immutable())sql"}},
      // A freeze reads one row per session instead of every window (session_summaries.hpp).
      {2, "per-session summaries and tags", postgres::session_summary_migration()},
      // Retention drops a day of windows as one partition (residual_partitions.hpp).
      {3, "residuals partitioned by session day", postgres::residual_partition_migration()},
      // Integer keys: windows by session id, each batch one COPY (residual_windows.hpp).
      {4, "residual windows keyed by session id", postgres::residual_window_migration()},
      // The coverage monitor's records and the units it took (postgres/monitor_tables.hpp).
      {5, "coverage monitor", postgres::monitor_migration()},
      // A session's tags on its summary row: a new session is one row (session_summaries.hpp).
      {6, "session tags on the summary row", postgres::session_tag_array_migration()},
  };
  return kMigrations;
}

// The advisory lock every migrating server takes (two 32-bit keys: a space of its own, apart
// from the 64-bit keys): "clca" and the lock's purpose.
constexpr std::int64_t kLockClass = 0x636c6361;
constexpr std::int64_t kMigrationLock = 1;

constexpr std::string_view kRead = "ISOLATION LEVEL REPEATABLE READ, READ ONLY";

// What the SQLite store reads back for `value`: SQLite stores an integral REAL as an integer,
// so -0.0 comes back as 0.0. PostgreSQL keeps the sign; dropping it here keeps the two stores'
// results, and whatever is printed from them, identical.
double as_sqlite_reads(double value) { return value == 0 ? 0.0 : value; }

std::int64_t now_unix_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// One migration per transaction, each under the migration lock and after re-reading the
// applied version, so servers starting together apply each migration exactly once (the
// others wait on the lock, then find it applied).
void migrate(Connection& c) {
  const int latest = migrations().back().version;
  for (;;) {
    Transaction tx(c);
    c.run("SELECT pg_advisory_xact_lock($1::int4, $2::int4)",
          Params().int64(kLockClass).int64(kMigrationLock));
    c.run(
        "CREATE TABLE IF NOT EXISTS schema_migrations (version BIGINT PRIMARY KEY, "
        "description TEXT NOT NULL, applied_at_unix_ms BIGINT NOT NULL)");
    const Result r = c.run("SELECT COALESCE(MAX(version), 0) FROM schema_migrations");
    const std::int64_t current = r.int64(0, 0);
    if (current > latest) {
      throw StoreError(c.name() + ": database schema version " + std::to_string(current) +
                       " is newer than this build's " + std::to_string(latest));
    }
    const auto next = std::find_if(migrations().begin(), migrations().end(),
                                   [&](const Migration& m) { return m.version > current; });
    if (next == migrations().end()) {
      tx.commit();
      return;
    }
    for (std::string_view sql : next->statements) c.run(std::string(sql));
    c.run(
        "INSERT INTO schema_migrations (version, description, applied_at_unix_ms) "
        "VALUES ($1, $2, $3)",
        Params().int64(next->version).text(next->description).int64(now_unix_ms()));
    tx.commit();
  }
}

const std::string kVersionColumns =
    "SELECT fingerprint, version, statistic, units, windows, created_at_unix_ms, note, selection "
    "FROM versions ";

VersionInfo read_version_row(const Result& r, int row) {
  VersionInfo v;
  v.fingerprint = r.text(row, 0);
  v.version = static_cast<std::uint64_t>(r.int64(row, 1));
  v.statistic = r.text(row, 2);
  v.n = static_cast<std::uint64_t>(r.int64(row, 3));
  v.windows = static_cast<std::uint64_t>(r.int64(row, 4));
  v.created_at_unix_ms = r.int64(row, 5);
  v.note = r.text(row, 6);
  v.selection = r.text(row, 7);
  return v;
}

// Rows fetched per round trip of a window cursor: bounded memory for a freeze over millions
// of windows, few round trips.
constexpr int kFetchRows = 20000;

class PostgresStore final : public ResidualStore {
 public:
  PostgresStore(const std::string& uri, const PostgresOptions& options)
      : uri_(uri),
        password_file_(options.password_file),
        clock_(options.clock_unix_ms ? options.clock_unix_ms : now_unix_ms) {
    idle_.resize(static_cast<std::size_t>(std::max(1, options.connections)));
    try {
      // All connections up front: a wrong URI or password fails the open, not a later call.
      for (std::unique_ptr<Connection>& c : idle_) ready(c);
    } catch (const StoreUnavailable&) {
      if (!options.wait_for_database) throw;
      for (std::unique_ptr<Connection>& c : idle_) c.reset();  // made when a call needs them
    }
  }

  void subscribe_changes(std::function<void()> on_change) override {
    listener_ = std::make_unique<postgres::Listener>(uri_, password_file_, std::move(on_change));
  }

  // Available means calls and change notifications both work: a replica whose listener is
  // away would serve watches late.
  void check_available() override {
    Lease c(*this);
    c->run("SELECT 1");
    if (listener_ && !listener_->listening()) {
      throw StoreUnavailable(c->name() + ": the change listener is not connected (yet)");
    }
  }

  SubmitResult append_residuals(std::span<const ResidualRecord> records) override {
    if (records.empty()) return {};
    const std::int64_t now = clock_();
    const std::int64_t today = utc_day(now);
    if (partition_day_.load(std::memory_order_acquire) != today) {
      // Once a day per process, in its own transaction: creating a partition locks residuals.
      with_retry([&](Connection& c) {
        Transaction tx(c);
        postgres::ensure_partition(c, today);
        tx.commit();
        return 0;
      });
      partition_day_.store(today, std::memory_order_release);
    }
    return with_retry([&](Connection& c) {
      const auto append = [&](postgres::SessionLookup lookup) {
        Transaction tx(c);
        // The batch's statements take arrays, whose lengths a custom plan sees: PostgreSQL then
        // keeps planning them anew, about 0.2 ms a batch, for plans no better than the generic
        // ones (docs/benchmarks.md, "Generic plans for a batch's statements").
        c.defer_run("SET LOCAL plan_cache_mode = force_generic_plan");
        const SubmitResult r =
            postgres::append_windows(c, records, today, now, known_sessions_, lookup);
        tx.commit();
        return r;
      };
      try {
        return append(postgres::SessionLookup::kByHint);
      } catch (const postgres::HintMissed&) {
        // Rolled back: the batch runs again, checked.
      }
      return append(postgres::SessionLookup::kChecked);
    });
  }

  RetireResult retire_windows_before(std::int64_t first_kept_day) override {
    return with_retry([&](Connection& c) {
      Transaction tx(c);
      const RetireResult r = postgres::retire_days_before(c, first_kept_day);
      tx.commit();
      return r;
    });
  }

  WindowSet list_windows(const std::string& fingerprint, const std::string& statistic,
                         const SessionSelection& selection) override {
    Lease c(*this);
    Transaction tx(*c, kRead);
    WindowSet out;
    if (const auto* list = std::get_if<SessionList>(&selection)) {
      ArrayParam names(postgres::kText, list->sessions.size());
      for (const std::string& s : list->sessions) names.add(std::string_view(s));
      listed_windows(*c, fingerprint, statistic, std::move(names), out);
    } else if (const auto* tag = std::get_if<TagSelection>(&selection)) {
      // A session is kept when any of its windows carries the tag. Column names cannot be
      // bound; the key picks one of two fixed columns.
      const std::string_view column = tag->key == "city" ? ", w.city" : ", w.site";
      scan(
          *c, fingerprint, statistic, column,
          [&](const Result& r, int row) { return r.text(row, 5) == tag->value; }, nullptr, out);
    } else if (const auto* range = std::get_if<TimeRange>(&selection)) {
      // A session is kept when all its windows' plan times fall in [start, end).
      scan(*c, fingerprint, statistic, ", w.plan_time", nullptr, range, out);
    } else {
      scan(
          *c, fingerprint, statistic, "", [](const Result&, int) { return true; }, nullptr, out);
    }
    tx.commit();
    return out;
  }

  SessionSummaries list_session_summaries(const std::string& fingerprint,
                                          const std::string& statistic,
                                          const SessionSelection& selection) override {
    Lease c(*this);
    Transaction tx(*c, kRead);
    SessionSummaries out = postgres::read_session_summaries(*c, fingerprint, statistic, selection);
    tx.commit();
    return out;
  }

  NumberedSessionSummaries list_session_summaries_by_id(
      const std::string& fingerprint, const std::string& statistic, const TimeRange& range,
      std::uint64_t after, std::span<const std::uint64_t> ids) override {
    Lease c(*this);
    Transaction tx(*c, kRead);
    NumberedSessionSummaries out =
        postgres::read_session_summaries_by_id(*c, fingerprint, statistic, range, after, ids);
    tx.commit();
    return out;
  }

  std::uint64_t create_version(const VersionInfo& v) override {
    return with_retry([&](Connection& c) {
      Transaction tx(c);
      const std::int64_t number =
          c.exec(
               "INSERT INTO version_counters (fingerprint, last_version) VALUES ($1, 1) "
               "ON CONFLICT (fingerprint) DO UPDATE "
               "SET last_version = version_counters.last_version + 1 RETURNING last_version",
               Params().text(v.fingerprint))
              .int64(0, 0);
      c.exec(
          "INSERT INTO versions (fingerprint, version, statistic, units, windows, "
          "created_at_unix_ms, note, selection) VALUES ($1, $2, $3, $4, $5, $6, $7, $8)",
          Params()
              .text(v.fingerprint)
              .int64(number)
              .text(v.statistic)
              .int64(static_cast<std::int64_t>(v.n))
              .int64(static_cast<std::int64_t>(v.windows))
              .int64(v.created_at_unix_ms)
              .text(v.note)
              .text(v.selection));
      for (const Quantile& q : v.quantiles) {
        Params p;
        p.text(v.fingerprint).int64(number).float8(as_sqlite_reads(q.eta));
        if (q.k) {
          p.int64(static_cast<std::int64_t>(*q.k));
        } else {
          p.null(postgres::kInt8);
        }
        p.float8(as_sqlite_reads(q.q_hat));
        c.exec(
            "INSERT INTO version_quantiles (fingerprint, version, eta, k, q_hat) "
            "VALUES ($1, $2, $3, $4, $5)",
            p);
      }
      c.exec("INSERT INTO version_sessions (fingerprint, version, sessions) VALUES ($1, $2, $3)",
             Params().text(v.fingerprint).int64(number).bytea(encode_sessions(v.sessions)));
      postgres::notify(c, v.fingerprint);
      tx.commit();
      return static_cast<std::uint64_t>(number);
    });
  }

  std::optional<VersionInfo> get_version(const std::string& fingerprint,
                                         std::uint64_t version) override {
    Lease c(*this);
    Transaction tx(*c, kRead);
    const Result r = c->exec(kVersionColumns + "WHERE fingerprint = $1 AND version = $2",
                             Params().text(fingerprint).int64(static_cast<std::int64_t>(version)));
    std::optional<VersionInfo> out;
    if (r.rows() > 0) out = with_quantiles(*c, read_version_row(r, 0));
    tx.commit();
    return out;
  }

  std::optional<VersionInfo> latest_version(const std::string& fingerprint,
                                            const std::optional<std::string>& statistic) override {
    Lease c(*this);
    Transaction tx(*c, kRead);
    const Result r =
        statistic
            ? c->exec(kVersionColumns +
                          "WHERE fingerprint = $1 AND statistic = $2 "
                          "ORDER BY version DESC LIMIT 1",
                      Params().text(fingerprint).text(*statistic))
            : c->exec(kVersionColumns + "WHERE fingerprint = $1 ORDER BY version DESC LIMIT 1",
                      Params().text(fingerprint));
    std::optional<VersionInfo> out;
    if (r.rows() > 0) out = with_quantiles(*c, read_version_row(r, 0));
    tx.commit();
    return out;
  }

  std::vector<VersionInfo> list_versions(const std::string& fingerprint) override {
    Lease c(*this);
    Transaction tx(*c, kRead);
    const Result r = c->exec(kVersionColumns + "WHERE fingerprint = $1 ORDER BY version",
                             Params().text(fingerprint));
    std::vector<VersionInfo> out;
    for (int i = 0; i < r.rows(); ++i) out.push_back(with_quantiles(*c, read_version_row(r, i)));
    tx.commit();
    return out;
  }

  std::vector<std::string> version_sessions(const std::string& fingerprint,
                                            std::uint64_t version) override {
    Lease c(*this);
    Transaction tx(*c, kRead);
    const Result r =
        c->exec("SELECT sessions FROM version_sessions WHERE fingerprint = $1 AND version = $2",
                Params().text(fingerprint).int64(static_cast<std::int64_t>(version)));
    if (r.rows() == 0) throw NotFound("version " + std::to_string(version) + " not found");
    std::vector<std::string> out = decode_sessions(r.text(0, 0), c->name());
    tx.commit();
    return out;
  }

  std::optional<std::uint64_t> set_alias(const std::string& fingerprint, const std::string& alias,
                                         std::uint64_t version) override {
    return with_retry([&](Connection& c) -> std::optional<std::uint64_t> {
      Transaction tx(c);
      const auto number = static_cast<std::int64_t>(version);
      if (c.exec("SELECT 1 FROM versions WHERE fingerprint = $1 AND version = $2",
                 Params().text(fingerprint).int64(number))
              .rows() == 0) {
        throw NotFound("version " + std::to_string(version) + " of fingerprint " + fingerprint +
                       " does not exist");
      }
      const std::int64_t now = now_unix_ms();
      std::optional<std::uint64_t> previous;
      // A new alias is inserted; an existing one is locked, read and updated. A concurrent
      // insert of the same new alias makes this one wait, then take the second path, so each
      // change sees the one before it and the history is a chain.
      const bool created =
          c.exec(
               "INSERT INTO aliases (fingerprint, alias, version, updated_at_unix_ms) "
               "VALUES ($1, $2, $3, $4) ON CONFLICT (fingerprint, alias) DO NOTHING",
               Params().text(fingerprint).text(alias).int64(number).int64(now))
              .affected() == 1;
      if (!created) {
        const Result r =
            c.exec("SELECT version FROM aliases WHERE fingerprint = $1 AND alias = $2 FOR UPDATE",
                   Params().text(fingerprint).text(alias));
        previous = static_cast<std::uint64_t>(r.int64(0, 0));
        c.exec(
            "UPDATE aliases SET version = $3, updated_at_unix_ms = $4 "
            "WHERE fingerprint = $1 AND alias = $2",
            Params().text(fingerprint).text(alias).int64(number).int64(now));
      }
      Params history;
      history.text(fingerprint).text(alias).int64(number);
      if (previous) {
        history.int64(static_cast<std::int64_t>(*previous));
      } else {
        history.null(postgres::kInt8);
      }
      history.int64(now);
      c.exec(
          "INSERT INTO alias_history (fingerprint, alias, version, previous_version, "
          "changed_at_unix_ms) VALUES ($1, $2, $3, $4, $5)",
          history);
      postgres::notify(c, fingerprint);
      tx.commit();
      return previous;
    });
  }

  std::optional<MonitorRecord> load_monitor(const std::string& fingerprint,
                                            const std::string& alias, std::uint64_t version,
                                            bool with_units) override {
    Lease c(*this);
    Transaction tx(*c, kRead);
    return postgres::load_monitor(*c, fingerprint, alias, version, with_units);
  }

  bool save_monitor(const MonitorRecord& record,
                    std::span<const MonitorUnit> new_units) override {
    return with_retry([&](Connection& c) {
      Transaction tx(c);
      if (!postgres::save_monitor(c, record, new_units, clock_())) return false;
      tx.commit();
      return true;
    });
  }

  std::vector<std::pair<std::string, std::uint64_t>> alias_targets(
      const std::string& alias) override {
    Lease c(*this);
    return postgres::alias_targets(*c, alias);
  }

  StoreStats stats() override {
    Lease c(*this);
    StoreStats out;
    const Result v = c->exec(
        "SELECT fingerprint, last_version FROM version_counters WHERE last_version > 0 "
        "ORDER BY 1");
    for (int i = 0; i < v.rows(); ++i) {
      out.versions.emplace_back(std::string(v.text(i, 0)),
                                static_cast<std::uint64_t>(v.int64(i, 1)));
    }
    const Result size = c->exec("SELECT pg_database_size(current_database())");
    out.bytes = static_cast<std::uint64_t>(size.int64(0, 0));
    return out;
  }

  std::optional<std::uint64_t> get_alias(const std::string& fingerprint,
                                         const std::string& alias) override {
    Lease c(*this);
    const Result r = c->exec("SELECT version FROM aliases WHERE fingerprint = $1 AND alias = $2",
                             Params().text(fingerprint).text(alias));
    if (r.rows() == 0) return std::nullopt;
    return static_cast<std::uint64_t>(r.int64(0, 0));
  }

  std::vector<std::pair<std::string, std::uint64_t>> list_aliases(
      const std::string& fingerprint) override {
    Lease c(*this);
    const Result r =
        c->exec("SELECT alias, version FROM aliases WHERE fingerprint = $1 ORDER BY alias",
                Params().text(fingerprint));
    std::vector<std::pair<std::string, std::uint64_t>> out;
    for (int i = 0; i < r.rows(); ++i) {
      out.emplace_back(r.text(i, 0), static_cast<std::uint64_t>(r.int64(i, 1)));
    }
    return out;
  }

 private:
  // Makes a pool slot usable: connects it when it has no connection yet, reconnects it when
  // the server dropped it, and migrates the schema the first time the database is reached.
  void ready(std::unique_ptr<Connection>& c) {
    if (!c) {
      c = std::make_unique<Connection>(uri_, password_file_);
    } else if (!c->alive()) {
      c->reconnect();
    }
    if (!migrated_.load(std::memory_order_acquire)) {
      std::lock_guard lock(migrate_mutex_);
      if (!migrated_.load(std::memory_order_relaxed)) {
        migrate(*c);
        migrated_.store(true, std::memory_order_release);
      }
    }
  }

  // A connection borrowed from the pool for one call; waits while all are leased. The slot is
  // made ready (ready()) before use.
  class Lease {
   public:
    explicit Lease(PostgresStore& store) : store_(store) {
      {
        std::unique_lock lock(store_.pool_mutex_);
        store_.pool_cv_.wait(lock, [&] { return !store_.idle_.empty(); });
        c_ = std::move(store_.idle_.back());
        store_.idle_.pop_back();
        held_ = true;
      }
      try {
        store_.ready(c_);
      } catch (...) {
        give_back();
        throw;
      }
    }
    ~Lease() { give_back(); }
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;
    Connection& operator*() { return *c_; }
    Connection* operator->() { return c_.get(); }

   private:
    void give_back() {
      if (!held_) return;
      held_ = false;
      std::lock_guard lock(store_.pool_mutex_);
      store_.idle_.push_back(std::move(c_));  // perhaps empty: made again by the next lease
      store_.pool_cv_.notify_one();
    }

    PostgresStore& store_;
    std::unique_ptr<Connection> c_;
    bool held_ = false;
  };

  // Runs a write transaction, again when the server aborted it for a deadlock or a
  // serialization failure (it then did nothing, so running it again is safe).
  template <typename F>
  std::invoke_result_t<F&, Connection&> with_retry(F&& body) {
    constexpr int kAttempts = 5;
    for (int attempt = 1;; ++attempt) {
      Lease c(*this);
      try {
        return body(*c);
      } catch (const postgres::Error& e) {
        if (!e.retryable() || attempt == kAttempts) throw;
      }
    }
  }

  // Runs `sql` through a cursor, kFetchRows rows per round trip, and calls `row` for each.
  static void for_each_row(Connection& c, const std::string& sql, const Params& params,
                           const std::function<void(const Result&, int)>& row) {
    c.run("DECLARE clearcert_windows NO SCROLL CURSOR FOR " + sql, params);
    const std::string fetch = "FETCH " + std::to_string(kFetchRows) + " FROM clearcert_windows";
    for (;;) {
      const Result r = c.run(fetch);
      for (int i = 0; i < r.rows(); ++i) row(r, i);
      if (r.rows() < kFetchRows) break;
    }
    c.run("CLOSE clearcert_windows");
  }

  // Sessions read as (id, session), in name order (byte order: the "C" collation of the key),
  // and each id's place in it.
  struct SessionsByName {
    std::vector<std::pair<std::string_view, std::int64_t>> names;  // (session, id)
    std::unordered_map<std::int64_t, std::size_t> rank;
  };
  static SessionsByName by_name(const Result& found) {
    SessionsByName out;
    out.names.reserve(static_cast<std::size_t>(found.rows()));
    for (int i = 0; i < found.rows(); ++i) {
      out.names.emplace_back(found.text(i, 1), found.int64(i, 0));
    }
    std::sort(out.names.begin(), out.names.end());
    out.rank.reserve(out.names.size());
    for (std::size_t u = 0; u < out.names.size(); ++u) out.rank.emplace(out.names[u].second, u);
    return out;
  }

  // `windows`, each unit its session's place in `sessions`, in (session, window) order into
  // `out`, units numbered anew over the sessions that have windows.
  static void put_in_name_order(std::vector<StoredWindow> windows, const SessionsByName& sessions,
                                WindowSet& out) {
    std::sort(windows.begin(), windows.end(), [](const StoredWindow& a, const StoredWindow& b) {
      return std::tie(a.unit, a.window) < std::tie(b.unit, b.window);
    });
    std::size_t previous = sessions.names.size();
    for (StoredWindow& w : windows) {
      if (w.unit != previous) {
        previous = w.unit;
        out.sessions.emplace_back(sessions.names[w.unit].first);
      }
      w.unit = out.sessions.size() - 1;
    }
    out.windows = std::move(windows);
  }

  // The windows of the fingerprint's sessions that pass, with `extra` (a column of
  // residual_windows w) after the five: `any` keeps a session when it holds for one of its
  // rows; `range` keeps it when every row's plan time (column 5) falls in [start, end). The
  // server returns them in no order, and they are put in name order here: ordered by name it
  // sorted them on disk, 2.2 s for 2·10^6 windows (docs/benchmarks.md, "A fingerprint's
  // windows on PostgreSQL").
  using RowTest = std::function<bool(const Result&, int)>;
  static void scan(Connection& c, const std::string& fingerprint, const std::string& statistic,
                   std::string_view extra, const RowTest& any, const TimeRange* range,
                   WindowSet& out) {
    const Params params = Params().text(fingerprint).text(statistic);
    // One snapshot (kRead): every window read below belongs to one of these sessions.
    const Result found = c.exec(
        "SELECT id, session FROM session_summaries WHERE fingerprint = $1 AND statistic = $2",
        params);
    const SessionsByName sessions = by_name(found);
    const std::size_t n = sessions.names.size();
    std::vector<char> kept(n, 0);
    std::vector<double> earliest, latest;
    if (range) {
      earliest.assign(n, std::numeric_limits<double>::infinity());
      latest.assign(n, -std::numeric_limits<double>::infinity());
    }
    std::vector<StoredWindow> windows;
    for_each_row(
        c,
        "SELECT w.session_id, w.window_index, w.plan_time_margin, w.realized_certified_margin, "
        "w.realized_distance" +
            std::string(extra) +
            " FROM residual_windows w JOIN session_summaries s ON s.id = w.session_id "
            "WHERE s.fingerprint = $1 AND s.statistic = $2",
        params, [&](const Result& r, int i) {
          const std::size_t u = sessions.rank.at(r.int64(i, 0));
          windows.push_back({u, static_cast<std::uint32_t>(r.int64(i, 1)), r.float8(i, 2),
                             r.float8(i, 3), r.float8(i, 4)});
          if (range) {
            const double t = r.float8(i, 5);
            earliest[u] = std::min(earliest[u], t);
            latest[u] = std::max(latest[u], t);
          } else if (!kept[u] && any(r, i)) {
            kept[u] = 1;
          }
        });
    if (range) {
      for (std::size_t u = 0; u < n; ++u) {
        kept[u] = earliest[u] >= range->start && latest[u] < range->end ? 1 : 0;
      }
    }
    std::erase_if(windows, [&](const StoredWindow& w) { return !kept[w.unit]; });
    put_in_name_order(std::move(windows), sessions, out);
  }

  // The windows of the listed sessions that have windows: the sessions' ids by name, then
  // their windows by id, put in name order here. One cursor over a query ordered by name was
  // planned for its first rows, and PostgreSQL walked the fingerprint's every summary in name
  // order to spare a sort: 30 ms for 100 sessions among 10^5 (docs/benchmarks.md, "The
  // coverage monitor in what changed").
  static void listed_windows(Connection& c, const std::string& fingerprint,
                             const std::string& statistic, ArrayParam names, WindowSet& out) {
    const Result found = c.exec(
        "SELECT id, session FROM session_summaries WHERE fingerprint = $1 AND statistic = $2 "
        "AND session = ANY ($3)",
        Params().text(fingerprint).text(statistic).array(postgres::kTextArray, std::move(names)));
    const SessionsByName sessions = by_name(found);
    ArrayParam ids(postgres::kInt8, sessions.names.size());
    for (const auto& [name, id] : sessions.names) ids.add(id);
    std::vector<StoredWindow> windows;
    for_each_row(c,
                 "SELECT session_id, window_index, plan_time_margin, realized_certified_margin, "
                 "realized_distance FROM residual_windows WHERE session_id = ANY ($1)",
                 Params().array(postgres::kInt8Array, std::move(ids)), [&](const Result& r, int i) {
                   windows.push_back({sessions.rank.at(r.int64(i, 0)),
                                      static_cast<std::uint32_t>(r.int64(i, 1)), r.float8(i, 2),
                                      r.float8(i, 3), r.float8(i, 4)});
                 });
    put_in_name_order(std::move(windows), sessions, out);  // a retired session has none
  }

  static VersionInfo with_quantiles(Connection& c, VersionInfo v) {
    const Result r = c.exec(
        "SELECT eta, k, q_hat FROM version_quantiles WHERE fingerprint = $1 AND version = $2 "
        "ORDER BY eta DESC",
        Params().text(v.fingerprint).int64(static_cast<std::int64_t>(v.version)));
    for (int i = 0; i < r.rows(); ++i) {
      Quantile q;
      q.eta = r.float8(i, 0);
      if (!r.is_null(i, 1)) q.k = static_cast<std::uint64_t>(r.int64(i, 1));
      q.q_hat = r.float8(i, 2);
      v.quantiles.push_back(q);
    }
    return v;
  }

  std::string uri_;
  std::string password_file_;
  std::function<std::int64_t()> clock_;
  // The last day whose partition this process made sure of.
  std::atomic<std::int64_t> partition_day_{std::numeric_limits<std::int64_t>::min()};
  postgres::KnownSessions known_sessions_;  // a hint for append_windows, shared by the pool
  std::mutex pool_mutex_;
  std::condition_variable pool_cv_;
  std::vector<std::unique_ptr<Connection>> idle_;  // a slot is empty until it is connected
  std::mutex migrate_mutex_;
  std::atomic<bool> migrated_{false};
  std::unique_ptr<postgres::Listener> listener_;  // last: stops before the rest goes
};

}  // namespace

std::unique_ptr<ResidualStore> open_postgres_store(const std::string& uri,
                                                   const PostgresOptions& options) {
  return std::make_unique<PostgresStore>(uri, options);
}

int postgres_schema_version() { return migrations().back().version; }

}  // namespace clearcert::calibration
