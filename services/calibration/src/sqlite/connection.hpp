// A thin RAII layer over the SQLite C API for the SQLite store only: a connection that
// prepares each statement once and caches it, statements with typed binds and reads, and a
// transaction guard that rolls back unless committed. Errors throw StoreError with SQLite's
// message.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>

namespace clearcert::calibration::sqlite {

class Statement {
 public:
  Statement(sqlite3* db, std::string_view sql);
  ~Statement();
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  // Binds are 1-based, as in SQL's ?1, ?2 ...
  Statement& bind(int index, std::string_view text);  // copied
  // Not copied: `text` must stay valid until the statement is reset.
  Statement& bind_view(int index, std::string_view text);
  Statement& bind(int index, double value);
  Statement& bind(int index, std::int64_t value);
  Statement& bind_null(int index);
  Statement& bind_blob(int index, std::string_view bytes);

  // true while a row is available; false when done.
  bool step();
  // Runs to completion, ignoring rows.
  void run();
  void reset();

  std::int64_t int64(int column) const;
  double real(int column) const;
  bool is_null(int column) const;
  std::string_view text(int column) const;

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

// Resets a cached statement when the scope ends, so it never holds a read snapshot open.
class Use {
 public:
  explicit Use(Statement& s) : s_(s) { s_.reset(); }
  ~Use() { s_.reset(); }
  Statement* operator->() { return &s_; }
  Statement& operator*() { return s_; }

 private:
  Statement& s_;
};

class Connection {
 public:
  Connection(const std::filesystem::path& path, int busy_timeout_ms);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  // The cached prepared statement for `sql` (prepared on first use).
  Statement& prepare(std::string_view sql);
  // Prepares, runs and discards a one-off statement (schema changes, pragmas).
  void exec(std::string_view sql);
  sqlite3* handle() const { return db_; }

 private:
  sqlite3* db_ = nullptr;
  std::unordered_map<std::string, std::unique_ptr<Statement>> cache_;
};

// BEGIN IMMEDIATE (takes the write lock up front, so no deadlock on upgrade) or a deferred
// read transaction; rolls back in the destructor unless commit() ran.
class Transaction {
 public:
  enum class Kind { kRead, kWrite };
  Transaction(Connection& c, Kind kind);
  ~Transaction();
  void commit();

 private:
  Connection& c_;
  bool open_ = true;
};

[[noreturn]] void fail(sqlite3* db, std::string_view what);

}  // namespace clearcert::calibration::sqlite
