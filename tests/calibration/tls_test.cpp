// TLS with certificates from deploy/certs/make-dev-certs.sh, generated into a temp dir: the
// right CA connects, a plaintext client or a client trusting another CA does not, and tokens
// are still checked over TLS.
#include <grp.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "clearcert/error.hpp"
#include "support.hpp"

namespace clearcert::calibration::testing {
namespace {

void make_certs(const std::filesystem::path& dir) {
  const std::string command = std::string(CLEARCERT_SOURCE_DIR) +
                              "/deploy/certs/make-dev-certs.sh '" + dir.string() +
                              "' localhost >/dev/null";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
}

Client connect_tls(int port, const std::string& ca_pem, const std::string& token) {
  ConnectOptions o;
  o.address = "127.0.0.1:" + std::to_string(port);
  o.root_certificate_pem = ca_pem;
  o.tls_server_name = "localhost";
  o.token = token;
  o.deadline = std::chrono::milliseconds(3000);
  return Client::connect(o);
}

TEST(CalibrationTls, CertificatesAndTokens) {
  TempDir dir;
  make_certs(dir.path() / "certs");
  make_certs(dir.path() / "other");
  ServerConfig config = test_config(dir.path());
  config.insecure = false;
  config.tls_certificate = dir.path() / "certs/server.crt";
  config.tls_key = dir.path() / "certs/server.key";
  CalibrationServer server(config);
  const std::string ca = read_file(dir.path() / "certs/ca.crt");
  const auto records = make_records("tlsfingerprint01", "nominal", 3, 2, 1);

  EXPECT_EQ(connect_tls(server.port(), ca, kVehicleToken).submit_residuals(records).stored, 6u);
  auto code_of = [&](Client client) {
    try {
      client.submit_residuals(records);
    } catch (const RpcError& e) {
      return e.code();
    }
    return StatusCode::kOk;
  };
  EXPECT_EQ(code_of(connect_tls(server.port(), ca, "")), StatusCode::kUnauthenticated);
  EXPECT_EQ(code_of(connect_tls(server.port(), ca, "guess")), StatusCode::kUnauthenticated);
  EXPECT_EQ(
      code_of(connect_tls(server.port(), read_file(dir.path() / "other/ca.crt"), kVehicleToken)),
      StatusCode::kUnavailable);
  EXPECT_EQ(code_of(connect_insecure(server.port(), kVehicleToken)), StatusCode::kUnavailable);
  EXPECT_EQ(sql_int(config.database, "SELECT count(*) FROM residuals"), 6);
}

TEST(CalibrationTls, ABadCertificateOrKeyNamesTheSettingBeforeAnythingStarts) {
  TempDir dir;
  make_certs(dir.path() / "certs");
  make_certs(dir.path() / "other");
  std::ofstream(dir.path() / "garbage.pem") << "not a certificate\n";
  const auto start_error = [&](const std::string& certificate, const std::string& key) {
    ServerConfig config = test_config(dir.path());
    config.insecure = false;
    config.tls_certificate = dir.path() / certificate;
    config.tls_key = dir.path() / key;
    try {
      CalibrationServer server(config);
    } catch (const InvalidArgument& e) {
      EXPECT_FALSE(std::filesystem::exists(config.database)) << "the store was opened";
      return std::string(e.what());
    }
    return std::string("started");
  };
  // gRPC failed these only at BuildAndStart, reported as a port in use.
  const std::string p = dir.path().string() + "/";
  EXPECT_EQ(start_error("garbage.pem", "certs/server.key"),
            "tls.certificate: no PEM certificate in " + p + "garbage.pem");
  EXPECT_EQ(start_error("certs/server.crt", "garbage.pem"),
            "tls.key: no unencrypted PEM private key in " + p + "garbage.pem");
  EXPECT_EQ(start_error("certs/server.crt", "certs/server.crt"),
            "tls.key: no unencrypted PEM private key in " + p + "certs/server.crt");
  EXPECT_EQ(start_error("certs/server.crt", "other/server.key"),
            "tls.key: " + p + "other/server.key is not the key of " + p + "certs/server.crt");
}

// The units run as the account clearcert, the keys were root's alone (0600): the service
// could not read its key. --key-group gives the server key to a group, 0640; the CA key, which
// no service needs, stays 0600; a group that does not exist is refused before anything is made.
TEST(CalibrationTls, DevCertsKeyGroupLetsThatGroupReadTheServerKey) {
  TempDir dir;
  const group* own = getgrgid(getegid());
  ASSERT_NE(own, nullptr);
  const std::string script = std::string(CLEARCERT_SOURCE_DIR) + "/deploy/certs/make-dev-certs.sh";
  const auto quoted = [](const std::filesystem::path& p) {
    return std::string("'").append(p.string()).append("'");
  };
  const auto run = [&](const std::string& args) {
    const std::string command =
        std::string(script).append(" ").append(args).append(" >/dev/null 2>&1");
    const int status = std::system(command.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  struct stat st {};
  const auto mode_of = [&](const std::filesystem::path& p) {
    EXPECT_EQ(stat(p.c_str(), &st), 0) << p;
    return st.st_mode & 07777;
  };
  ASSERT_EQ(run(std::string("--key-group ")
                    .append(own->gr_name)
                    .append(" ")
                    .append(quoted(dir.path() / "group"))
                    .append(" localhost")),
            0);
  EXPECT_EQ(mode_of(dir.path() / "group/server.key"), 0640u);
  EXPECT_EQ(st.st_gid, own->gr_gid);
  EXPECT_EQ(mode_of(dir.path() / "group/ca.key"), 0600u);
  EXPECT_EQ(mode_of(dir.path() / "group/server.crt"), 0644u);
  ASSERT_EQ(run(quoted(dir.path() / "owner")), 0);  // the behaviour before
  EXPECT_EQ(mode_of(dir.path() / "owner/server.key"), 0600u);
  EXPECT_EQ(
      run(std::string("--key-group no-such-group-clearcert ").append(quoted(dir.path() / "none"))),
      2);
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "none"));
  EXPECT_EQ(run("--key-group"), 2);

  ServerConfig config = test_config(dir.path());  // the group's files serve TLS
  config.insecure = false;
  config.tls_certificate = dir.path() / "group/server.crt";
  config.tls_key = dir.path() / "group/server.key";
  CalibrationServer server(config);
  EXPECT_EQ(connect_tls(server.port(), read_file(dir.path() / "group/ca.crt"), kVehicleToken)
                .submit_residuals(make_records("keygroupfinger01", "nominal", 1, 1, 1))
                .stored,
            1u);
}

TEST(CalibrationTls, ConfigRefusesPlaintextUnlessAskedFor) {
  TempDir dir;
  std::ofstream(dir.path() / "c.yaml") << "listen: 127.0.0.1:0\ndatabase: x.db\n";
  try {
    load_config(dir.path() / "c.yaml");
    ADD_FAILURE() << "accepted a config without TLS";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "tls.certificate");
  }
  std::ofstream(dir.path() / "d.yaml") << "database: x.db\ninsecure: true\n"
                                          "tokens:\n  - {name: a, role: admin, sha256: 00}\n";
  try {
    load_config(dir.path() / "d.yaml");
    ADD_FAILURE() << "accepted an unknown role";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "tokens[0].role");
  }
}

}  // namespace
}  // namespace clearcert::calibration::testing

namespace clearcert::calibration::testing {
namespace {

TEST(CalibrationConfig, TheShippedConfigLoads) {
  const ServerConfig c =
      load_config(std::filesystem::path(CLEARCERT_SOURCE_DIR) / "deploy/calibration.yaml");
  EXPECT_FALSE(c.insecure);
  EXPECT_EQ(c.database, "/var/lib/clearcert/calibration.db");
  ASSERT_EQ(c.tokens.size(), 2u);
  EXPECT_EQ(c.tokens[1].role, Role::kOperator);
  EXPECT_EQ(c.max_batch_records, 10'000u);
  EXPECT_EQ(token_hash("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(c.database_connections, 4);
  EXPECT_EQ(c.ingest_workers, 16);
}

TEST(CalibrationConfig, DatabaseConnectionsIsForPostgresqlAndValidated) {
  TempDir dir;
  auto load = [&](const std::string& database, const std::string& extra) {
    return load_config_text(dir, database, extra);
  };
  const std::string pg = "postgresql://calib@db/fleet";
  EXPECT_EQ(load(pg, "").database_connections, 4);
  EXPECT_EQ(load(pg, "database_connections: 16\n").database_connections, 16);
  for (const auto& [database, bad] : std::vector<std::pair<std::string, std::string>>{
           {pg, "database_connections: 0\n"},
           {pg, "database_connections: -2\n"},
           {pg, "database_connections: 2.5\n"},
           {pg, "database_connections: many\n"},
           {pg, "database_connections: 5000\n"},
           {"c.db", "database_connections: 4\n"}}) {  // SQLite has no pool to size
    try {
      load(database, bad);
      ADD_FAILURE() << bad << " was accepted for " << database;
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find("database_connections"), std::string::npos) << e.what();
    }
  }
}

TEST(CalibrationConfig, IngestWorkersIsValidated) {
  TempDir dir;
  auto load = [&](const std::string& extra) { return load_config_text(dir, "c.db", extra); };
  EXPECT_EQ(load("").ingest_workers, 16);
  EXPECT_EQ(load("ingest_workers: 1\n").ingest_workers, 1);
  EXPECT_EQ(load("ingest_workers: 64\n").ingest_workers, 64);
  for (const std::string bad :
       {"ingest_workers: 0\n", "ingest_workers: -3\n", "ingest_workers: 1.5\n",
        "ingest_workers: all\n", "ingest_workers: 5000\n"}) {
    try {
      load(bad);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find("ingest_workers"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace clearcert::calibration::testing
