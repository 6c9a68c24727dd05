// The PostgreSQL store's connection (services/calibration/src/postgres/connection.hpp) against a
// real server: deferred statements go out with the next one, in order, and a failure among
// them fails that call, runs nothing after it and leaves the connection usable; a transaction's
// BEGIN goes out with its first statement, and its destructor rolls back what a failure left
// open.
#include <gtest/gtest.h>
#include <libpq-fe.h>

#include <random>
#include <string>

#include "postgres/connection.hpp"
#include "postgres_server.hpp"

namespace clearcert::calibration::postgres {
namespace {

std::string test_uri() { return testing::shared_test_database_uri(); }

// A table name no earlier run used.
std::string fresh_table() {
  static std::mt19937_64 rng(std::random_device{}());
  return "pipeline_" + std::to_string(rng() % 1'000'000'000);
}

// What another session sees this connection's backend doing: "idle", "idle in transaction" ...
std::string state_of(Connection& c, Connection& observer) {
  const Result r = observer.run("SELECT state FROM pg_stat_activity WHERE pid = $1",
                                Params().int64(PQbackendPID(c.native())));
  return std::string(r.text(0, 0));
}

std::int64_t rows_in(Connection& c, const std::string& table) {
  return c.run("SELECT count(*) FROM " + table).int64(0, 0);
}

TEST(PostgresConnection, DeferredStatementsRunFirstInOrderWithTheNextOne) {
  CLEARCERT_REQUIRE_POSTGRES();
  Connection c(test_uri(), "");
  Connection observer(test_uri(), "");
  c.defer_run("BEGIN");
  c.defer_run("SET LOCAL statement_timeout = 1234");
  c.defer_run("SET LOCAL statement_timeout = 4321");  // the later one wins: they ran in order
  EXPECT_EQ(state_of(c, observer), "idle") << "a deferred statement went out on its own";
  EXPECT_EQ(c.run("SHOW statement_timeout").text(0, 0), "4321ms");
  EXPECT_EQ(state_of(c, observer), "idle in transaction");
  c.run("ROLLBACK");
  EXPECT_EQ(c.run("SHOW statement_timeout").text(0, 0), "0") << "SET LOCAL outlived its BEGIN";
}

TEST(PostgresConnection, AStatementPreparedInAPipelineIsCachedAndAFailedOneIsNot) {
  CLEARCERT_REQUIRE_POSTGRES();
  Connection c(test_uri(), "");
  const std::string table = fresh_table();
  c.run("CREATE TABLE " + table + " (v BIGINT)");
  const std::string insert = "INSERT INTO " + table + " VALUES ($1)";
  c.defer_exec(insert, Params().int64(1));
  c.defer_exec(insert, Params().int64(2));  // the same statement twice: prepared once
  c.exec(insert, Params().int64(3));
  c.exec(insert, Params().int64(4));  // from the cache, outside a pipeline
  EXPECT_EQ(rows_in(c, table), 4);

  const std::string missing = fresh_table();
  const std::string select = "SELECT count(*) FROM " + missing + " WHERE 1 = $1";
  c.defer_exec(select, Params().int64(1));
  EXPECT_THROW(c.run("SELECT 1"), StoreError);
  c.run("CREATE TABLE " + missing + " (v BIGINT)");
  EXPECT_EQ(c.exec(select, Params().int64(1)).int64(0, 0), 0) << "the failed Parse was kept";
  c.run("DROP TABLE " + table);
  c.run("DROP TABLE " + missing);
}

TEST(PostgresConnection, AFailedDeferredStatementFailsTheNextCallAndRunsNothingAfterIt) {
  CLEARCERT_REQUIRE_POSTGRES();
  Connection c(test_uri(), "");
  const std::string table = fresh_table();
  c.run("CREATE TABLE " + table + " (v BIGINT PRIMARY KEY)");
  c.run("INSERT INTO " + table + " VALUES (1)");
  const std::string insert = "INSERT INTO " + table + " VALUES ($1)";
  c.defer_exec(insert, Params().int64(2));
  c.defer_exec(insert, Params().int64(1));  // a duplicate key
  c.defer_exec(insert, Params().int64(3));
  try {
    c.exec(insert, Params().int64(4));
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.sqlstate(), "23505") << e.what();
    EXPECT_NE(std::string(e.what()).find("INSERT INTO " + table), std::string::npos) << e.what();
  }
  // Without a BEGIN the pipeline was one implicit transaction: rolled back whole.
  EXPECT_EQ(rows_in(c, table), 1);
  EXPECT_EQ(PQpipelineStatus(c.native()), PQ_PIPELINE_OFF);
  EXPECT_EQ(PQtransactionStatus(c.native()), PQTRANS_IDLE);
  c.exec(insert, Params().int64(5));  // and the connection works on
  EXPECT_EQ(rows_in(c, table), 2);
  c.run("DROP TABLE " + table);
}

TEST(PostgresConnection, ATransactionSendsItsBeginWithItsFirstStatement) {
  CLEARCERT_REQUIRE_POSTGRES();
  Connection c(test_uri(), "");
  Connection observer(test_uri(), "");
  {
    Transaction tx(c);
    EXPECT_EQ(state_of(c, observer), "idle");
  }  // never used: nothing to roll back, nothing left deferred
  EXPECT_EQ(c.run("SELECT 1").int64(0, 0), 1);
  EXPECT_EQ(PQtransactionStatus(c.native()), PQTRANS_IDLE);
  {
    Transaction tx(c, "ISOLATION LEVEL REPEATABLE READ");
    EXPECT_EQ(c.run("SHOW transaction_isolation").text(0, 0), "repeatable read");
    EXPECT_EQ(state_of(c, observer), "idle in transaction");
    tx.commit();
  }
  EXPECT_EQ(PQtransactionStatus(c.native()), PQTRANS_IDLE);
}

TEST(PostgresConnection, ACommitAfterAFailedDeferredStatementThrowsAndTheTransactionRollsBack) {
  CLEARCERT_REQUIRE_POSTGRES();
  Connection c(test_uri(), "");
  const std::string table = fresh_table();
  c.run("CREATE TABLE " + table + " (v BIGINT CHECK (v > 0))");
  {
    Transaction tx(c);
    c.exec("INSERT INTO " + table + " VALUES ($1)", Params().int64(1));
    c.defer_exec("INSERT INTO " + table + " VALUES ($1)", Params().int64(-1));  // fails the check
    EXPECT_THROW(tx.commit(), StoreError);
    // COMMIT did not run: the failed transaction is still open until the guard goes.
    EXPECT_EQ(PQtransactionStatus(c.native()), PQTRANS_INERROR);
  }
  EXPECT_EQ(PQtransactionStatus(c.native()), PQTRANS_IDLE);
  EXPECT_EQ(rows_in(c, table), 0);
  {
    Transaction tx(c);
    c.exec("INSERT INTO " + table + " VALUES ($1)", Params().int64(2));
    c.defer_exec("INSERT INTO " + table + " VALUES ($1)", Params().int64(3));
    tx.commit();
  }
  EXPECT_EQ(rows_in(c, table), 2);
  c.run("DROP TABLE " + table);
}

}  // namespace
}  // namespace clearcert::calibration::postgres
