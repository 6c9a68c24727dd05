// The evaluator's calibration watcher given two replicas (issue 10): its stream is on A; A stops,
// B comes up on the address the list names, the alias moves through B, and the watcher's
// restarted stream, sent by round_robin to B, delivers the new version to the state. Real
// in-process calibration servers on one SQLite file (used by one at a time), real gRPC.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "clearcert/evaluator/watcher.hpp"
#include "harness.hpp"

namespace clearcert::evaluator::testing {
namespace {

using namespace std::chrono_literals;

int free_port() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t length = sizeof address;
  EXPECT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
  EXPECT_EQ(getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length), 0);
  close(fd);
  return ntohs(address.sin_port);
}

// Waits up to 10 s for the state to show `version` of `fingerprint`.
std::uint64_t await_version(const CalibrationState& state, const std::string& fingerprint,
                            std::uint64_t version) {
  std::uint64_t seen = 0;
  for (int i = 0; i < 1000 && seen != version; ++i) {
    seen = state.view(fingerprint, Clock::now()).version;
    if (seen != version) std::this_thread::sleep_for(10ms);
  }
  return seen;
}

TEST(EvaluatorWatcher, FollowsItsAliasToTheOtherReplicaWhenItsOwnStops) {
  const std::string fp = "00000000000000ab";
  TempDir dir;
  const auto database = dir.path / "calibration.db";
  const int port_b = free_port();
  auto a = std::make_unique<CalibrationService>(database);
  {
    std::vector<calibration::ResidualRecord> records;
    for (int s = 0; s < 30; ++s) {
      calibration::ResidualRecord r;
      r.fingerprint = fp;
      r.statistic = "nominal";
      r.vehicle = "veh";
      r.session = "s" + std::to_string(s);
      r.plan_time_margin = 2.0;
      r.realized_certified_margin = 2.0 - 0.01 * s;
      r.realized_distance = r.realized_certified_margin;
      records.push_back(r);
    }
    calibration::Client op = a->operator_client();
    op.submit_residuals(records);
    op.freeze_version({fp, "nominal", {0.1}, calibration::AllSessions{}, ""});
    op.freeze_version({fp, "nominal", {0.1}, calibration::AllSessions{}, ""});
    op.set_alias(fp, "production", 1);
  }

  calibration::ConnectOptions o;
  o.address = "127.0.0.1:" + std::to_string(a->port());
  o.address.append(",127.0.0.1:").append(std::to_string(port_b));
  o.insecure = true;
  o.token = kVehicleToken;
  calibration::Client client = calibration::Client::connect(o);
  CalibrationState state({{fp, "nominal"}}, 60s, 0.1);
  std::unique_ptr<CalibrationService> b;
  CalibrationWatcher watcher(client, state, {{fp, "nominal"}}, "production", 0.1, 100ms);
  EXPECT_EQ(await_version(state, fp, 1), 1u);

  a->stop();  // ends the stream; A's address now refuses connections
  a.reset();
  b = std::make_unique<CalibrationService>(database, port_b);
  b->operator_client().set_alias(fp, "production", 2);
  EXPECT_EQ(await_version(state, fp, 2), 2u);
  EXPECT_EQ(state.view(fp, Clock::now()).status, CalibrationStatus::kOk);
}

}  // namespace
}  // namespace clearcert::evaluator::testing
