// Two ways a replica could land on the wrong port: a port number gRPC would read modulo 65536,
// and a second server on a port another process already serves (gRPC's default SO_REUSEPORT
// would let both start and split the connections between them).
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

#include "clearcert/error.hpp"
#include "support.hpp"

namespace clearcert::calibration::testing {
namespace {

std::string listen_error(const std::string& listen) {
  TempDir dir;
  std::ofstream(dir.path() / "c.yaml")
      << "listen: \"" << listen << "\"\ndatabase: x.db\ninsecure: true\n";
  try {
    load_config(dir.path() / "c.yaml");
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "listen") << listen;
    return e.reason();
  }
  return "";
}

TEST(CalibrationListen, AnOutOfRangeOrMalformedPortIsAConfigurationError) {
  EXPECT_EQ(listen_error("127.0.0.1:99999"), "port 99999 is out of range [0, 65535]");
  EXPECT_EQ(listen_error("127.0.0.1:65536"), "port 65536 is out of range [0, 65535]");
  EXPECT_NE(listen_error("127.0.0.1:5o051"), "");
  EXPECT_NE(listen_error("127.0.0.1:"), "");
  EXPECT_NE(listen_error("127.0.0.1"), "");
  EXPECT_NE(listen_error("127.0.0.1:-1"), "");
  EXPECT_NE(listen_error("127.0.0.1:1234567"), "");
  // An IPv6 address without brackets: "::1" was served as [::1]:443.
  EXPECT_EQ(listen_error("::1"), "\":\" is not a host: write IPv6 as [ADDRESS]:PORT, got \"::1\"");
  EXPECT_NE(listen_error("::1:50051"), "");
  EXPECT_NE(listen_error("[::1:50051"), "");
  EXPECT_NE(listen_error("[]:50051"), "");
  EXPECT_EQ(listen_error("[::1]"),
            "must be HOST:PORT, [IPv6]:PORT or unix:PATH, got \"[::1]\"");  // was "[:" a host
  for (const char* good : {"127.0.0.1:0", "0.0.0.0:65535", "[::1]:50051", "localhost:50051",
                           "unix:/run/clearcert/calibration.sock"}) {
    EXPECT_EQ(listen_error(good), "") << good;
  }
}

TEST(CalibrationListen, ASecondServerOnAPortAlreadyServedRefusesToStart) {
  TestServer first;
  TempDir dir;
  ServerConfig second = test_config(dir.path());
  second.listen = "127.0.0.1:" + std::to_string(first.server->port());
  try {
    CalibrationServer server(second);
    ADD_FAILURE() << "a second server started on port " << server.port();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("in use"), std::string::npos) << e.what();
  }
  // The first one still serves, alone.
  first.vehicle.submit_residuals(make_records("f", "nominal", 1, 3, 1));
  EXPECT_EQ(first.rows(), 3);

  // The real binary: exit code 1 and the reason on stderr.
  const std::filesystem::path yaml = write_config(second, dir.path() / "second.yaml");
  const std::filesystem::path log = dir.path() / "second.log";
  const std::string command = "timeout 20 " + std::string(CLEARCERT_CALIBRATION_BINARY) +
                              " --config " + yaml.string() + " > " + log.string() + " 2>&1";
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
  EXPECT_NE(read_file(log).find("cannot listen on " + second.listen), std::string::npos)
      << read_file(log);
}

TEST(CalibrationListen, TheBinarysUsageErrorsExitTwo) {
  // CLI11's own codes were 105-109, and a configuration error exits 2 (docs/error-model.md).
  const auto [code, out] = run_shell(std::string(CLEARCERT_CALIBRATION_BINARY) + " --config");
  EXPECT_EQ(code, 2) << out;
  EXPECT_EQ(out.rfind("clearcert-calibration: invalid argument: ", 0), 0u) << out;
  EXPECT_EQ(run_shell(std::string(CLEARCERT_CALIBRATION_BINARY) + " --help").first, 0);
}

}  // namespace
}  // namespace clearcert::calibration::testing
