// Several calibration servers on one PostgreSQL database, as stateless replicas (issue 10): two
// real in-process servers, a real PostgreSQL server (one per binary, postgres_server.hpp).
//   - a watch on replica B sees an alias moved, and a version frozen, through replica A within
//     100 ms (LISTEN/NOTIFY, no polling);
//   - a replica started while PostgreSQL is down starts, reports NOT_SERVING and answers
//     UNAVAILABLE, then migrates and reports SERVING once PostgreSQL is up; it goes NOT_SERVING
//     and back with the database, and its open watch streams resume after the outage;
//   - under them, the store's listener wakes for every committed change of another store and
//     after every reconnect (a change may have been missed meanwhile).
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <libpq-fe.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <future>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "clearcert/calibration/postgres_store.hpp"
#include "health_check.hpp"
#include "postgres_server.hpp"
#include "server_process.hpp"
#include "support.hpp"

namespace clearcert::calibration::testing {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

constexpr const char* kFp = "0123456789abcdef";
constexpr const char* kStat = "cvar0.30";

PostgresServer* postgres() {
  if (PostgresServer::unavailable()) return nullptr;
  static PostgresServer server;
  return &server;
}

#define REQUIRE_POSTGRES() \
  if (!postgres()) GTEST_SKIP() << "no PostgreSQL server: " << *PostgresServer::unavailable()

ServerConfig replica_config(const TempDir& dir, const std::string& uri) {
  ServerConfig c = test_config(dir.path());
  c.database = uri;
  return c;
}

int health(int port, const std::string& service) { return check_health(port, service).status(); }

// Polls both health services until they report `status`; the time that took, or nullopt after
// `limit`.
std::optional<milliseconds> await_health(int port, int status, milliseconds limit) {
  const auto start = Clock::now();
  while (Clock::now() - start < limit) {
    if (health(port, "") == status && health(port, "clearcert.v1.Calibration") == status) {
      return std::chrono::duration_cast<milliseconds>(Clock::now() - start);
    }
    std::this_thread::sleep_for(milliseconds(20));
  }
  return std::nullopt;
}

StatusCode code_of(const std::function<void()>& call) {
  try {
    call();
  } catch (const RpcError& e) {
    return e.code();
  }
  return StatusCode::kOk;
}

// `sql`'s first value as an integer: 0 for a command that returns no rows, −1 for an error.
int query_int(PGconn* connection, const std::string& sql) {
  PGresult* r = PQexec(connection, sql.c_str());
  const ExecStatusType status = PQresultStatus(r);
  const int n = status == PGRES_TUPLES_OK    ? std::atoi(PQgetvalue(r, 0, 0))
                : status == PGRES_COMMAND_OK ? 0
                                             : -1;
  PQclear(r);
  return n;
}

// A database of one test's own, and an administrator's connection to `admin_database` (the
// test's database when empty). Both go when the test ends, after a failed assertion too.
class ScratchDatabase {
 public:
  explicit ScratchDatabase(std::string name, const std::string& admin_database = "")
      : name_(std::move(name)),
        uri_(postgres()->create_database(name_)),
        admin_(
            PQconnectdb(postgres()->uri(admin_database.empty() ? name_ : admin_database).c_str()),
            &PQfinish) {}
  ScratchDatabase(const ScratchDatabase&) = delete;
  ScratchDatabase& operator=(const ScratchDatabase&) = delete;
  ~ScratchDatabase() {
    admin_.reset();  // a connection to it would keep the database from being dropped
    postgres()->drop_database(name_);
  }

  const std::string& uri() const { return uri_; }
  PGconn* admin() const { return admin_.get(); }
  int query(const std::string& sql) const { return query_int(admin_.get(), sql); }

 private:
  std::string name_;
  std::string uri_;
  std::unique_ptr<PGconn, decltype(&PQfinish)> admin_;
};

// The versions a watch stream delivered, with when they arrived.
class Seen {
 public:
  void add(const VersionInfo& v) {
    std::lock_guard lock(m_);
    seen_.push_back({v.version, Clock::now()});
    cv_.notify_all();
  }
  // Waits until `count` versions arrived; the last one and its arrival time.
  std::optional<std::pair<std::uint64_t, Clock::time_point>> wait(std::size_t count,
                                                                  milliseconds limit) {
    std::unique_lock lock(m_);
    if (!cv_.wait_for(lock, limit, [&] { return seen_.size() >= count; })) return std::nullopt;
    return seen_[count - 1];
  }
  std::size_t size() {
    std::lock_guard lock(m_);
    return seen_.size();
  }

 private:
  std::mutex m_;
  std::condition_variable cv_;
  std::vector<std::pair<std::uint64_t, Clock::time_point>> seen_;
};

std::unique_ptr<Watch> watch(Client& client, const std::string& alias, Seen& seen,
                             std::atomic<int>& ended) {
  return client.watch_calibration(
      kFp, alias, [&](const VersionInfo& v) { seen.add(v); },
      [&](StatusCode code, const std::string&) { ended = static_cast<int>(code); });
}

FreezeRequest freeze_all() { return {kFp, kStat, {0.1}, AllSessions{}, ""}; }

// Until `pred` holds, for at most `limit`.
bool eventually(const std::function<bool()>& pred, milliseconds limit) {
  const auto start = Clock::now();
  while (!pred()) {
    if (Clock::now() - start > limit) return false;
    std::this_thread::sleep_for(milliseconds(5));
  }
  return true;
}

TEST(CalibrationReplicas, TheListenerWakesOnAnotherStoresChangesAndAfterEveryReconnect) {
  REQUIRE_POSTGRES();
  const std::string uri = postgres()->create_database("replicas_listener");
  {
    // A server that is down fails a plain open as unavailable; one that answers but has no such
    // database fails even an open that waits for the database: that is a configuration error.
    EXPECT_THROW(open_postgres_store("postgresql://postgres@127.0.0.1:1/x"), StoreUnavailable);
    PostgresOptions waiting;
    waiting.wait_for_database = true;
    EXPECT_NO_THROW(open_postgres_store("postgresql://postgres@127.0.0.1:1/x", waiting));
    try {
      open_postgres_store(postgres()->uri("no_such_database"), waiting);
      ADD_FAILURE() << "opened a database that does not exist";
    } catch (const StoreUnavailable& e) {
      ADD_FAILURE() << "a missing database counted as unavailable: " << e.what();
    } catch (const StoreError&) {
    }

    const auto store = open_postgres_store(uri);
    std::atomic<int> wakes{0};
    store->subscribe_changes([&] { ++wakes; });
    ASSERT_TRUE(eventually([&] { return wakes >= 1; }, milliseconds(3000)))
        << "no wake-up after the listener connected";
    std::this_thread::sleep_for(milliseconds(50));

    const auto other = open_postgres_store(uri);
    VersionInfo v;
    v.fingerprint = kFp;
    v.statistic = kStat;
    v.n = 1;
    v.windows = 1;
    v.quantiles = {{0.1, std::nullopt, 0.5}};
    v.sessions = {"s0000"};
    int before = wakes;
    other->create_version(v);
    EXPECT_TRUE(eventually([&] { return wakes > before; }, milliseconds(100))) << "freeze";
    std::this_thread::sleep_for(milliseconds(50));
    before = wakes;
    other->set_alias(kFp, "production", 1);
    EXPECT_TRUE(eventually([&] { return wakes > before; }, milliseconds(100))) << "alias";
    std::this_thread::sleep_for(milliseconds(50));
    // Reads and residuals are no change; nor is a move to a version that does not exist.
    before = wakes;
    other->append_residuals(make_records(kFp, kStat, 2, 2, 3));
    other->get_alias(kFp, "production");
    EXPECT_THROW(other->set_alias(kFp, "production", 9), NotFound);
    std::this_thread::sleep_for(milliseconds(200));
    EXPECT_EQ(wakes, before);

    // The listener's connection is cut and nothing changes: it reconnects and wakes anyway.
    PGconn* admin = PQconnectdb(uri.c_str());
    PGresult* r = PQexec(admin,
                         "SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE "
                         "datname = current_database() AND query LIKE 'LISTEN %'");
    EXPECT_EQ(PQresultStatus(r), PGRES_TUPLES_OK) << PQerrorMessage(admin);
    EXPECT_EQ(PQntuples(r), 1);
    PQclear(r);
    PQfinish(admin);
    EXPECT_TRUE(eventually([&] { return wakes > before; }, milliseconds(3000)))
        << "no wake-up after the listener reconnected";
    // And it listens again.
    std::this_thread::sleep_for(milliseconds(50));
    before = wakes;
    other->set_alias(kFp, "canary", 1);
    EXPECT_TRUE(eventually([&] { return wakes > before; }, milliseconds(100))) << "after reconnect";
  }
  postgres()->drop_database("replicas_listener");
}

TEST(CalibrationReplicas, AWatchOnOneReplicaSeesChangesMadeThroughAnotherWithin100ms) {
  REQUIRE_POSTGRES();
  const std::string uri = postgres()->create_database("replicas_watch");
  {
    TempDir dir_a, dir_b;
    CalibrationServer a(replica_config(dir_a, uri));
    CalibrationServer b(replica_config(dir_b, uri));
    // With the database up, a replica is SERVING as soon as it listens (its listener too).
    EXPECT_EQ(health(a.port(), "clearcert.v1.Calibration"), kServing);
    EXPECT_EQ(health(b.port(), ""), kServing);
    Client op_a = connect_insecure(a.port(), kOperatorToken);
    Client vehicle_a = connect_insecure(a.port(), kVehicleToken);
    Client vehicle_b = connect_insecure(b.port(), kVehicleToken);
    vehicle_a.submit_residuals(make_records(kFp, kStat, 20, 3, 1));
    op_a.freeze_version(freeze_all());
    op_a.freeze_version(freeze_all());
    op_a.set_alias(kFp, "production", 1);

    Seen production, latest;
    std::atomic<int> ended_production{-1}, ended_latest{-1};
    auto w1 = watch(vehicle_b, "production", production, ended_production);
    auto w2 = watch(vehicle_b, "latest", latest, ended_latest);
    ASSERT_TRUE(production.wait(1, milliseconds(5000)));
    ASSERT_TRUE(latest.wait(1, milliseconds(5000)));
    EXPECT_EQ(production.wait(1, milliseconds(0))->first, 1u);
    EXPECT_EQ(latest.wait(1, milliseconds(0))->first, 2u);

    // Alias moves through A: B's stream has each within 100 ms of A's acknowledgement.
    std::size_t n = 1;
    for (const std::uint64_t target : {2u, 1u, 2u}) {
      const auto called = Clock::now();
      op_a.set_alias(kFp, "production", target);
      const auto acknowledged = Clock::now();
      const auto got = production.wait(++n, milliseconds(5000));
      ASSERT_TRUE(got) << "alias move to " << target << " never reached replica B";
      EXPECT_EQ(got->first, target);
      const auto latency = std::chrono::duration_cast<std::chrono::microseconds>(
          std::max(got->second, acknowledged) - acknowledged);
      EXPECT_LE(latency, milliseconds(100)) << "alias move to " << target;
      std::printf("alias move through A seen on B %.1f ms after the call, %.1f ms after its ack\n",
                  std::chrono::duration<double, std::milli>(got->second - called).count(),
                  latency.count() / 1e3);
      // And B's unary read is not stale either.
      EXPECT_EQ(vehicle_b.get_calibration(kFp, kStat, 0.1, AliasName{"production"}).version,
                target);
    }
    // A new version frozen through A: B's "latest" stream has it within 100 ms.
    const auto called = Clock::now();
    const std::uint64_t v3 = op_a.freeze_version(freeze_all()).version;
    const auto acknowledged = Clock::now();
    const auto got = latest.wait(2, milliseconds(5000));
    ASSERT_TRUE(got) << "version " << v3 << " never reached replica B";
    EXPECT_EQ(got->first, v3);
    const auto latency = std::chrono::duration_cast<std::chrono::microseconds>(
        std::max(got->second, acknowledged) - acknowledged);
    EXPECT_LE(latency, milliseconds(100));
    std::printf(
        "version frozen through A seen on B %.1f ms after the call, %.1f ms after its ack\n",
        std::chrono::duration<double, std::milli>(got->second - called).count(),
        latency.count() / 1e3);

    w1->cancel();
    w2->cancel();
    w1->wait();
    w2->wait();
    EXPECT_EQ(production.size(), 4u);
    EXPECT_EQ(latest.size(), 2u);
  }
  postgres()->drop_database("replicas_watch");
}

TEST(CalibrationReplicas, AReplicaFollowsItsDatabaseDownAndUpAndItsWatchesResume) {
  REQUIRE_POSTGRES();
  PostgresServer& pg = *postgres();
  const std::string uri = pg.create_database("replicas_outage");  // empty: not migrated yet
  pg.stop_immediate();
  {
    TempDir dir;
    // Starts anyway (docs/calibration-service.md, "A replica started while PostgreSQL is
    // down"): that the constructor returns while PostgreSQL is still stopped, with no error,
    // is the check; the NOT_SERVING below shows it was still stopped. How long a start takes
    // is no requirement (it was a 2 s bound).
    CalibrationServer r(replica_config(dir, uri));
    EXPECT_EQ(health(r.port(), ""), kNotServing);
    EXPECT_EQ(health(r.port(), "clearcert.v1.Calibration"), kNotServing);
    Client op = connect_insecure(r.port(), kOperatorToken);
    Client vehicle = connect_insecure(r.port(), kVehicleToken);
    EXPECT_EQ(code_of([&] { vehicle.submit_residuals(make_records(kFp, kStat, 20, 3, 2)); }),
              StatusCode::kUnavailable);
    EXPECT_EQ(code_of([&] { vehicle.get_calibration(kFp, kStat, 0.1, Latest{}); }),
              StatusCode::kUnavailable);

    // PostgreSQL comes up: the replica migrates and serves by itself.
    pg.start();
    const auto up = await_health(r.port(), kServing, milliseconds(5000));
    ASSERT_TRUE(up) << "still not SERVING 5 s after PostgreSQL started";
    std::printf("SERVING %lld ms after PostgreSQL accepted connections\n",
                static_cast<long long>(up->count()));
    vehicle.submit_residuals(make_records(kFp, kStat, 20, 3, 2));
    EXPECT_EQ(op.freeze_version(freeze_all()).version, 1u);
    EXPECT_EQ(vehicle.get_calibration(kFp, kStat, 0.1, Latest{}).version, 1u);
    op.set_alias(kFp, "production", 1);

    Seen seen;
    std::atomic<int> ended{-1};
    auto w = watch(vehicle, "production", seen, ended);
    ASSERT_TRUE(seen.wait(1, milliseconds(5000)));

    // PostgreSQL goes away as in a crash: NOT_SERVING, UNAVAILABLE; the stream stays open.
    pg.stop_immediate();
    const auto down = await_health(r.port(), kNotServing, milliseconds(3000));
    ASSERT_TRUE(down) << "still SERVING 3 s after PostgreSQL stopped";
    std::printf("NOT_SERVING %lld ms after PostgreSQL stopped\n",
                static_cast<long long>(down->count()));
    EXPECT_EQ(code_of([&] { op.freeze_version(freeze_all()); }), StatusCode::kUnavailable);
    {
      // A stream opened now ends UNAVAILABLE, so that its client tries another replica.
      Seen refused_seen;
      std::atomic<int> refused{-1};
      auto r2 = watch(vehicle, "production", refused_seen, refused);
      r2->wait();
      EXPECT_EQ(refused.load(), static_cast<int>(StatusCode::kUnavailable));
    }
    EXPECT_EQ(ended.load(), -1) << "the watch stream ended with the database";

    pg.start();
    ASSERT_TRUE(await_health(r.port(), kServing, milliseconds(5000)));
    // SERVING includes the listener: changes made through another replica after the outage
    // reach the old stream as fast as before it.
    TempDir dir_a;
    CalibrationServer a(replica_config(dir_a, uri));
    Client op_a = connect_insecure(a.port(), kOperatorToken);
    EXPECT_EQ(op_a.freeze_version(freeze_all()).version, 2u);
    op_a.set_alias(kFp, "production", 2);
    const auto moved = Clock::now();
    const auto got = seen.wait(2, milliseconds(3000));
    ASSERT_TRUE(got) << "the watch stream did not resume after the outage";
    EXPECT_EQ(got->first, 2u);
    EXPECT_LE(std::max(got->second, moved) - moved, milliseconds(100));
    std::printf(
        "after the outage, alias move through A seen on the stream after %.1f ms\n",
        std::chrono::duration<double, std::milli>(std::max(got->second, moved) - moved).count());
    EXPECT_EQ(ended.load(), -1);
    w->cancel();
    w->wait();
  }
  pg.drop_database("replicas_outage");
}

// The failover set-up of docs/calibration-service.md ("Running a fleet store"): a URI that lists
// the primary and its standby with target_session_attrs=read-write. Here the first host is a
// port nobody serves (a primary that is gone): libpq moves on to the next, and the replica
// serves from it.
TEST(CalibrationReplicas, AUriListingSeveralHostsServesFromTheOneThatTakesWrites) {
  REQUIRE_POSTGRES();
  const std::string db = "replicas_hosts";
  postgres()->create_database(db);
  const int dead = free_port();  // a primary that is gone
  const std::string uri = "postgresql://postgres@127.0.0.1:" + std::to_string(dead) +
                          ",127.0.0.1:" + std::to_string(postgres()->port()) + "/" + db +
                          "?target_session_attrs=read-write";
  {
    TempDir dir;
    CalibrationServer replica(replica_config(dir, uri));
    EXPECT_EQ(health(replica.port(), "clearcert.v1.Calibration"), kServing);
    Client op = connect_insecure(replica.port(), kOperatorToken);
    EXPECT_EQ(op.submit_residuals(make_records(kFp, kStat, 10, 2, 3)).stored, 20u);
    EXPECT_EQ(op.freeze_version(freeze_all()).version, 1u);
  }
  postgres()->drop_database(db);
}

// database_connections sets a replica's pool: that many backends, and the listener's one more.
TEST(CalibrationReplicas, AReplicaHoldsTheConnectionsItIsConfiguredWith) {
  REQUIRE_POSTGRES();
  const ScratchDatabase db("replicas_pool", "postgres");
  ASSERT_EQ(PQstatus(db.admin()), CONNECTION_OK) << PQerrorMessage(db.admin());
  auto backends = [&] {
    return db.query(
        "SELECT count(*) FROM pg_stat_activity WHERE datname = 'replicas_pool' "
        "AND application_name = 'clearcert-calibration'");
  };
  for (const int connections : {1, 6}) {
    TempDir dir;
    ServerConfig config = replica_config(dir, db.uri());
    config.database_connections = connections;
    CalibrationServer replica(config);
    ASSERT_TRUE(await_health(replica.port(), kServing, milliseconds(5000)));
    EXPECT_TRUE(eventually([&] { return backends() == connections + 1; }, milliseconds(3000)))
        << backends() << " backends for database_connections " << connections;
    // Calls beyond the pool wait for a connection rather than failing.
    std::vector<std::thread> clients;
    std::atomic<int> stored{0};
    for (int i = 0; i < 4; ++i) {
      clients.emplace_back([&, i] {
        Client c = connect_insecure(replica.port(), kVehicleToken);
        const std::string prefix = "pool" + std::to_string(connections) + "-" + std::to_string(i);
        stored +=
            static_cast<int>(c.submit_residuals(make_records(kFp, kStat, 5, 2, i, prefix)).stored);
      });
    }
    for (std::thread& t : clients) t.join();
    EXPECT_EQ(stored, 4 * 10);
    EXPECT_EQ(backends(), connections + 1);
  }
}

// ingest_workers bounds the batches in the store at once: with session_summaries locked, as
// many batches wait on the lock as there are workers, and the rest wait, parsed, for one.
TEST(CalibrationReplicas, IngestWorkersBoundTheBatchesInTheStoreAtOnce) {
  REQUIRE_POSTGRES();
  const ScratchDatabase db("replicas_workers");
  ASSERT_EQ(PQstatus(db.admin()), CONNECTION_OK) << PQerrorMessage(db.admin());
  auto waiting_on_a_lock = [&] {
    return db.query(
        "SELECT count(*) FROM pg_stat_activity WHERE datname = 'replicas_workers' "
        "AND application_name = 'clearcert-calibration' AND wait_event_type = 'Lock'");
  };
  constexpr int kClients = 4;
  for (const int workers : {1, 3}) {
    TempDir dir;
    ServerConfig config = replica_config(dir, db.uri());
    config.database_connections = kClients;  // a connection for every batch: only workers bind
    config.ingest_workers = workers;
    CalibrationServer replica(config);
    ASSERT_TRUE(await_health(replica.port(), kServing, milliseconds(5000)));
    // New sessions: each batch inserts summary rows, which SHARE mode blocks.
    ASSERT_EQ(db.query("BEGIN; LOCK TABLE session_summaries IN SHARE MODE"), 0);
    std::vector<std::thread> clients;
    std::atomic<int> stored{0};
    for (int i = 0; i < kClients; ++i) {
      clients.emplace_back([&, i] {
        Client c = connect_insecure(replica.port(), kVehicleToken);
        const std::string prefix = "workers" + std::to_string(workers) + "-" + std::to_string(i);
        stored +=
            static_cast<int>(c.submit_residuals(make_records(kFp, kStat, 5, 2, i, prefix)).stored);
      });
    }
    EXPECT_TRUE(eventually([&] { return waiting_on_a_lock() == workers; }, milliseconds(5000)))
        << waiting_on_a_lock() << " batches in the store for ingest_workers " << workers;
    std::this_thread::sleep_for(milliseconds(300));  // no more come
    EXPECT_EQ(waiting_on_a_lock(), workers);
    ASSERT_EQ(db.query("COMMIT"), 0);
    for (std::thread& t : clients) t.join();
    EXPECT_EQ(stored, kClients * 10);
  }
}

// A batch whose call is cancelled while it waits for an ingest worker (here its deadline
// passes) is not stored: the worker skips it. The next batch's acknowledgement shows that the
// worker, which takes batches in order, is past it.
TEST(CalibrationReplicas, ABatchCancelledWhileWaitingForAWorkerIsNotStored) {
  REQUIRE_POSTGRES();
  const ScratchDatabase db("replicas_cancelled");
  ASSERT_EQ(PQstatus(db.admin()), CONNECTION_OK) << PQerrorMessage(db.admin());
  {  // the replica goes before its database
    TempDir dir;
    ServerConfig config = replica_config(dir, db.uri());
    config.ingest_workers = 1;
    CalibrationServer replica(config);
    ASSERT_TRUE(await_health(replica.port(), kServing, milliseconds(5000)));
    ASSERT_EQ(db.query("BEGIN; LOCK TABLE session_summaries IN SHARE MODE"), 0);
    std::thread first([&] {
      Client c = connect_insecure(replica.port(), kVehicleToken);
      EXPECT_EQ(c.submit_residuals(make_records(kFp, kStat, 5, 2, 1, "first")).stored, 10u);
    });
    ASSERT_TRUE(eventually(
        [&] {
          return db.query(
                     "SELECT count(*) FROM pg_stat_activity WHERE datname = "
                     "'replicas_cancelled' AND wait_event_type = 'Lock'") == 1;
        },
        milliseconds(5000)));  // the one worker is in the store, waiting on the lock
    ConnectOptions hasty;
    hasty.address = "127.0.0.1:" + std::to_string(replica.port());
    hasty.insecure = true;
    hasty.token = kVehicleToken;
    hasty.deadline = milliseconds(300);
    Client late = Client::connect(hasty);
    EXPECT_THROW(late.submit_residuals(make_records(kFp, kStat, 5, 2, 2, "cancelled")), RpcError);
    ASSERT_EQ(db.query("COMMIT"), 0);
    first.join();
    Client next = connect_insecure(replica.port(), kVehicleToken);
    EXPECT_EQ(next.submit_residuals(make_records(kFp, kStat, 5, 2, 3, "next")).stored, 10u);
    EXPECT_EQ(db.query("SELECT count(*) FROM session_summaries WHERE session LIKE 'cancelled%'"),
              0);
    EXPECT_EQ(db.query("SELECT count(*) FROM session_summaries WHERE session LIKE 'first%'"), 5);
  }
}

}  // namespace
}  // namespace clearcert::calibration::testing
