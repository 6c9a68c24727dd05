// The PostgreSQL test harness itself: the server it starts accepts a libpq connection and runs a
// query, comes back after an immediate (crash-like) stop, and leaves neither a process nor a
// directory behind.
#include "postgres_server.hpp"

#include <gtest/gtest.h>
#include <libpq-fe.h>

#include <filesystem>
#include <memory>
#include <string>

namespace clearcert::calibration::testing {
namespace {

struct PgConnDeleter {
  void operator()(PGconn* c) const { PQfinish(c); }
};
struct PgResultDeleter {
  void operator()(PGresult* r) const { PQclear(r); }
};

// The single value of `sql` on `uri`, or the error message prefixed with "error: ".
std::string query_one(const std::string& uri, const std::string& sql) {
  std::unique_ptr<PGconn, PgConnDeleter> conn(PQconnectdb(uri.c_str()));
  if (PQstatus(conn.get()) != CONNECTION_OK) {
    return "error: " + std::string(PQerrorMessage(conn.get()));
  }
  std::unique_ptr<PGresult, PgResultDeleter> result(PQexec(conn.get(), sql.c_str()));
  if (PQresultStatus(result.get()) != PGRES_TUPLES_OK || PQntuples(result.get()) != 1) {
    return "error: " + std::string(PQerrorMessage(conn.get()));
  }
  return PQgetvalue(result.get(), 0, 0);
}

TEST(PostgresServer, StartsAcceptsAConnectionAndStops) {
  if (const auto why = PostgresServer::unavailable()) GTEST_SKIP() << *why;
  std::filesystem::path dir;
  pid_t pid = -1;
  {
    PostgresServer server;
    dir = server.directory();
    pid = server.postmaster_pid();
    ASSERT_GT(pid, 0);
    EXPECT_FALSE(process_gone(pid));
    EXPECT_EQ(server.uri(),
              "postgresql://postgres@127.0.0.1:" + std::to_string(server.port()) + "/clearcert");
    EXPECT_EQ(query_one(server.uri(), "SELECT 1"), "1");
    EXPECT_EQ(query_one(server.uri(), "SHOW fsync"), "on");
    EXPECT_EQ(query_one(server.uri(), "SELECT current_database()"), "clearcert");

    // A crash-like stop: the port refuses connections until start() recovers the cluster,
    // with what was committed before.
    ASSERT_EQ(query_one(server.uri(), "CREATE TABLE t AS SELECT 42 AS v; SELECT v FROM t"), "42");
    server.stop_immediate();
    EXPECT_FALSE(server.running());
    EXPECT_TRUE(process_gone(pid));
    EXPECT_EQ(query_one(server.uri(), "SELECT 1").rfind("error: ", 0), 0u);
    server.start();
    EXPECT_TRUE(server.running());
    EXPECT_EQ(query_one(server.uri(), "SELECT v FROM t"), "42");

    const std::string other = server.create_database("second_db");
    EXPECT_EQ(query_one(other, "SELECT current_database()"), "second_db");
    server.drop_database("second_db");
    EXPECT_EQ(query_one(other, "SELECT 1").rfind("error: ", 0), 0u);
    pid = server.postmaster_pid();
    ASSERT_GT(pid, 0);
  }
  EXPECT_TRUE(process_gone(pid)) << "postmaster " << pid << " survived the harness";
  EXPECT_FALSE(std::filesystem::exists(dir)) << dir;
}

// The tests rely on byte order being asked for explicitly: the harness's default collation is
// linguistic, unlike a C-locale cluster on which any ORDER BY passes.
TEST(PostgresServer, DefaultCollationIsLinguistic) {
  if (const auto why = PostgresServer::unavailable()) GTEST_SKIP() << *why;
  PostgresServer server;
  EXPECT_EQ(query_one(server.uri(),
                      "SELECT string_agg(x, ',' ORDER BY x) FROM unnest(ARRAY['b', 'B', 'a']) x"),
            "a,b,B");
  EXPECT_EQ(query_one(server.uri(),
                      "SELECT string_agg(x, ',' ORDER BY x COLLATE \"C\") FROM "
                      "unnest(ARRAY['b', 'B', 'a']) x"),
            "B,a,b");
}

}  // namespace
}  // namespace clearcert::calibration::testing
