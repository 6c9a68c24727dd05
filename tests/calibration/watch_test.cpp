// WatchCalibration's streams (services/calibration/src/watch_hub.hpp): many open streams hold
// no server thread and all follow one alias move; refused streams end with the reason; a clean
// shutdown ends open streams OK.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <fstream>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "server_process.hpp"
#include "support.hpp"

namespace clearcert::calibration::testing {
namespace {

constexpr const char* kFp = "0123456789abcdef";
constexpr const char* kStat = "nominal";

// The versions every stream delivered, and how the streams ended.
class Deliveries {
 public:
  explicit Deliveries(std::size_t streams) : last_(streams, 0), ended_(streams, -1) {}

  void saw(std::size_t stream, std::uint64_t version) {
    std::lock_guard lock(mutex_);
    last_[stream] = version;
    changed_.notify_all();
  }
  void end(std::size_t stream, StatusCode code, const std::string& message) {
    std::lock_guard lock(mutex_);
    ended_[stream] = static_cast<int>(code);
    messages_.push_back(message);
    changed_.notify_all();
  }
  // Waits (up to 10 s) until every stream's last version is `version`.
  bool all_at(std::uint64_t version) {
    std::unique_lock lock(mutex_);
    return changed_.wait_for(lock, std::chrono::seconds(10), [&] {
      return std::all_of(last_.begin(), last_.end(), [&](std::uint64_t v) { return v == version; });
    });
  }
  // Waits (up to 10 s) until every stream has ended with `code`.
  bool all_ended(StatusCode code) {
    std::unique_lock lock(mutex_);
    return changed_.wait_for(lock, std::chrono::seconds(10), [&] {
      return std::all_of(ended_.begin(), ended_.end(),
                         [&](int c) { return c == static_cast<int>(code); });
    });
  }
  std::string first_message() {
    std::lock_guard lock(mutex_);
    return messages_.empty() ? "" : messages_.front();
  }

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<std::uint64_t> last_;
  std::vector<int> ended_;
  std::vector<std::string> messages_;
};

std::vector<std::unique_ptr<Watch>> open_watches(Client& client, const std::string& alias,
                                                 Deliveries& d, std::size_t count) {
  std::vector<std::unique_ptr<Watch>> out;
  for (std::size_t i = 0; i < count; ++i) {
    out.push_back(client.watch_calibration(
        kFp, alias, [&d, i](const VersionInfo& v) { d.saw(i, v.version); },
        [&d, i](StatusCode code, const std::string& message) { d.end(i, code, message); }));
  }
  return out;
}

// The "Threads:" line of /proc/<pid>/status.
int threads_of(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("Threads:", 0) == 0) return std::stoi(line.substr(8));
  }
  return -1;
}

// A vehicle holds one stream for as long as it runs: a replica serves one per vehicle, so a
// stream must not cost a server thread (gRPC's synchronous API gives each call one).
TEST(CalibrationWatch, ManyOpenStreamsHoldNoServerThreadAndAllFollowAMove) {
  TempDir dir;
  const auto config = write_config(test_config(dir.path()), dir.path() / "calibration.yaml");
  ServerProcess server(CLEARCERT_CALIBRATION_BINARY, config, dir.path() / "port");
  constexpr std::size_t kStreams = 400;
  Deliveries d(kStreams);
  {
    Client op = connect_insecure(server.port(), kOperatorToken);
    op.submit_residuals(make_records(kFp, kStat, 20, 1, 7));
    op.freeze_version({kFp, kStat, {0.1}, AllSessions{}, ""});
    op.freeze_version({kFp, kStat, {0.1}, AllSessions{}, ""});
    op.set_alias(kFp, "production", 1);
    const int idle_threads = threads_of(server.pid());
    ASSERT_GT(idle_threads, 0);

    Client vehicle = connect_insecure(server.port(), kVehicleToken);
    auto streams = open_watches(vehicle, "production", d, kStreams);
    ASSERT_TRUE(d.all_at(1)) << "not every stream delivered the alias's version";
    const int open_threads = threads_of(server.pid());
    EXPECT_LT(open_threads, idle_threads + 16)
        << kStreams << " open streams took " << open_threads - idle_threads << " server threads";

    op.set_alias(kFp, "production", 2);
    EXPECT_TRUE(d.all_at(2)) << "not every stream followed the move";
    op.set_alias(kFp, "production", 1);
    EXPECT_TRUE(d.all_at(1));
  }  // the streams are cancelled; the clients go first, or the shutdown waits for them
  EXPECT_TRUE(d.all_ended(StatusCode::kCancelled));
  const int status = server.stop(SIGTERM);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
}

TEST(CalibrationWatch, RefusedStreamsEndWithTheReason) {
  TestServer t;
  {
    Deliveries d(1);
    auto w = open_watches(t.vehicle, "not an alias!", d, 1);
    ASSERT_TRUE(d.all_ended(StatusCode::kInvalidArgument));
    EXPECT_NE(d.first_message().find("alias"), std::string::npos) << d.first_message();
  }
  {
    Client stranger = connect_insecure(t.server->port(), "not-a-token");
    Deliveries d(1);
    auto w = open_watches(stranger, "production", d, 1);
    ASSERT_TRUE(d.all_ended(StatusCode::kUnauthenticated));
    EXPECT_EQ(d.first_message(), "unknown token");
  }
}

// Streams of an alias not set yet, and of "latest", stay open until the server shuts down,
// which ends them OK (a client then reconnects, perhaps to another replica).
TEST(CalibrationWatch, AShutdownEndsOpenStreamsOk) {
  TestServer t;
  t.vehicle.submit_residuals(make_records(kFp, kStat, 20, 1, 8));
  t.op.freeze_version({kFp, kStat, {0.1}, AllSessions{}, ""});
  Deliveries latest(3), unset(2);
  auto a = open_watches(t.vehicle, "latest", latest, 3);
  auto b = open_watches(t.vehicle, "production", unset, 2);
  ASSERT_TRUE(latest.all_at(1));
  t.server->shutdown();
  EXPECT_TRUE(latest.all_ended(StatusCode::kOk));
  EXPECT_TRUE(unset.all_ended(StatusCode::kOk));
  EXPECT_TRUE(unset.all_at(0)) << "a stream of an unset alias delivered a version";
}

}  // namespace
}  // namespace clearcert::calibration::testing
