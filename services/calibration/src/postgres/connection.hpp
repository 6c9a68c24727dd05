// A thin RAII layer over libpq for the PostgreSQL store only: a connection that prepares each
// statement once and caches it, parameters and results in binary format (doubles travel as
// their IEEE bits, so they round-trip exactly, infinities included), and a transaction guard
// that rolls back unless committed. Errors throw Error (a StoreError) naming the database,
// never the password; StoreUnavailable when the server cannot be reached or the connection
// is lost (refused, shut down, restarting), so the caller can tell "try later" from a bug.
#pragma once

#include <libpq-fe.h>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "clearcert/calibration/store.hpp"

namespace clearcert::calibration::postgres {

// Type OIDs of the built-in types the store uses (fixed since PostgreSQL 7; catalog/pg_type.h
// is a server header).
inline constexpr Oid kInt8 = 20;
inline constexpr Oid kText = 25;
inline constexpr Oid kFloat8 = 701;
inline constexpr Oid kBytea = 17;
inline constexpr Oid kTextArray = 1009;
inline constexpr Oid kInt8Array = 1016;
inline constexpr Oid kFloat8Array = 1022;

// A StoreError that keeps the SQLSTATE, so callers can retry deadlocks and serialization
// failures; empty when the failure is not the server's (connection lost, bad reply).
class Error : public StoreError {
 public:
  Error(const std::string& message, std::string sqlstate)
      : StoreError(message), sqlstate_(std::move(sqlstate)) {}
  const std::string& sqlstate() const { return sqlstate_; }
  // Deadlock or serialization failure: the transaction did nothing and may simply run again.
  bool retryable() const { return sqlstate_ == "40P01" || sqlstate_ == "40001"; }

 private:
  std::string sqlstate_;
};

// A one-dimensional array parameter in PostgreSQL's binary array format. `count` elements
// must follow, none of them NULL.
class ArrayParam {
 public:
  ArrayParam(Oid element, std::size_t count);
  ArrayParam& add(std::string_view text);
  ArrayParam& add(std::int64_t value);
  ArrayParam& add(double value);
  std::string take() { return std::move(bytes_); }

 private:
  std::string bytes_;
};

// `values` in the text form of a PostgreSQL array, every element quoted ({"a","b \"c\""}):
// one array per row of an unnest, cast with ::text[] in the statement, where a binary array
// parameter cannot help (PostgreSQL has no arrays of arrays of different lengths).
std::string array_literal(std::span<const std::string_view> values);

// The parameters of one statement, $1, $2 ... in the order they are added; values are
// copied, so temporaries are fine.
class Params {
 public:
  Params& text(std::string_view value) { return add(kText, std::string(value)); }
  Params& bytea(std::string_view value) { return add(kBytea, std::string(value)); }
  Params& int64(std::int64_t value);
  Params& float8(double value);
  Params& null(Oid type);
  Params& array(Oid array_type, ArrayParam value) { return add(array_type, value.take()); }

  int size() const { return static_cast<int>(types_.size()); }
  const Oid* types() const { return types_.data(); }
  const char* const* values() const;  // valid until the next add
  const int* lengths() const { return lengths_.data(); }
  const int* formats() const { return formats_.data(); }

 private:
  Params& add(Oid type, std::string bytes);

  std::vector<Oid> types_;
  std::vector<std::string> values_;
  std::vector<char> is_null_;
  mutable std::vector<const char*> pointers_;  // into values_ (short strings move with it)
  std::vector<int> lengths_;
  std::vector<int> formats_;
};

// A result in binary format; cells are read by their type's width.
class Result {
 public:
  explicit Result(PGresult* r) : r_(r) {}
  int rows() const { return PQntuples(r_.get()); }
  // Rows a command changed (INSERT, UPDATE ...), and its tag ("COMMIT", "ROLLBACK" ...).
  std::uint64_t affected() const;
  std::string_view status() const { return PQcmdStatus(r_.get()); }
  bool is_null(int row, int column) const { return PQgetisnull(r_.get(), row, column) != 0; }
  std::string_view text(int row, int column) const;
  std::int64_t int64(int row, int column) const;  // int2, int4 or int8
  double float8(int row, int column) const;

 private:
  struct Clear {
    void operator()(PGresult* r) const { PQclear(r); }
  };
  std::unique_ptr<PGresult, Clear> r_;
};

class Connection {
 public:
  // `uri` in libpq syntax; `password_file` (may be empty) goes to libpq as `passfile`.
  // Sets up the session: synchronous_commit on, UTF-8, warnings only.
  Connection(const std::string& uri, const std::string& password_file);
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  // The cached prepared statement for `sql` (prepared on first use with the parameter types
  // of that call), run with `params`.
  Result exec(const std::string& sql, const Params& params = {});
  // A one-off statement, not prepared (transaction control, schema changes, DECLARE).
  Result run(const std::string& sql, const Params& params = {});

  // A statement whose result is only checked (BEGIN, SET LOCAL, an UPDATE), sent with the next
  // exec() or run() in one round trip (libpq's pipeline mode): as exec() runs it, or as run().
  // It must return no rows, as its results are read only once everything is sent. A failure is
  // thrown by that next call, and the statements after the one that failed do not run.
  void defer_exec(const std::string& sql, Params params = {});
  void defer_run(std::string sql);
  // Sends what is deferred now, on its own (before a COPY, which cannot be pipelined).
  void flush_deferred();
  // Forgets what is deferred and not sent yet.
  void discard_deferred() { deferred_.clear(); }

  // false once the server is gone; reconnect() then tries again (the statement cache goes).
  bool ok() const { return PQstatus(conn_.get()) == CONNECTION_OK; }
  // ok(), after reading what the server sent meanwhile without waiting: a server that shut
  // down has closed the socket, and libpq notices only when it reads. No round trip.
  bool alive();
  void reconnect();

  // The libpq handle, for the change listener that waits on its socket.
  PGconn* native() { return conn_.get(); }

  // "postgresql <database>", the prefix of every error message.
  const std::string& name() const { return name_; }
  // The libpq connection, for what has no wrapper here (postgres/copy_in.hpp).
  PGconn* handle() const { return conn_.get(); }
  [[noreturn]] void fail(std::string_view what, const PGresult* r = nullptr) const;

 private:
  struct Finish {
    void operator()(PGconn* c) const { PQfinish(c); }
  };
  struct Statement {
    const std::string* sql;
    const Params* params;
    bool prepared;  // as exec() runs it, else as run()
  };
  struct Deferred {
    std::string sql;
    Params params;
    bool prepared;
  };

  Result check(PGresult* r, std::string_view what) const;
  [[noreturn]] void raise(std::string_view what, const PGresult* r, bool unavailable) const;
  void set_up_session();
  // The deferred statements, then `last` (if any), in one pipeline; `last`'s result.
  Result pipeline(const Statement* last);
  // After a pipeline that could not be sent or read to its end: a live session is made again
  // (reconnect()), so that no reply of it is left for the next call.
  void abandon_pipeline();

  std::unique_ptr<PGconn, Finish> conn_;
  std::string name_;
  std::string password_;  // scrubbed from libpq's messages, which may quote the URI
  std::unordered_map<std::string, std::string> prepared_;  // sql -> statement name
  std::vector<Deferred> deferred_;
};

// BEGIN (with `mode`, e.g. "ISOLATION LEVEL REPEATABLE READ, READ ONLY"), deferred: it goes
// out with the transaction's first statement. The destructor rolls back a transaction that is
// still open on the server (commit() did not run, or a statement deferred to it failed).
class Transaction {
 public:
  explicit Transaction(Connection& c, std::string_view mode = {});
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit();

 private:
  Connection& c_;
};

// What a URI is fit to be shown as: the database it names (its dbname, else its user, libpq's
// default), and the URI rebuilt without its password.
std::string database_name(const std::string& uri);
std::string redacted_uri(const std::string& uri);
// True when the URI itself carries a password.
bool uri_has_password(const std::string& uri);

}  // namespace clearcert::calibration::postgres
