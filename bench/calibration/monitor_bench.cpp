// The coverage monitor's cost (docs/benchmarks.md, "Coverage monitor"): the martingale update
// alone, a pass that takes 10⁴ sessions on SQLite (and PostgreSQL with --postgres), and the
// ingest rate of a real server with the monitor on and off, side by side in one run.
//   build/release/bench/calibration/monitor_bench [--sessions 10000] [--postgres]
#include <libpq-fe.h>
#include <spdlog/spdlog.h>
#include <time.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <random>
#include <thread>

#include "bench_support.hpp"
#include "clearcert/calibration/postgres_store.hpp"
#include "clearcert/calibration/server.hpp"
#include "clearcert/calibration/sqlite_store.hpp"
#include "clearcert/exchangeability.hpp"
#include "freeze.hpp"
#include "monitor.hpp"
#include "postgres_server.hpp"

namespace cal = clearcert::calibration;
using cal::bench::Clock;
using cal::bench::seconds_since;

namespace {

constexpr const char* kFp = "bench0123456789ab";
constexpr const char* kStat = "nominal";
constexpr std::int64_t kFrozenAtMs = 1'700'000'000'000;

// Sessions [first, first + count) of `windows` windows; after the freeze when `after`.
std::vector<cal::ResidualRecord> sessions(std::size_t first, std::size_t count, std::size_t windows,
                                          bool after, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<cal::ResidualRecord> out;
  out.reserve(count * windows);
  for (std::size_t s = first; s < first + count; ++s) {
    char name[32];
    std::snprintf(name, sizeof name, "%s%07zu", after ? "new" : "cal", s);
    for (std::size_t w = 0; w < windows; ++w) {
      cal::ResidualRecord r;
      r.fingerprint = kFp;
      r.statistic = kStat;
      r.vehicle = "veh";
      r.session = name;
      r.window = static_cast<std::uint32_t>(w);
      r.plan_time_margin = 3;
      const double residual = std::bernoulli_distribution(0.8)(rng)
                                  ? 0.0
                                  : std::exponential_distribution<double>(4.0)(rng);
      r.realized_certified_margin = 3 - residual;
      r.realized_distance = r.realized_certified_margin + 0.1;
      r.plan_time = (after ? kFrozenAtMs / 1000.0 : 0.0) + 100.0 * static_cast<double>(s) +
                    static_cast<double>(w);
      r.site = "site";
      r.city = "city";
      out.push_back(std::move(r));
    }
  }
  return out;
}

// CPU time of the calling thread: a pass runs in it (the stores answer in the caller's
// thread), and unlike the wall clock it does not count what other processes take.
double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec) * 1e-9;
}

void append(cal::ResidualStore& store, const std::vector<cal::ResidualRecord>& rows) {
  for (std::size_t i = 0; i < rows.size(); i += 10'000) {
    store.append_residuals(
        std::span(rows).subspan(i, std::min<std::size_t>(10'000, rows.size() - i)));
  }
}

void freeze_production(cal::ResidualStore& store, std::size_t calibration) {
  append(store, sessions(0, calibration, 20, false, 1));
  const std::vector<double> etas = {0.1};
  cal::freeze_version(store, {kFp, kStat, etas, cal::AllSessions{}, "bench"}, kFrozenAtMs,
                      "selection");
  store.set_alias(kFp, "production", 1);
}

void core_update(std::size_t calibration, std::size_t n) {
  std::mt19937_64 rng(2);
  std::exponential_distribution<double> e(4.0);
  std::vector<double> cal_scores(calibration), scores(n);
  for (double& s : cal_scores) s = e(rng);
  for (double& s : scores) s = e(rng);
  clearcert::ConformalTestMartingale m(cal_scores, 0.01);
  const double cpu = thread_cpu_seconds();
  for (double s : scores) m.update(s, 0.5);
  std::printf("martingale update, %zu calibration units, %zu new: %.3f us CPU/unit\n", calibration,
              n, (thread_cpu_seconds() - cpu) * 1e6 / static_cast<double>(n));
}

// `settle` runs before the steady state: what the database does on its own by then.
void pass_cost(const char* name, cal::ResidualStore& store, std::size_t calibration, std::size_t n,
               const std::function<void()>& settle = {}) {
  freeze_production(store, calibration);
  append(store, sessions(0, n, 20, true, 3));
  std::int64_t now = kFrozenAtMs + 1'000'000;
  cal::MonitorConfig config;
  config.aliases = {"production"};
  config.quiet_seconds = 1;
  cal::CoverageMonitor monitor(store, config, [&] { return now; });
  auto t = Clock::now();
  monitor.run_pass();
  const double seen = seconds_since(t);
  now += 2'000;
  t = Clock::now();
  const double cpu = thread_cpu_seconds();
  const std::size_t taken = monitor.run_pass();
  const double took_cpu = thread_cpu_seconds() - cpu;
  const double took = seconds_since(t);
  t = Clock::now();
  monitor.run_pass();
  const double idle = seconds_since(t);
  std::printf(
      "%s pass over %zu sessions x 20 windows: first (sees them) %.3f s; taking %zu: "
      "%.3f s wall, %.1f us CPU/session (this thread; the database server's not "
      "counted); a pass with nothing to take %.3f s\n",
      name, n, seen, taken, took, took_cpu * 1e6 / static_cast<double>(taken), idle);

  // The steady state of a fleet: the sessions above taken long ago, a few new ones a pass.
  if (settle) settle();
  now += 120'000;
  monitor.run_pass();
  constexpr std::size_t kNew = 100;
  append(store, sessions(n, kNew, 20, true, 4));
  t = Clock::now();
  double steady_cpu = thread_cpu_seconds();
  monitor.run_pass();
  const double sees_new = seconds_since(t);
  now += 2'000;
  t = Clock::now();
  const std::size_t taken_new = monitor.run_pass();
  const double takes_new = seconds_since(t);
  steady_cpu = thread_cpu_seconds() - steady_cpu;
  std::printf(
      "%s steady state, %zu sessions taken 2 min before: a pass seeing %zu new sessions %.4f s, "
      "the pass taking them (%zu) %.4f s; %.1f us CPU per new session in both (this thread)\n",
      name, n, kNew, sees_new, taken_new, takes_new, steady_cpu * 1e6 / static_cast<double>(kNew));
}

// Rows/s of 4 clients x 1 000-row batches of new sessions into a fresh SQLite server.
double ingest_rate(bool monitor_on, std::size_t calibration, double seconds) {
  cal::bench::Clock::time_point start;
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() /
      ("clearcert-monitor-bench-" + std::to_string(::getpid()) + (monitor_on ? "-on" : "-off"));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  {
    auto store = cal::open_sqlite_store(dir / "c.db");
    freeze_production(*store, calibration);
  }
  cal::ServerConfig config = cal::bench::server_config((dir / "c.db").string());
  if (monitor_on) {
    config.monitor.aliases = {"production"};
    config.monitor.quiet_seconds = 0.2;
    config.monitor.interval_seconds = 0.5;
  }
  double rate = 0;
  {
    cal::CalibrationServer server(config);
    std::atomic<std::size_t> rows{0};
    std::atomic<bool> stop{false};
    std::vector<std::thread> clients;
    start = Clock::now();
    for (int c = 0; c < 4; ++c) {
      clients.emplace_back([&, c] {
        cal::Client client = cal::bench::client_of(server.port());
        for (std::size_t b = 0; !stop.load(); ++b) {
          // 50 sessions of 20 windows per batch, each session in one batch.
          const auto batch = sessions((b * 4 + static_cast<std::size_t>(c)) * 50, 50, 20, true,
                                      b * 4 + static_cast<std::size_t>(c));
          rows += client.submit_residuals(batch).stored;
        }
      });
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    stop = true;
    for (std::thread& t : clients) t.join();
    rate = static_cast<double>(rows.load()) / seconds_since(start);
  }
  std::filesystem::remove_all(dir);
  return rate;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"coverage monitor benchmark"};
  std::size_t n = 10'000, calibration = 1'000;
  double seconds = 4;
  bool postgres = false;
  app.add_option("--sessions", n, "new sessions a pass takes")->capture_default_str();
  app.add_option("--calibration", calibration, "calibration sessions")->capture_default_str();
  app.add_option("--seconds", seconds, "each ingest run")->capture_default_str();
  app.add_flag("--postgres", postgres, "also the pass on a real PostgreSQL server");
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);

  core_update(calibration, n);
  {
    const std::filesystem::path db = std::filesystem::temp_directory_path() /
                                     ("clearcert-monitor-pass-" + std::to_string(::getpid()));
    std::filesystem::remove_all(db);
    std::filesystem::create_directories(db);
    auto store = cal::open_sqlite_store(db / "c.db");
    pass_cost("SQLite", *store, calibration, n);
    store.reset();
    std::filesystem::remove_all(db);
  }
  if (postgres) {
    if (const auto why = cal::testing::PostgresServer::unavailable()) {
      std::printf("PostgreSQL skipped: %s\n", why->c_str());
    } else {
      cal::testing::PostgresServer server;
      const std::string uri = server.create_database("monitor_bench");
      auto store = cal::open_postgres_store(uri);
      // Autovacuum analyzes a table within a minute of its first rows (autovacuum_naptime);
      // without statistics the planner reads the fingerprint's every summary by its name key
      // instead of the new ones by id.
      pass_cost("PostgreSQL", *store, calibration, n, [&uri] {
        std::unique_ptr<PGconn, decltype(&PQfinish)> c(PQconnectdb(uri.c_str()), PQfinish);
        PQclear(PQexec(c.get(), "ANALYZE"));
      });
    }
  }
  // Alternating, so drift of the machine falls on both.
  std::vector<double> off, on;
  for (int round = 0; round < 3; ++round) {
    off.push_back(ingest_rate(false, calibration, seconds));
    on.push_back(ingest_rate(true, calibration, seconds));
  }
  auto best = [](const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); };
  std::printf(
      "SQLite ingest, 4 clients x 1 000-row batches of 50 new sessions, %.0f s runs, "
      "monitor passes every 0.5 s: off %.0f, %.0f, %.0f rows/s; on %.0f, %.0f, %.0f "
      "rows/s; best on / best off = %.3f\n",
      seconds, off[0], off[1], off[2], on[0], on[1], on[2], best(on) / best(off));
  return 0;
}
