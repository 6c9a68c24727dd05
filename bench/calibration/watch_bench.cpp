// WatchCalibration at fleet scale (docs/benchmarks.md, "Watchers"): every vehicle's evaluator
// holds a stream on its alias, so a replica serves one stream per vehicle it watches for.
// With --watchers N streams open on replica B, all of one fingerprint's `production`:
//   1. idle: the process's CPU per second with the N streams open and nothing changing, against
//      the same replicas with none open, side by side in one run;
//   2. fan-out: --moves alias moves through replica A (alternating between two versions), each
//      timed from the SetAlias call until the last of the N streams has delivered the new
//      version: p50 / p99 / max, and the CPU the process took per move.
// On SQLite (the default) A and B are one server: replicas of one file do not notify each other.
// --postgres: two replicas on a real PostgreSQL server this program starts (LISTEN/NOTIFY).
//   build/release/bench/calibration/watch_bench [--watchers 1000] [--moves 20] [--postgres]
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "bench_support.hpp"
#include "clearcert/calibration/client.hpp"
#include "clearcert/calibration/server.hpp"
#include "postgres_server.hpp"

namespace cal = clearcert::calibration;
using cal::bench::Clock;
using cal::bench::cpu_seconds;
using cal::bench::seconds_since;

namespace {

constexpr const char* kFp = "a7f3dab546d09f99";

// Messages the streams have delivered, in all.
class Delivered {
 public:
  void saw() {
    {
      std::lock_guard lock(mutex_);
      ++messages_;
    }
    changed_.notify_all();
  }
  // Waits until `count` messages have arrived in all, or 30 s; false on the timeout.
  bool wait_messages(std::size_t count) {
    std::unique_lock lock(mutex_);
    return changed_.wait_for(lock, std::chrono::seconds(30), [&] { return messages_ >= count; });
  }
  std::size_t messages() {
    std::lock_guard lock(mutex_);
    return messages_;
  }

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  std::size_t messages_ = 0;
};

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"WatchCalibration with many open streams: idle cost and alias fan-out"};
  std::size_t watchers = 1000;
  std::size_t moves = 20;
  double idle_seconds = 5;
  bool postgres = false;
  app.add_option("--watchers", watchers, "open WatchCalibration streams on replica B")
      ->capture_default_str();
  app.add_option("--moves", moves, "alias moves through replica A")->capture_default_str();
  app.add_option("--idle-seconds", idle_seconds, "length of each idle measurement")
      ->capture_default_str();
  app.add_flag("--postgres", postgres, "on a PostgreSQL server this program starts");
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);

  std::optional<cal::testing::PostgresServer> server;
  std::filesystem::path dir;
  std::string database;
  if (postgres) {
    if (const auto why = cal::testing::PostgresServer::unavailable()) {
      std::fprintf(stderr, "watch_bench: no PostgreSQL server can run here: %s\n", why->c_str());
      return 1;
    }
    server.emplace();
    database = server->create_database("watch");
  } else {
    dir = std::filesystem::temp_directory_path() /
          ("clearcert-watch-bench-" + std::to_string(getpid()));
    std::filesystem::create_directories(dir);
    database = (dir / "calibration.db").string();
  }
  {
    cal::CalibrationServer b(cal::bench::server_config(database));
    std::optional<cal::CalibrationServer> a;
    if (postgres) a.emplace(cal::bench::server_config(database));
    cal::Client op = cal::bench::client_of(a ? a->port() : b.port());
    op.submit_residuals(cal::bench::make_records(0, 100, 10, kFp));
    for (int i = 0; i < 2; ++i) op.freeze_version({kFp, "cvar0.30", {0.1}, cal::AllSessions{}, ""});
    op.set_alias(kFp, "production", 1);

    auto idle_cpu = [&] {
      const double c0 = cpu_seconds();
      const auto t0 = Clock::now();
      std::this_thread::sleep_for(std::chrono::duration<double>(idle_seconds));
      return (cpu_seconds() - c0) / seconds_since(t0);
    };
    const double idle_none = idle_cpu();

    Delivered delivered;
    std::vector<cal::Client> clients;  // 100 streams per channel, as if 100 vehicles each
    for (std::size_t i = 0; i < (watchers + 99) / 100; ++i)
      clients.push_back(cal::bench::client_of(b.port()));
    std::vector<std::unique_ptr<cal::Watch>> streams;
    streams.reserve(watchers);
    for (std::size_t i = 0; i < watchers; ++i) {
      streams.push_back(clients[i / 100].watch_calibration(
          kFp, "production", [&](const cal::VersionInfo&) { delivered.saw(); }));
    }
    if (!delivered.wait_messages(watchers)) {
      std::fprintf(stderr, "watch_bench: only %zu of %zu streams opened in 30 s\n",
                   delivered.messages(), watchers);
      return 1;
    }
    std::this_thread::sleep_for(std::chrono::seconds(1));
    const double idle_open = idle_cpu();
    std::printf(
        "idle, %zu streams open on replica B: %.3f CPU seconds per second in this process (none "
        "open: %.3f), %.1f us per stream per second\n",
        watchers, idle_open, idle_none,
        (idle_open - idle_none) / static_cast<double>(watchers) * 1e6);

    std::vector<double> fan_out_ms;
    const double c0 = cpu_seconds();
    for (std::size_t m = 0; m < moves; ++m) {
      const std::size_t before = delivered.messages();
      const auto t = Clock::now();
      op.set_alias(kFp, "production", m % 2 == 0 ? 2 : 1);
      if (!delivered.wait_messages(before + watchers)) {
        std::fprintf(stderr, "watch_bench: move %zu reached %zu of %zu streams in 30 s\n", m,
                     delivered.messages() - before, watchers);
        return 1;
      }
      fan_out_ms.push_back(seconds_since(t) * 1e3);
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    const double cpu_per_move =
        (cpu_seconds() - c0 - idle_open * 0.2 * static_cast<double>(moves)) /
        static_cast<double>(moves);
    std::printf(
        "alias moved through replica A, until all %zu streams on B delivered it (%zu moves, %s): "
        "p50 %.1f ms | p99 %.1f ms | max %.1f ms; %.3f CPU seconds per move beyond idle\n",
        watchers, moves, postgres ? "PostgreSQL" : "SQLite", percentile(fan_out_ms, 0.5),
        percentile(fan_out_ms, 0.99), percentile(fan_out_ms, 1.0), cpu_per_move);
    streams.clear();
  }
  if (!dir.empty()) std::filesystem::remove_all(dir);
  return 0;
}
