// ResidualStore on SQLite. Schema: docs/calibration-service.md ("Schema"). Every statement is
// prepared once per connection and bound; writes run on the one writer connection under a
// mutex, each call in one BEGIN IMMEDIATE transaction; reads lease a pooled connection.
#include "clearcert/calibration/sqlite_store.hpp"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <string_view>
#include <vector>

#include "sqlite/connection.hpp"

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

// Readers scan whole fingerprints (a freeze reads every window): memory-mapped pages and a
// larger cache save a syscall and a copy per page.
void configure_reader(Connection& c) {
  c.exec("PRAGMA mmap_size=1073741824");
  c.exec("PRAGMA cache_size=-65536");
}

void migrate(Connection& c) {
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

// The exact session set of a version, front-coded: the ids are sorted, so each is stored as
// (length of the prefix shared with the previous id, suffix length, suffix), lengths as
// LEB128 varints. Replay-style ids ("site/file.csv.gz#17") shrink about tenfold, which keeps
// a freeze over a million units to a few megabytes of writes.
void put_varint(std::string& out, std::size_t v) {
  while (v >= 0x80) {
    out += static_cast<char>((v & 0x7f) | 0x80);
    v >>= 7;
  }
  out += static_cast<char>(v);
}

std::size_t get_varint(std::string_view& in) {
  std::size_t v = 0;
  for (int shift = 0; !in.empty() && shift < 64; shift += 7) {
    const auto byte = static_cast<unsigned char>(in.front());
    in.remove_prefix(1);
    v |= static_cast<std::size_t>(byte & 0x7f) << shift;
    if (byte < 0x80) return v;
  }
  throw StoreError("sqlite: corrupt session set");
}

std::string encode_sessions(const std::vector<std::string>& sessions) {
  std::string out;
  std::string_view previous;
  for (const std::string& s : sessions) {
    std::size_t shared = 0;
    while (shared < previous.size() && shared < s.size() && previous[shared] == s[shared]) {
      ++shared;
    }
    put_varint(out, shared);
    put_varint(out, s.size() - shared);
    out.append(s, shared);
    previous = s;
  }
  return out;
}

std::vector<std::string> decode_sessions(std::string_view blob) {
  std::vector<std::string> out;
  while (!blob.empty()) {
    const std::size_t shared = get_varint(blob);
    const std::size_t suffix = get_varint(blob);
    if ((!out.empty() ? out.back().size() : 0) < shared || blob.size() < suffix) {
      throw StoreError("sqlite: corrupt session set");
    }
    std::string s = out.empty() ? std::string() : out.back().substr(0, shared);
    s.append(blob.substr(0, suffix));
    blob.remove_prefix(suffix);
    out.push_back(std::move(s));
  }
  return out;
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

class SqliteStore final : public ResidualStore {
 public:
  SqliteStore(std::filesystem::path path, const SqliteOptions& options)
      : path_(std::move(path)),
        busy_timeout_ms_(static_cast<int>(options.busy_timeout.count())),
        writer_(path_, busy_timeout_ms_) {
    configure(writer_);
    migrate(writer_);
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
    Lease c(*this);
    Transaction tx(*c, Transaction::Kind::kRead);
    WindowSet out;
    // Rows come ordered by session: a new unit whenever the session changes.
    auto read_all = [&](Statement& s) {
      while (s.step()) {
        const std::string_view session = s.text(0);
        if (out.sessions.empty() || out.sessions.back() != session) {
          out.sessions.emplace_back(session);
        }
        out.windows.push_back({out.sessions.size() - 1, static_cast<std::uint32_t>(s.int64(1)),
                               s.real(2), s.real(3), s.real(4)});
      }
    };
    constexpr std::string_view kSelect =
        "SELECT session, window_index, plan_time_margin, realized_certified_margin, "
        "realized_distance FROM residuals WHERE fingerprint = ?1 AND statistic = ?2 ";
    if (std::holds_alternative<AllSessions>(selection)) {
      Use s(c->prepare(std::string(kSelect) + "ORDER BY session, window_index"));
      s->bind(1, fingerprint).bind(2, statistic);
      read_all(*s);
    } else if (const auto* list = std::get_if<SessionList>(&selection)) {
      std::vector<std::string> sessions = list->sessions;
      std::sort(sessions.begin(), sessions.end());
      sessions.erase(std::unique(sessions.begin(), sessions.end()), sessions.end());
      Statement& one = c->prepare(std::string(kSelect) + "AND session = ?3 ORDER BY window_index");
      for (const std::string& session : sessions) {
        Use s(one);
        s->bind(1, fingerprint).bind(2, statistic).bind(3, session);
        read_all(one);
      }
    } else if (const auto* tag = std::get_if<TagSelection>(&selection)) {
      // Column names cannot be bound; the key picks one of two fixed statements.
      const std::string column = tag->key == "city" ? "city" : "site";
      Use s(c->prepare(std::string(kSelect) +
                       "AND session IN (SELECT session FROM residuals WHERE fingerprint = ?1 AND "
                       "statistic = ?2 AND " +
                       column + " = ?3) ORDER BY session, window_index"));
      s->bind(1, fingerprint).bind(2, statistic).bind(3, tag->value);
      read_all(*s);
    } else {
      const auto& range = std::get<TimeRange>(selection);
      Use s(c->prepare(std::string(kSelect) +
                       "AND session IN (SELECT session FROM residuals WHERE fingerprint = ?1 AND "
                       "statistic = ?2 GROUP BY session HAVING MIN(plan_time) >= ?3 AND "
                       "MAX(plan_time) < ?4) ORDER BY session, window_index"));
      s->bind(1, fingerprint).bind(2, statistic).bind(3, range.start).bind(4, range.end);
      read_all(*s);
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
    Lease c(*this);
    Transaction tx(*c, Transaction::Kind::kRead);
    Use s(c->prepare(
        "SELECT sessions FROM version_sessions WHERE fingerprint = ?1 AND version = ?2"));
    s->bind(1, fingerprint).bind(2, static_cast<std::int64_t>(version));
    if (!s->step()) throw NotFound("version " + std::to_string(version) + " not found");
    return decode_sessions(s->text(0));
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
    const std::int64_t now = now_unix_ms();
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

 private:
  struct PendingBatch {
    std::span<const ResidualRecord> records;
    SubmitResult result;
    std::exception_ptr error;
    bool done = false;
  };

  void insert_batch(PendingBatch& b, std::int64_t received) {
    Statement& insert = writer_.prepare(
        "INSERT INTO residuals (fingerprint, statistic, session, window_index, vehicle, "
        "plan_time_margin, realized_certified_margin, realized_distance, plan_time, site, city, "
        "received_at_unix_ms) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12) "
        "ON CONFLICT DO NOTHING");
    for (const ResidualRecord& r : b.records) {
      Use s(insert);  // the records outlive the step: bind their strings without copies
      s->bind_view(1, r.fingerprint)
          .bind_view(2, r.statistic)
          .bind_view(3, r.session)
          .bind(4, std::int64_t{r.window})
          .bind_view(5, r.vehicle)
          .bind(6, r.plan_time_margin)
          .bind(7, r.realized_certified_margin)
          .bind(8, r.realized_distance)
          .bind(9, r.plan_time)
          .bind_view(10, r.site)
          .bind_view(11, r.city)
          .bind(12, received);
      s->run();
      if (sqlite3_changes(writer_.handle()) > 0) {
        ++b.result.stored;
      } else {
        ++b.result.duplicates;
      }
    }
  }

  void commit_group(const std::vector<PendingBatch*>& group) {
    const std::int64_t received = now_unix_ms();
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

  // A read connection borrowed from the pool for one call.
  class Lease {
   public:
    explicit Lease(SqliteStore& store) : store_(store) {
      std::lock_guard lock(store_.pool_mutex_);
      if (!store_.pool_.empty()) {
        c_ = std::move(store_.pool_.back());
        store_.pool_.pop_back();
      }
      if (!c_) {
        c_ = std::make_unique<Connection>(store_.path_, store_.busy_timeout_ms_);
        configure_reader(*c_);
      }
    }
    ~Lease() {
      std::lock_guard lock(store_.pool_mutex_);
      store_.pool_.push_back(std::move(c_));
    }
    Connection& operator*() { return *c_; }
    Connection* operator->() { return c_.get(); }

   private:
    SqliteStore& store_;
    std::unique_ptr<Connection> c_;
  };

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
  std::mutex write_mutex_;
  Connection writer_;
  std::mutex pool_mutex_;
  std::vector<std::unique_ptr<Connection>> pool_;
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
  Connection source(database, 5000);
  Connection target(destination, 5000);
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

int sqlite_schema_version() { return migrations().back().version; }

}  // namespace clearcert::calibration
