// Clients that know several replicas (issue 10): the address-list grammar, and real replicas on
// one real PostgreSQL database (one server for the whole binary) — a replica killed with
// SIGKILL while a client submits, two replicas ingesting and freezing at once, and
// `clearcert calib` given a list, its watch moving to the other replica when its own shuts down.
#include <gtest/gtest.h>
#include <signal.h>
#include <stdio.h>
#include <sys/wait.h>

#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <thread>

#include "clearcert/calibration/address_list.hpp"
#include "clearcert/calibration/postgres_store.hpp"
#include "clearcert/error.hpp"
#include "dns_responder.hpp"
#include "http_scrape.hpp"
#include "postgres_server.hpp"
#include "server_process.hpp"
#include "support.hpp"

namespace clearcert::calibration::testing {
namespace {

using namespace std::chrono_literals;

// ---------------------------------------------------------------- the address list

std::string field_of_bad(const std::string& list, const std::string& option = "--address") {
  try {
    grpc_target(list, option);
  } catch (const InvalidArgument& e) {
    return e.field() + " | " + e.reason();
  }
  return "accepted: " + grpc_target(list, option);
}

TEST(AddressList, TurnsOperatorListsIntoGrpcTargets) {
  // One entry stays as it was: gRPC's dns resolver takes names and literals alike.
  EXPECT_EQ(grpc_target("127.0.0.1:50051", "--address"), "127.0.0.1:50051");
  EXPECT_EQ(grpc_target("calibration.fleet:50051", "--address"), "calibration.fleet:50051");
  EXPECT_EQ(grpc_target("[::1]:50051", "--address"), "[::1]:50051");
  EXPECT_EQ(grpc_target("127.0.0.1:5001,127.0.0.1:5002", "--address"),
            "ipv4:127.0.0.1:5001,127.0.0.1:5002");
  EXPECT_EQ(grpc_target("[::1]:5001,[::1]:5002", "--address"), "ipv6:[::1]:5001,[::1]:5002");
  // Blanks after a comma, as operators type lists, are dropped.
  EXPECT_EQ(grpc_target(" 127.0.0.1:5001, 127.0.0.2:5002 ", "--address"),
            "ipv4:127.0.0.1:5001,127.0.0.2:5002");
  EXPECT_EQ(grpc_target("ipv4:127.0.0.1:5001, 127.0.0.2:5002", "--address"),
            "ipv4:127.0.0.1:5001,127.0.0.2:5002");
  // Targets that name their scheme pass through, once checked.
  for (const char* target :
       {"ipv4:127.0.0.1:5001,127.0.0.2:5002", "ipv6:[::1]:5001", "dns:///calibration.fleet:50051",
        "dns:calibration.fleet:50051", "unix:/run/clearcert/calibration.sock"}) {
    EXPECT_EQ(grpc_target(target, "--address"), target);
  }
}

TEST(AddressList, BadListsNameTheOption) {
  const auto bad = [](const std::string& list, const std::string& reason_part) {
    const std::string got = field_of_bad(list, "config.calibration.address");
    EXPECT_EQ(got.rfind("config.calibration.address | ", 0), 0u) << list << " -> " << got;
    EXPECT_NE(got.find(reason_part), std::string::npos) << list << " -> " << got;
  };
  bad("", "must not be empty");
  bad("127.0.0.1:5001,", "entry 2 is empty");
  bad(",127.0.0.1:5001", "entry 1 is empty");
  bad("127.0.0.1:5001,,127.0.0.1:5002", "entry 2 is empty");
  bad("127.0.0.1:5001, ,127.0.0.1:5002", "entry 2 is empty");
  bad("  ", "the address is empty");
  bad("127.0.0.1", "no port");
  bad("127.0.0.1:5001,127.0.0.1", "no port");
  bad("127.0.0.1:", "port '' is not a number");
  bad("127.0.0.1:0", "port '0'");
  bad("127.0.0.1:65536", "port '65536'");
  bad("127.0.0.1:50x51", "port '50x51'");
  bad("::1:5001", "several ':'");
  bad("[::1:5001", "'[' without ']'");
  bad("[127.0.0.1]:5001", "not an IPv6 address");
  bad("127.0.0.1:5001,[::1]:5002", "mixes IPv4 and IPv6");
  bad("calib-a.fleet:5001,calib-b.fleet:5002", "entry 1 (calib-a.fleet) is a host name");
  bad("ipv4:127.0.0.1:5001,[::1]:5002", "entry 2 (::1) is not an IPv4 address");
  bad("ipv4:127.0.0.1", "no port");
  bad("dns:///calibration.fleet", "no port");
  bad("dns:///a.fleet:5001,b.fleet:5002", "one name");
  // The CLI's flag is named as such.
  EXPECT_EQ(field_of_bad("127.0.0.1:5001,").rfind("--address | ", 0), 0u);
}

TEST(AddressList, ConnectThrowsNamingTheOption) {
  ConnectOptions o;
  o.address = "127.0.0.1:5001,127.0.0.1";
  o.address_option = "config.calibration.address";
  o.insecure = true;
  try {
    Client::connect(o);
    FAIL() << "a list with a missing port was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "config.calibration.address");
  }
}

// ---------------------------------------------------------------- a list over TLS

// Two TLS replicas (certificates from deploy/certs/make-dev-certs.sh: SAN 127.0.0.1 and
// localhost), each on its own SQLite file so that each one's share can be counted: calls are
// spread over both (round_robin, not pick_first), with and without a server name override;
// the name checked without one is the first entry's, and a wrong override is refused.
TEST(ReplicaList, TlsSpreadsCallsOverBothReplicas) {
  TempDir dir;
  const std::string command = std::string(CLEARCERT_SOURCE_DIR) +
                              "/deploy/certs/make-dev-certs.sh '" +
                              (dir.path() / "certs").string() + "' localhost >/dev/null";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  auto tls_config = [&](const std::string& name) {
    std::filesystem::create_directories(dir.path() / name);
    ServerConfig c = test_config(dir.path() / name);
    c.insecure = false;
    c.tls_certificate = dir.path() / "certs/server.crt";
    c.tls_key = dir.path() / "certs/server.key";
    return c;
  };
  const ServerConfig config_a = tls_config("a"), config_b = tls_config("b");
  CalibrationServer a(config_a), b(config_b);
  std::string addresses = "127.0.0.1:";
  addresses.append(std::to_string(a.port())).append(",127.0.0.1:").append(std::to_string(b.port()));
  auto connect = [&](const std::string& server_name) {
    ConnectOptions o;
    o.address = addresses;
    o.root_certificate_pem = read_file(dir.path() / "certs/ca.crt");
    o.tls_server_name = server_name;
    o.token = kVehicleToken;
    o.deadline = std::chrono::milliseconds(3000);
    return Client::connect(o);
  };
  int session = 0;
  for (const std::string server_name : {"localhost", ""}) {
    Client client = connect(server_name);
    for (int i = 0; i < 4; ++i) {
      std::string prefix = "tls";
      prefix.append(std::to_string(session++)).append("s");
      EXPECT_EQ(client.submit_residuals(make_records("tlsfp", "nominal", 1, 5, 1, prefix)).stored,
                5u)
          << "server name '" << server_name << "'";
    }
  }
  const std::string count = "SELECT count(*) FROM residuals";
  EXPECT_EQ(sql_int(config_a.database, count) + sql_int(config_b.database, count), 40);
  EXPECT_GT(sql_int(config_a.database, count), 0);
  EXPECT_GT(sql_int(config_b.database, count), 0);
  try {
    connect("calibration.fleet").submit_residuals(make_records("tlsfp", "nominal", 1, 1, 1));
    ADD_FAILURE() << "a certificate without the name was accepted";
  } catch (const RpcError& e) {
    EXPECT_EQ(e.code(), StatusCode::kUnavailable);
  }
}

// One name with two address records (served by dns_responder.hpp to gRPC's dns resolver),
// replicas on 127.0.0.1 and 127.0.0.2 with the same port, each on its own SQLite file: calls
// reach both, and when one stops the name keeps working through the other.
TEST(ReplicaList, ADnsNameWithTwoAddressRecordsReachesBothReplicas) {
  TempDir dir;
  const int port = free_port();
  auto config = [&](const std::string& name, const std::string& ip) {
    std::filesystem::create_directories(dir.path() / name);
    ServerConfig c = test_config(dir.path() / name);
    c.listen = ip + ":" + std::to_string(port);
    return c;
  };
  const ServerConfig config_a = config("a", "127.0.0.1"), config_b = config("b", "127.0.0.2");
  auto a = std::make_unique<CalibrationServer>(config_a);
  CalibrationServer b(config_b);
  DnsResponder dns({"127.0.0.1", "127.0.0.2"});
  std::string target = "dns://127.0.0.1:";
  target.append(std::to_string(dns.port()))
      .append("/calibration.test:")
      .append(std::to_string(port));
  ConnectOptions o;
  o.address = target;
  o.insecure = true;
  o.token = kVehicleToken;
  Client client = Client::connect(o);
  int session = 0;
  auto submit_four = [&] {
    for (int i = 0; i < 4; ++i) {
      std::string prefix = "dns";
      prefix.append(std::to_string(session++)).append("s");
      EXPECT_EQ(client.submit_residuals(make_records("dnsfp", "nominal", 1, 5, 1, prefix)).stored,
                5u);
    }
  };
  const std::string count = "SELECT count(*) FROM residuals";
  submit_four();
  const std::int64_t on_a = sql_int(config_a.database, count);
  EXPECT_GT(on_a, 0);
  EXPECT_GT(sql_int(config_b.database, count), 0);
  EXPECT_EQ(on_a + sql_int(config_b.database, count), 20);
  EXPECT_GT(dns.queries(), 0);

  a.reset();  // stops A: the name's other address carries on
  submit_four();
  EXPECT_EQ(on_a + sql_int(config_b.database, count), 40);
}

// ---------------------------------------------------------------- replicas on PostgreSQL

class Failover : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (PostgresServer::unavailable()) return;
    postgres_ = std::make_unique<PostgresServer>();
  }
  static void TearDownTestSuite() { postgres_.reset(); }
  void SetUp() override {
    if (const auto why = PostgresServer::unavailable()) GTEST_SKIP() << *why;
  }
  // Dropped when the test is done (its servers and clients are gone by then), so that the
  // server's shutdown checkpoint does not write it out. A killed replica's backends may take a
  // moment to notice their client is gone.
  void TearDown() override {
    if (database_.empty()) return;
    for (int attempt = 0;; ++attempt) {
      try {
        postgres_->drop_database(database_);
        return;
      } catch (const std::exception&) {
        if (attempt == 50) throw;
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    }
  }
  std::string database(const std::string& name) {
    database_ = name;
    return postgres_->create_database(name);
  }

  // A replica's config: `database`, plaintext on 127.0.0.1:`port` (0: ephemeral).
  ServerConfig replica_config(const std::string& database, int port) const {
    ServerConfig c = test_config(dir_.path());
    c.database = database;
    c.listen = "127.0.0.1:" + std::to_string(port);
    return c;
  }

  static inline std::unique_ptr<PostgresServer> postgres_;
  TempDir dir_;
  std::string database_;
};

Client connect_list(const std::string& addresses, const std::string& token) {
  ConnectOptions o;
  o.address = addresses;
  o.insecure = true;
  o.token = token;
  return Client::connect(o);
}

std::string list_of(int a, int b) {
  std::string s = "127.0.0.1:";
  s.append(std::to_string(a)).append(",127.0.0.1:").append(std::to_string(b));
  return s;
}

std::string batch_session(int batch) {
  std::string s = "k";
  s.append(std::to_string(batch));
  return s;
}

// Waits until `counter` reaches `target` (or 10 s pass: the test then fails on what it counts).
void await(const std::atomic<int>& counter, int target) {
  for (int i = 0; i < 10'000 && counter < target; ++i) std::this_thread::sleep_for(1ms);
}

// Whether the server whose /metrics listen on `metrics_port` acknowledges a SubmitResiduals
// within `timeout` (polled: /metrics refuses until the server is up).
bool served_a_batch(int metrics_port, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  const std::string series =
      "clearcert_calibration_rpc_seconds_count{code=\"OK\",method=\"SubmitResiduals\"}";
  while (std::chrono::steady_clock::now() < deadline) {
    try {
      if (clearcert::testing::sample(clearcert::testing::http_get(metrics_port), series)
              .value_or(0) >= 1) {
        return true;
      }
    } catch (const std::runtime_error&) {  // not listening yet
    }
    std::this_thread::sleep_for(20ms);
  }
  return false;
}

// The real binary twice on one database; a client with both addresses submits batches without
// pause while replica A is killed, restarted on its port, then B is killed. Every call must be
// acknowledged (the retries found the live replica), every batch stored exactly once.
TEST_F(Failover, KilledReplicaLosesNoBatchAndStoresNothingTwice) {
  constexpr int kBatch = 100;
  const std::string db = database("failover_kill");
  const int port_a = free_port(), port_b = free_port();
  const auto config_a = write_config(replica_config(db, port_a), dir_.path() / "a.yaml");
  const auto config_b = write_config(replica_config(db, port_b), dir_.path() / "b.yaml");
  const std::filesystem::path binary = CLEARCERT_CALIBRATION_BINARY;
  auto a = std::make_unique<ServerProcess>(binary, config_a, dir_.path() / "a.port");
  auto b = std::make_unique<ServerProcess>(binary, config_b, dir_.path() / "b.port");
  ASSERT_EQ(a->port(), port_a);
  ASSERT_EQ(b->port(), port_b);

  Client client = connect_list(list_of(port_a, port_b), kVehicleToken);
  std::atomic<int> acknowledged{0};
  std::atomic<bool> stop{false};
  std::vector<std::string> failures;
  std::thread ingest([&] {
    for (int n = 0; !stop; ++n) {
      const auto records = make_records("failoverfp", "nominal", 1, kBatch,
                                        static_cast<std::uint64_t>(n), batch_session(n));
      try {
        const SubmitResult r = client.submit_residuals(records);
        if (r.stored + r.duplicates != kBatch) failures.push_back("batch " + std::to_string(n));
      } catch (const std::exception& e) {
        failures.push_back("batch " + std::to_string(n) + ": " + e.what());
      }
      ++acknowledged;
    }
  });
  await(acknowledged, 10);
  a->stop(SIGKILL);  // mid-batch, most likely: the client submits without pause
  await(acknowledged, acknowledged + 20);
  // Restarted with /metrics, to see when the client's calls reach it again.
  ServerConfig restarted = replica_config(db, port_a);
  const int metrics_a = free_port();
  restarted.metrics_listen = "127.0.0.1:" + std::to_string(metrics_a);
  a = std::make_unique<ServerProcess>(binary, write_config(restarted, dir_.path() / "a2.yaml"),
                                      dir_.path() / "a2.port");
  EXPECT_EQ(a->port(), port_a);
  // B is killed only once the client's round robin has found A again (its reconnect backoff:
  // 1 s, then 1.6 s, ... ±20 %), i.e. once A has served one of its batches.
  ASSERT_TRUE(served_a_batch(metrics_a, 60s)) << "the client never came back to the restarted A";
  b->stop(SIGKILL);
  await(acknowledged, acknowledged + 20);
  stop = true;
  ingest.join();
  const int batches = acknowledged;
  EXPECT_TRUE(failures.empty()) << failures.size() << " calls failed, first: " << failures[0];

  // One read of everything: windows per session, each batch's session exactly kBatch.
  const WindowSet stored =
      open_postgres_store(db)->list_windows("failoverfp", "nominal", AllSessions{});
  std::map<std::string, std::size_t> per_session;
  for (const StoredWindow& w : stored.windows) ++per_session[stored.sessions[w.unit]];
  EXPECT_EQ(per_session.size(), static_cast<std::size_t>(batches));
  for (int n = 0; n < batches; ++n) {
    EXPECT_EQ(per_session[batch_session(n) + "0000"], static_cast<std::size_t>(kBatch))
        << "batch " << n;
  }
  EXPECT_EQ(stored.windows.size(), static_cast<std::size_t>(batches) * kBatch);
}

// A replica whose database is down (here: a PostgreSQL port nobody serves) starts NOT_SERVING
// and answers every call UNAVAILABLE; a client given it and a healthy replica never notices:
// each call that lands on the sick one is retried on the other.
TEST_F(Failover, AReplicaWithoutItsDatabaseIsSkippedByTheRetries) {
  const std::string db = database("failover_sick");
  std::string nowhere = "postgresql://postgres@127.0.0.1:";
  nowhere.append(std::to_string(free_port())).append("/clearcert");
  CalibrationServer sick(replica_config(nowhere, 0)), healthy(replica_config(db, 0));
  EXPECT_THROW(connect_insecure(sick.port(), kVehicleToken).list_versions("sickfp"), RpcError);

  Client client = connect_list(list_of(sick.port(), healthy.port()), kVehicleToken);
  constexpr int kBatches = 20, kWindows = 10;
  for (int n = 0; n < kBatches; ++n) {
    std::string prefix = "sick";
    prefix.append(std::to_string(n)).append("s");
    EXPECT_EQ(
        client.submit_residuals(make_records("sickfp", "nominal", 1, kWindows, 1, prefix)).stored,
        static_cast<std::uint64_t>(kWindows))
        << "batch " << n;
    EXPECT_TRUE(client.list_versions("sickfp").versions.empty());
  }
  EXPECT_EQ(
      open_postgres_store(db)->list_windows("sickfp", "nominal", AllSessions{}).windows.size(),
      static_cast<std::size_t>(kBatches * kWindows));
}

// Two in-process replicas on one database, four clients (two through each) submitting their
// own sessions and freezing one shared fingerprint in turn: each acknowledged row is stored
// once, and the versions handed out are distinct and exactly 1..N.
TEST_F(Failover, TwoReplicasIngestAndFreezeConcurrently) {
  constexpr int kThreads = 4, kRounds = 6, kWindows = 50;
  const std::string db = database("failover_concurrent");
  CalibrationServer a(replica_config(db, 0)), b(replica_config(db, 0));
  std::mutex mutex;
  std::vector<std::uint64_t> versions;
  std::vector<std::string> failures;
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      const int port = t % 2 == 0 ? a.port() : b.port();
      Client vehicle = connect_insecure(port, kVehicleToken);
      Client op = connect_insecure(port, kOperatorToken);
      for (int round = 0; round < kRounds; ++round) {
        std::string prefix = "t";
        prefix.append(std::to_string(t)).append("r").append(std::to_string(round)).append("s");
        try {
          const SubmitResult r = vehicle.submit_residuals(
              make_records("concurrentfp", "nominal", 2, kWindows,
                           static_cast<std::uint64_t>(t * 100 + round), prefix));
          const VersionInfo v =
              op.freeze_version({"concurrentfp", "nominal", {0.1}, AllSessions{}, ""});
          std::lock_guard lock(mutex);
          if (r.stored != 2 * kWindows)
            failures.push_back(prefix + ": stored " + std::to_string(r.stored));
          versions.push_back(v.version);
        } catch (const std::exception& e) {
          std::lock_guard lock(mutex);
          failures.push_back(prefix + ": " + e.what());
        }
      }
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_TRUE(failures.empty()) << failures.size() << " failed, first: " << failures[0];

  std::sort(versions.begin(), versions.end());
  ASSERT_EQ(versions.size(), static_cast<std::size_t>(kThreads * kRounds));
  for (std::size_t i = 0; i < versions.size(); ++i) EXPECT_EQ(versions[i], i + 1);
  const VersionList listed =
      connect_insecure(a.port(), kOperatorToken).list_versions("concurrentfp");
  ASSERT_EQ(listed.versions.size(), versions.size());
  for (std::size_t i = 0; i < listed.versions.size(); ++i) {
    EXPECT_EQ(listed.versions[i].version, i + 1);
  }
  const auto store = open_postgres_store(db);
  EXPECT_EQ(store->list_windows("concurrentfp", "nominal", AllSessions{}).windows.size(),
            static_cast<std::size_t>(kThreads * kRounds * 2 * kWindows));
}

#ifdef CLEARCERT_CLI_BINARY
// `clearcert calib --address a,b`: calls reach the replicas; a bad list is refused naming
// --address; `calib watch` follows its alias from A, when A shuts down, to B.
TEST_F(Failover, CliTakesAListAndItsWatchMovesToTheOtherReplica) {
  const std::string db = database("failover_cli");
  const int port_b = free_port();
  auto a = std::make_unique<CalibrationServer>(replica_config(db, 0));
  auto b = std::make_unique<CalibrationServer>(replica_config(db, port_b));
  const std::string cli = std::string(CLEARCERT_CLI_BINARY) + " calib --insecure --token " +
                          kOperatorToken + " --address ";
  const std::string both = cli + list_of(a->port(), port_b);

  Client vehicle = connect_insecure(a->port(), kVehicleToken);
  vehicle.submit_residuals(make_records("clifp", "nominal", 30, 4, 7));
  Client op = connect_insecure(a->port(), kOperatorToken);
  op.freeze_version({"clifp", "nominal", {0.1}, AllSessions{}, ""});
  op.freeze_version({"clifp", "nominal", {0.1}, AllSessions{}, ""});
  op.set_alias("clifp", "production", 1);

  const auto [code, out] = run_shell(both + " versions --fingerprint clifp");
  EXPECT_EQ(code, 0) << out;
  EXPECT_NE(out.find("version 2 "), std::string::npos) << out;
  EXPECT_NE(out.find("alias production -> version 1"), std::string::npos) << out;

  const auto [bad_code, bad_out] = run_shell(cli + "127.0.0.1:1, versions --fingerprint clifp");
  EXPECT_NE(bad_code, 0);
  EXPECT_NE(bad_out.find("--address"), std::string::npos) << bad_out;

  // B is down when the watch starts, so its stream is on A; B comes back, A shuts down (the
  // stream ends OK), the watch reconnects to B and sees the alias move to 2, set through B.
  b.reset();
  std::atomic<bool> first_seen{false};
  std::pair<int, std::string> watched;
  std::thread watcher([&] {
    FILE* pipe = popen(
        ("timeout 20 " + both + " watch --fingerprint clifp --alias production --count 2 2>&1")
            .c_str(),
        "r");
    char buffer[4096];
    std::string text;
    while (pipe && std::fgets(buffer, sizeof buffer, pipe)) {
      text += buffer;
      if (text.find("version 1 ") != std::string::npos) first_seen = true;
    }
    const int status = pipe ? pclose(pipe) : -1;
    watched = {WIFEXITED(status) ? WEXITSTATUS(status) : -1, text};
    first_seen = true;
  });
  for (int i = 0; i < 10'000 && !first_seen; ++i) std::this_thread::sleep_for(1ms);
  b = std::make_unique<CalibrationServer>(replica_config(db, port_b));
  a->shutdown();
  a.reset();
  connect_insecure(port_b, kOperatorToken).set_alias("clifp", "production", 2);
  watcher.join();
  EXPECT_EQ(watched.first, 0) << watched.second;
  EXPECT_NE(watched.second.find("version 1 "), std::string::npos) << watched.second;
  EXPECT_NE(watched.second.find("reconnecting"), std::string::npos) << watched.second;
  EXPECT_NE(watched.second.find("version 2 "), std::string::npos) << watched.second;
}
#endif

}  // namespace
}  // namespace clearcert::calibration::testing
