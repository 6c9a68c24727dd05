#include "clearcert/evaluator/spool.hpp"

#include <sqlite3.h>

#include <chrono>
#include <memory>
#include <stdexcept>

namespace clearcert::evaluator {
namespace {

struct StatementDeleter {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using Statement = std::unique_ptr<sqlite3_stmt, StatementDeleter>;

[[noreturn]] void fail(sqlite3* db, const std::string& what) {
  throw std::runtime_error("spool: " + what + ": " + sqlite3_errmsg(db));
}

Statement prepare(sqlite3* db, const char* sql) {
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(db, sql, -1, &s, nullptr) != SQLITE_OK) fail(db, sql);
  return Statement(s);
}

void bind_text(sqlite3_stmt* s, int i, const std::string& v) {
  sqlite3_bind_text(s, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
}

std::string column_text(sqlite3_stmt* s, int i) {
  const auto* p = sqlite3_column_text(s, i);
  return p == nullptr ? std::string() : std::string(reinterpret_cast<const char*>(p));
}

// Rolls back unless committed, so a throw mid-transaction leaves nothing half-written.
class Transaction {
 public:
  explicit Transaction(sqlite3* db) : db_(db) {
    if (sqlite3_exec(db_, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr) != SQLITE_OK) {
      fail(db_, "BEGIN");
    }
  }
  ~Transaction() {
    if (!done_) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  }
  void commit() {
    if (sqlite3_exec(db_, "COMMIT", nullptr, nullptr, nullptr) != SQLITE_OK) fail(db_, "COMMIT");
    done_ = true;
  }

 private:
  sqlite3* db_;
  bool done_ = false;
};

}  // namespace

ResidualSpool::ResidualSpool(const std::filesystem::path& path) {
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) !=
      SQLITE_OK) {
    const std::string message = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    throw std::runtime_error("spool: cannot open " + path.string() + ": " + message);
  }
  sqlite3_busy_timeout(db_, 5000);
  exec("PRAGMA journal_mode=WAL");
  exec("PRAGMA synchronous=FULL");
  exec(
      "CREATE TABLE IF NOT EXISTS residuals ("
      " id INTEGER PRIMARY KEY,"
      " fingerprint TEXT NOT NULL, statistic TEXT NOT NULL, vehicle TEXT NOT NULL,"
      " session TEXT NOT NULL, window_id INTEGER NOT NULL, site TEXT NOT NULL,"
      " selected INTEGER NOT NULL, plan_time REAL NOT NULL, plan_time_margin REAL NOT NULL,"
      " realized_certified_margin REAL NOT NULL, realized_distance REAL NOT NULL,"
      " residual REAL NOT NULL, shipped INTEGER NOT NULL DEFAULT 0,"
      " UNIQUE (fingerprint, statistic, session, window_id))");
  exec("CREATE INDEX IF NOT EXISTS residuals_unshipped ON residuals (shipped, id)");
  // Spools written before the planner identity travelled on the wire lack its column; their
  // rows keep an empty one (their fingerprints still say which pipeline they belong to).
  if (!has_column("residuals", "planner")) {
    exec("ALTER TABLE residuals ADD COLUMN planner TEXT NOT NULL DEFAULT ''");
  }
  // When each row was spooled (for the age of the oldest unshipped one); rows of older spools
  // have 0, "unknown".
  if (!has_column("residuals", "spooled_at_unix_ms")) {
    exec("ALTER TABLE residuals ADD COLUMN spooled_at_unix_ms INTEGER NOT NULL DEFAULT 0");
  }
}

bool ResidualSpool::has_column(const char* table, const char* column) {
  Statement s = prepare(db_, (std::string("PRAGMA table_info(") + table + ")").c_str());
  int rc;
  while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
    if (column_text(s.get(), 1) == column) return true;
  }
  if (rc != SQLITE_DONE) fail(db_, "table_info");
  return false;
}

ResidualSpool::~ResidualSpool() { sqlite3_close(db_); }

void ResidualSpool::exec(const char* sql) {
  char* error = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &error) != SQLITE_OK) {
    const std::string message = error ? error : "unknown error";
    sqlite3_free(error);
    throw std::runtime_error(std::string("spool: ") + sql + ": " + message);
  }
}

std::size_t ResidualSpool::append(std::span<const ResidualRow> rows) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  Statement s = prepare(db_,
                        "INSERT OR IGNORE INTO residuals (fingerprint, statistic, vehicle, session,"
                        " window_id, site, selected, plan_time, plan_time_margin,"
                        " realized_certified_margin, realized_distance, residual, planner,"
                        " spooled_at_unix_ms)"
                        " VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14)");
  const std::int64_t now = std::chrono::duration_cast<std::chrono::milliseconds>(
                               std::chrono::system_clock::now().time_since_epoch())
                               .count();
  std::size_t added = 0;
  for (const ResidualRow& r : rows) {
    sqlite3_reset(s.get());
    bind_text(s.get(), 1, r.fingerprint);
    bind_text(s.get(), 2, r.statistic);
    bind_text(s.get(), 3, r.vehicle);
    bind_text(s.get(), 4, r.session);
    sqlite3_bind_int64(s.get(), 5, r.window);
    bind_text(s.get(), 6, r.site);
    sqlite3_bind_int64(s.get(), 7, r.selected);
    sqlite3_bind_double(s.get(), 8, r.plan_time);
    sqlite3_bind_double(s.get(), 9, r.plan_time_margin);
    sqlite3_bind_double(s.get(), 10, r.realized_certified_margin);
    sqlite3_bind_double(s.get(), 11, r.realized_distance);
    sqlite3_bind_double(s.get(), 12, r.residual);
    bind_text(s.get(), 13, r.planner);
    sqlite3_bind_int64(s.get(), 14, now);
    if (sqlite3_step(s.get()) != SQLITE_DONE) fail(db_, "append");
    added += static_cast<std::size_t>(sqlite3_changes(db_));
  }
  tx.commit();
  return added;
}

std::vector<ResidualRow> ResidualSpool::unshipped(std::size_t limit) {
  std::lock_guard lock(mutex_);
  Statement s = prepare(db_,
                        "SELECT id, fingerprint, statistic, vehicle, session, window_id, site,"
                        " selected, plan_time, plan_time_margin, realized_certified_margin,"
                        " realized_distance, residual, planner FROM residuals WHERE shipped = 0"
                        " ORDER BY id LIMIT ?1");
  sqlite3_bind_int64(s.get(), 1, static_cast<sqlite3_int64>(limit));
  std::vector<ResidualRow> out;
  int rc;
  while ((rc = sqlite3_step(s.get())) == SQLITE_ROW) {
    ResidualRow r;
    r.id = sqlite3_column_int64(s.get(), 0);
    r.fingerprint = column_text(s.get(), 1);
    r.statistic = column_text(s.get(), 2);
    r.vehicle = column_text(s.get(), 3);
    r.session = column_text(s.get(), 4);
    r.window = static_cast<std::uint32_t>(sqlite3_column_int64(s.get(), 5));
    r.site = column_text(s.get(), 6);
    r.selected = static_cast<std::uint32_t>(sqlite3_column_int64(s.get(), 7));
    r.plan_time = sqlite3_column_double(s.get(), 8);
    r.plan_time_margin = sqlite3_column_double(s.get(), 9);
    r.realized_certified_margin = sqlite3_column_double(s.get(), 10);
    r.realized_distance = sqlite3_column_double(s.get(), 11);
    r.residual = sqlite3_column_double(s.get(), 12);
    r.planner = column_text(s.get(), 13);
    out.push_back(std::move(r));
  }
  if (rc != SQLITE_DONE) fail(db_, "unshipped");
  return out;
}

void ResidualSpool::mark_shipped(std::span<const std::int64_t> ids) { mark(ids, 1); }
void ResidualSpool::mark_rejected(std::span<const std::int64_t> ids) { mark(ids, 2); }

// shipped: 0 = waiting, 1 = acknowledged by the service, 2 = rejected by it as invalid.
void ResidualSpool::mark(std::span<const std::int64_t> ids, int state) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  Statement s = prepare(db_, "UPDATE residuals SET shipped = ?2 WHERE id = ?1");
  for (std::int64_t id : ids) {
    sqlite3_reset(s.get());
    sqlite3_bind_int64(s.get(), 1, id);
    sqlite3_bind_int(s.get(), 2, state);
    if (sqlite3_step(s.get()) != SQLITE_DONE) fail(db_, "mark");
  }
  tx.commit();
}

void ResidualSpool::prune_shipped(std::size_t keep) {
  std::lock_guard lock(mutex_);
  Statement s = prepare(db_,
                        "DELETE FROM residuals WHERE shipped = 1 AND id NOT IN"
                        " (SELECT id FROM residuals WHERE shipped = 1 ORDER BY id DESC LIMIT ?1)");
  sqlite3_bind_int64(s.get(), 1, static_cast<sqlite3_int64>(keep));
  if (sqlite3_step(s.get()) != SQLITE_DONE) fail(db_, "prune_shipped");
}

std::size_t ResidualSpool::count(const char* sql) {
  std::lock_guard lock(mutex_);
  Statement s = prepare(db_, sql);
  if (sqlite3_step(s.get()) != SQLITE_ROW) fail(db_, sql);
  return static_cast<std::size_t>(sqlite3_column_int64(s.get(), 0));
}

std::size_t ResidualSpool::unshipped_count() {
  return count("SELECT COUNT(*) FROM residuals WHERE shipped = 0");
}
std::optional<std::int64_t> ResidualSpool::oldest_unshipped_spooled_at() {
  std::lock_guard lock(mutex_);
  // The index (shipped, id) finds the first unshipped row without a scan.
  Statement s = prepare(
      db_, "SELECT spooled_at_unix_ms FROM residuals WHERE shipped = 0 ORDER BY id LIMIT 1");
  const int rc = sqlite3_step(s.get());
  if (rc == SQLITE_DONE) return std::nullopt;
  if (rc != SQLITE_ROW) fail(db_, "oldest_unshipped_spooled_at");
  const std::int64_t at = sqlite3_column_int64(s.get(), 0);
  if (at == 0) return std::nullopt;
  return at;
}

std::size_t ResidualSpool::shipped_count() {
  return count("SELECT COUNT(*) FROM residuals WHERE shipped = 1");
}
std::size_t ResidualSpool::rejected_count() {
  return count("SELECT COUNT(*) FROM residuals WHERE shipped = 2");
}

}  // namespace clearcert::evaluator
