// A real PostgreSQL server for tests: a private cluster in a temporary directory, on 127.0.0.1
// and an ephemeral port, trust authentication for the user `postgres`.
//
// Contract:
//   - the constructor finds the server binaries (env CLEARCERT_PG_BINDIR, then
//     /usr/lib/postgresql/15/bin, then `pg_config --bindir`), runs initdb, starts the server
//     (pg_ctl -w: it accepts connections when the constructor returns) and creates the database
//     "clearcert"; it throws std::runtime_error with the command's output and the tail of the
//     server log when any step fails. Call unavailable() first to skip instead.
//   - PostgreSQL refuses to run as root: as root the directory belongs to the `postgres` user and
//     the server-side binaries run through `runuser -u postgres --`; otherwise they run as the
//     current user. Client binaries (createdb, dropdb) always run as the current user.
//   - the cluster's default collation is ICU "en-US" (linguistic: "a" < "B" < "b"), so a store
//     that means byte order must say so (COLLATE "C") rather than pass by the luck of a C locale.
//   - fsync is on: an acknowledged commit is on disk, as on a production server (crash
//     recovery syncs the data directory with one syncfs, as PostgreSQL >= 14 allows).
//   - the destructor stops the server (-m fast), waits until the postmaster process is gone and
//     removes the directory. No subprocess runs through a shell with our strings in it.
//   - `settings` ("name = value" lines, trusted: the caller's own) go into postgresql.conf after
//     the harness's, e.g. a benchmark's shared_preload_libraries.
//   - not thread-safe: one thread drives the server; any number of clients may connect.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace clearcert::calibration::testing {

class PostgresServer {
 public:
  // Why a server cannot run here (no binaries; root without a `postgres` user or runuser), or
  // nullopt when it can.
  static std::optional<std::string> unavailable();

  explicit PostgresServer(const std::vector<std::string>& settings = {});
  ~PostgresServer();
  PostgresServer(const PostgresServer&) = delete;
  PostgresServer& operator=(const PostgresServer&) = delete;

  // "postgresql://postgres@127.0.0.1:PORT/DB", DB "clearcert" by default.
  std::string uri(const std::string& database = "clearcert") const;
  int port() const { return port_; }

  // Creates an empty database (name: [a-z0-9_], at most 63 bytes) and returns its uri.
  std::string create_database(const std::string& name);
  // Drops it (nobody may be connected). A test that is done with its database drops it, so
  // that the server's shutdown checkpoint does not write out every database a suite made.
  void drop_database(const std::string& name);

  // pg_ctl stop -m immediate: the postmaster and its backends quit without a checkpoint, as in a
  // crash; the next start() runs crash recovery. Waits until the postmaster is gone.
  void stop_immediate();
  // Starts the stopped server again on the same port and waits until it accepts connections.
  void start();
  bool running() const;

  const std::filesystem::path& directory() const { return dir_; }
  std::filesystem::path data_directory() const { return dir_ / "data"; }
  // The postmaster's process id from data/postmaster.pid, or -1 when there is none.
  pid_t postmaster_pid() const;
  // The last `lines` lines of the server log.
  std::string log_tail(std::size_t lines = 40) const;

 private:
  // Starts on port_ (pg_ctl -w start); false with the reason in `error` when it fails.
  bool try_start(std::string& error);
  // Runs the client `program` (createdb, dropdb) on `database` ([a-z0-9_], at most 63 bytes).
  void client(const std::string& program, const std::string& database);
  void stop(const char* mode);
  // stop("immediate") if a server runs, ignoring errors: for paths with an error to report.
  void stop_quietly() noexcept;

  std::filesystem::path bindir_;
  std::filesystem::path dir_;
  bool as_postgres_user_ = false;  // root: server binaries run through runuser
  int port_ = 0;
};

// A database of its own on `server` for one test or one store, dropped when this goes (declare
// it before the stores that use it). A failed drop is ignored: a database left behind costs
// only space, and goes with the server's directory.
class ScratchDatabase {
 public:
  ScratchDatabase(PostgresServer& server, std::string name)
      : server_(server), name_(std::move(name)), uri_(server_.create_database(name_)) {}
  ~ScratchDatabase();
  ScratchDatabase(const ScratchDatabase&) = delete;
  ScratchDatabase& operator=(const ScratchDatabase&) = delete;

  const std::string& name() const { return name_; }
  const std::string& uri() const { return uri_; }

 private:
  PostgresServer& server_;
  std::string name_;
  std::string uri_;
};

// The database a test binary's PostgreSQL tests share: CLEARCERT_TEST_POSTGRES_URI when set (an
// existing server, where the tests may create tables and databases), else a server this process
// starts on first use and stops at exit. Empty when neither can be had (unavailable() says why).
std::string shared_test_database_uri();

// Skips the test, saying why, when shared_test_database_uri() is empty.
#define CLEARCERT_REQUIRE_POSTGRES()                                                  \
  if (::clearcert::calibration::testing::shared_test_database_uri().empty()) {        \
    GTEST_SKIP() << "no PostgreSQL server: "                                          \
                 << *::clearcert::calibration::testing::PostgresServer::unavailable() \
                 << " (or set CLEARCERT_TEST_POSTGRES_URI)";                          \
  }

// True when no process `pid` exists any more (a zombie counts as gone: it is only waiting for a
// parent, possibly a container's init, to reap it).
bool process_gone(pid_t pid);

}  // namespace clearcert::calibration::testing
