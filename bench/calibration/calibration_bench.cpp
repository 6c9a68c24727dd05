// Calibration service benchmarks on this machine (numbers go to docs/benchmarks.md):
//   1. ingest with durable acknowledgements: 4 clients, batches of 1 000, through gRPC into
//      SQLite (WAL, synchronous=FULL) — side by side, in the same run, with raw SQLite inserts of
//      the same rows in 1 000-row transactions; the ratio is the service's overhead;
//   2. GetCalibration latency on loopback, p50 / p99 / max over sequential calls; and the first
//      call after an EvaluateVersion over every window of a large fingerprint and a committed
//      batch (what a pooled read connection drops at its first read after a commit), against
//      the second;
//   3. FreezeVersion over 1 000 000 stored units (one window each);
//   4. FreezeVersion's work (read + compute) from every window (the old path) and from the
//      per-session summaries (the new one), side by side on SQLite and on a real PostgreSQL
//      server started for the run, after a bulk load through append_residuals (its rate is the
//      ingest cost, summaries included); then the FreezeVersion RPC end to end. The size
//      is opt-in: --freeze-sessions 10000 --freeze-windows 1000 (10^7 windows).
// The database lives in --dir (default: the current directory), on a real disk: fsync must
// mean something.
#include <sqlite3.h>
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <thread>

#include "bench_support.hpp"
#include "calibration.hpp"
#include "clearcert/calibration/client.hpp"
#include "clearcert/calibration/config.hpp"
#include "clearcert/calibration/postgres_store.hpp"
#include "clearcert/calibration/server.hpp"
#include "clearcert/calibration/sqlite_store.hpp"
#include "postgres_server.hpp"

namespace cal = clearcert::calibration;
using cal::bench::client_of;
using cal::bench::Clock;
using cal::bench::cpu_seconds;
using cal::bench::make_records;
using cal::bench::seconds_since;

namespace {

// User + system time of the whole process (client and in-process server).

void check(int rc, sqlite3* db, const char* what) {
  if (rc != SQLITE_OK && rc != SQLITE_DONE && rc != SQLITE_ROW) {
    std::fprintf(stderr, "%s: %s\n", what, sqlite3_errmsg(db));
    std::exit(1);
  }
}

// SQLite alone: the service's own tables and pragmas and the statements its writer runs (a
// session's id looked up or made once per run of its windows, one INSERT per row), 1 000-row
// transactions, one thread (SQLite has one writer).
double raw_sqlite_rows_per_second(const std::filesystem::path& path,
                                  const std::vector<cal::ResidualRecord>& records) {
  cal::open_sqlite_store(path);  // creates the schema
  sqlite3* db = nullptr;
  check(sqlite3_open(path.c_str(), &db), db, "open");
  check(sqlite3_exec(db, "PRAGMA journal_mode=WAL; PRAGMA synchronous=FULL", nullptr, nullptr,
                     nullptr),
        db, "pragma");
  auto prepare = [&](const char* sql) {
    sqlite3_stmt* s = nullptr;
    check(sqlite3_prepare_v2(db, sql, -1, &s, nullptr), db, sql);
    return s;
  };
  sqlite3_stmt* find_session =
      prepare("SELECT id FROM sessions WHERE partition_id = ?1 AND session = ?2");
  sqlite3_stmt* add_session =
      prepare("INSERT INTO sessions (partition_id, session) VALUES (?1, ?2)");
  sqlite3_stmt* insert = prepare(
      "INSERT INTO residual_windows (partition_id, session_id, window_index, vehicle, "
      "plan_time_margin, realized_certified_margin, realized_distance, plan_time, site, city, "
      "received_at_unix_ms) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11) "
      "ON CONFLICT DO NOTHING");
  const auto text = [](sqlite3_stmt* s, int i, const std::string& v) {
    sqlite3_bind_text(s, i, v.data(), static_cast<int>(v.size()), SQLITE_STATIC);
  };
  const auto start = Clock::now();
  check(
      sqlite3_exec(
          db,
          "INSERT INTO partitions (fingerprint, statistic) VALUES ('a7f3dab546d09f99', 'cvar0.30')",
          nullptr, nullptr, nullptr),
      db, "partition");
  const sqlite3_int64 partition = sqlite3_last_insert_rowid(db);
  sqlite3_int64 session = 0;
  for (std::size_t i = 0; i < records.size(); i += 1000) {
    check(sqlite3_exec(db, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), db, "begin");
    for (std::size_t j = i; j < std::min(records.size(), i + 1000); ++j) {
      const cal::ResidualRecord& r = records[j];
      if (j == i || r.session != records[j - 1].session) {
        sqlite3_bind_int64(find_session, 1, partition);
        text(find_session, 2, r.session);
        if (sqlite3_step(find_session) == SQLITE_ROW) {
          session = sqlite3_column_int64(find_session, 0);
        } else {
          sqlite3_bind_int64(add_session, 1, partition);
          text(add_session, 2, r.session);
          check(sqlite3_step(add_session), db, "add session");
          sqlite3_reset(add_session);
          session = sqlite3_last_insert_rowid(db);
        }
        sqlite3_reset(find_session);
      }
      sqlite3_bind_int64(insert, 1, partition);
      sqlite3_bind_int64(insert, 2, session);
      sqlite3_bind_int64(insert, 3, r.window);
      text(insert, 4, r.vehicle);
      sqlite3_bind_double(insert, 5, r.plan_time_margin);
      sqlite3_bind_double(insert, 6, r.realized_certified_margin);
      sqlite3_bind_double(insert, 7, r.realized_distance);
      sqlite3_bind_double(insert, 8, r.plan_time);
      text(insert, 9, r.site);
      text(insert, 10, r.city);
      sqlite3_bind_int64(insert, 11, 0);
      check(sqlite3_step(insert), db, "insert");
      sqlite3_reset(insert);
    }
    check(sqlite3_exec(db, "COMMIT", nullptr, nullptr, nullptr), db, "commit");
  }
  const double elapsed = seconds_since(start);
  for (sqlite3_stmt* s : {find_session, add_session, insert}) sqlite3_finalize(s);
  sqlite3_close(db);
  return static_cast<double>(records.size()) / elapsed;
}

cal::ServerConfig config_in(const std::filesystem::path& dir) {
  return cal::bench::server_config((dir / "calibration.db").string());
}

double service_rows_per_second(const std::filesystem::path& dir,
                               const std::vector<cal::ResidualRecord>& records, int clients) {
  cal::CalibrationServer server(config_in(dir));
  std::atomic<std::size_t> next{0};
  std::vector<std::thread> threads;
  const auto start = Clock::now();
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&] {
      cal::Client client = client_of(server.port());
      for (std::size_t i; (i = next.fetch_add(1000)) < records.size();) {
        client.submit_residuals(
            std::span(records.data() + i, std::min<std::size_t>(1000, records.size() - i)));
      }
    });
  }
  for (auto& t : threads) t.join();
  return static_cast<double>(records.size()) / seconds_since(start);
}

// 4. Loads `sessions` x `windows` through the store's bulk path, then times the freeze's work
// both ways. Returns false when the two versions differ.
bool compare_freeze_paths(const char* name, cal::ResidualStore& store, std::size_t sessions,
                          std::size_t windows) {
  const std::string fp = "c0c0c0c0c0c0c0c0";
  const std::size_t per_batch = std::max<std::size_t>(1, 10'000 / windows);  // ~10^4 rows
  const double cpu0 = cpu_seconds();
  const auto t0 = Clock::now();
  for (std::size_t s = 0; s < sessions; s += per_batch) {
    store.append_residuals(make_records(s, std::min(per_batch, sessions - s), windows, fp));
  }
  const double load = seconds_since(t0);
  const double rows = static_cast<double>(sessions * windows);
  std::printf(
      "%s: bulk load of %zu sessions x %zu windows, %zu-row batches: %.0f rows/s, %.2f "
      "us CPU/row (client side only for PostgreSQL)\n",
      name, sessions, windows, per_batch * windows, rows / load,
      (cpu_seconds() - cpu0) / rows * 1e6);

  const std::vector<double> etas = {0.1, 0.05};
  auto best_of = [](int runs, auto&& body) {
    double best = 1e300;
    for (int i = 0; i < runs; ++i) {
      const auto t = Clock::now();
      body();
      best = std::min(best, seconds_since(t));
    }
    return best;
  };
  cal::VersionInfo from_windows;
  const double old_path = best_of(2, [&] {
    from_windows =
        cal::compute_version(store.list_windows(fp, "cvar0.30", cal::AllSessions{}), etas);
  });
#ifdef CLEARCERT_BENCH_BASELINE  // the parent commit's store: no summaries to read
  std::printf("%s: freeze work over %llu units, %llu windows: from windows %.3f s\n", name,
              static_cast<unsigned long long>(from_windows.n),
              static_cast<unsigned long long>(from_windows.windows), old_path);
  return true;
#else
  cal::VersionInfo from_summaries;
  const double new_path = best_of(5, [&] {
    from_summaries = cal::compute_version(
        store.list_session_summaries(fp, "cvar0.30", cal::AllSessions{}), etas);
  });
  bool same = from_windows.n == from_summaries.n &&
              from_windows.windows == from_summaries.windows &&
              from_windows.sessions == from_summaries.sessions;
  for (std::size_t i = 0; i < etas.size(); ++i) {
    same = same && from_windows.quantiles[i].k == from_summaries.quantiles[i].k &&
           std::bit_cast<std::uint64_t>(from_windows.quantiles[i].q_hat) ==
               std::bit_cast<std::uint64_t>(from_summaries.quantiles[i].q_hat);
  }
  std::printf(
      "%s: freeze work (read + compute, best of 2 / 5) over %llu units, %llu windows: from "
      "windows %.3f s | from summaries %.4f s | windows/summaries %.0fx | versions %s\n",
      name, static_cast<unsigned long long>(from_summaries.n),
      static_cast<unsigned long long>(from_summaries.windows), old_path, new_path,
      old_path / new_path, same ? "identical" : "DIFFER");
  return same;
#endif
}

// 2b. `rounds` times: EvaluateVersion over `windows` stored windows (10 per session), one
// committed batch, then two GetCalibration calls by alias, each timed.
void print_lookups_after_scans(const std::filesystem::path& dir, std::size_t windows, int rounds) {
  const cal::ServerConfig config = config_in(dir);
  const std::string big = "d0d0d0d0d0d0d0d0";
  {
    auto store = cal::open_sqlite_store(config.database);
    for (std::size_t s = 0; s < windows / 10; s += 1000) {
      store->append_residuals(
          make_records(s, std::min<std::size_t>(1000, windows / 10 - s), 10, big));
    }
  }
  cal::CalibrationServer server(config);
  cal::Client client = client_of(server.port());
  const std::string small = "a7f3dab546d09f99";
  client.submit_residuals(make_records(0, 1000, 1, small));
  client.freeze_version({small, "cvar0.30", {0.1}, cal::AllSessions{}, ""});
  client.set_alias(small, "production", 1);
  // Calibrated on one session, so that EvaluateVersion reads every other one.
  const cal::VersionInfo v = client.freeze_version(
      {big, "cvar0.30", {0.1}, cal::SessionList{{make_records(0, 1, 1, big)[0].session}}, ""});
  std::vector<double> scan_s, first_us, second_us;
  for (int i = 0; i < rounds; ++i) {
    auto t = Clock::now();
    client.evaluate_version({big, v.version, 0.1, 0.5, cal::AllSessions{}, true});
    scan_s.push_back(seconds_since(t));
    client.submit_residuals(make_records(2'000'000 + static_cast<std::size_t>(i), 1, 1, small));
    for (auto* us : {&first_us, &second_us}) {
      t = Clock::now();
      client.get_calibration(small, "cvar0.30", 0.1, cal::AliasName{"production"});
      us->push_back(seconds_since(t) * 1e6);
    }
  }
  for (auto* x : {&scan_s, &first_us, &second_us}) std::sort(x->begin(), x->end());
  const auto mid = static_cast<std::size_t>(rounds / 2);
  std::printf(
      "GetCalibration after EvaluateVersion over %zu windows and a commit (%d rounds): first "
      "call p50 %.0f us, max %.0f us | second call p50 %.0f us, max %.0f us | EvaluateVersion "
      "p50 %.3f s\n",
      windows, rounds, first_us[mid], first_us.back(), second_us[mid], second_us.back(),
      scan_s[mid]);
}

// The FreezeVersion RPC end to end (gRPC, the service, create_version) on `database`.
void freeze_rpc(const char* name, const std::filesystem::path& dir, const std::string& database) {
  cal::ServerConfig config = config_in(dir);
  config.database = database;
  cal::CalibrationServer server(config);
  cal::Client client = client_of(server.port());
  const auto t = Clock::now();
  const cal::VersionInfo v =
      client.freeze_version({"c0c0c0c0c0c0c0c0", "cvar0.30", {0.1, 0.05}, cal::AllSessions{}, ""});
  std::printf("%s: FreezeVersion RPC over %llu units, %llu windows: %.3f s wall\n", name,
              static_cast<unsigned long long>(v.n), static_cast<unsigned long long>(v.windows),
              seconds_since(t));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"calibration service benchmarks"};
  std::string dir_arg = ".";
  std::size_t ingest = 400'000;
  std::size_t units = 1'000'000;
  std::size_t gets = 20'000;
  app.add_option("--dir", dir_arg, "where the benchmark databases go (a real disk)");
  app.add_option("--ingest", ingest, "residuals for the ingest comparison")->capture_default_str();
  app.add_option("--units", units, "stored units for FreezeVersion")->capture_default_str();
  app.add_option("--gets", gets, "GetCalibration calls")->capture_default_str();
  std::size_t scan_windows = 2'000'000;
  int scan_rounds = 10;
  app.add_option("--scan-windows", scan_windows,
                 "windows EvaluateVersion reads before a timed GetCalibration, in sessions of 10 "
                 "(2b.; under 10 skips)")
      ->capture_default_str();
  app.add_option("--scan-rounds", scan_rounds, "rounds of (2b.)")->capture_default_str();
  std::size_t freeze_sessions = 1000;
  std::size_t freeze_windows = 100;
  bool comparison_only = false;
  app.add_option("--freeze-sessions", freeze_sessions, "sessions for the freeze paths (4.)")
      ->capture_default_str();
  app.add_option("--freeze-windows", freeze_windows, "windows per session for (4.)")
      ->capture_default_str();
  app.add_flag("--freeze-comparison-only", comparison_only, "run only (4.)");
  bool skip_postgres = false;
  app.add_flag("--skip-postgres", skip_postgres, "run (4.) on SQLite only");
  cal::bench::SessionShape session_shape;
  cal::bench::add_session_shape_options(app, session_shape);
  CLI11_PARSE(app, argc, argv);
  const std::filesystem::path dir = std::filesystem::absolute(dir_arg) / "calibration-bench";
  std::filesystem::remove_all(dir);
  for (const char* d : {"raw", "service", "get", "scan", "freeze", "paths"})
    std::filesystem::create_directories(dir / d);

  double load[3] = {0, 0, 0};
  getloadavg(load, 3);
  std::printf("machine: %u hardware threads, load average %.2f at start\n",
              std::thread::hardware_concurrency(), load[0]);

  if (!comparison_only) {
    // 1. Ingest: SQLite alone, then the service, the same rows.
    const auto records =
        cal::bench::ingest_records(ingest, session_shape, "a7f3dab546d09f99");
    std::printf("ingest: %zu residuals, %zu windows per session%s\n", records.size(),
                session_shape.windows, session_shape.ascending_names ? " (ascending names)" : "");
    const double cpu0 = cpu_seconds();
    const double raw = raw_sqlite_rows_per_second(dir / "raw/calibration.db", records);
    const double cpu1 = cpu_seconds();
    const double service = service_rows_per_second(dir / "service", records, 4);
    const double cpu2 = cpu_seconds();
    const double n = static_cast<double>(records.size());
    std::printf(
        "ingest CPU (process user+sys, client and server): raw SQLite %.2f us/row | service %.2f "
        "us/row | ratio %.2f\n",
        (cpu1 - cpu0) / n * 1e6, (cpu2 - cpu1) / n * 1e6, (cpu2 - cpu1) / (cpu1 - cpu0));
    std::printf(
        "ingest, durable acks, 1000-row batches: raw SQLite %.0f rows/s | service (4 clients) %.0f "
        "rows/s | service/raw %.2f\n",
        raw, service, service / raw);

    // 2. GetCalibration on loopback.
    {
      cal::CalibrationServer server(config_in(dir / "get"));
      cal::Client client = client_of(server.port());
      cal::bench::print_get_calibration_latency(client, gets);
    }
    if (scan_windows >= 10 && scan_rounds > 0) {  // a session to freeze on, at least
      print_lookups_after_scans(dir / "scan", scan_windows, scan_rounds);
    }

    // 3. FreezeVersion over `units` stored units.
    {
      const cal::ServerConfig config = config_in(dir / "freeze");
      {
        auto store = cal::open_sqlite_store(config.database);
        for (std::size_t s = 0; s < units; s += 10'000) {
          store->append_residuals(
              make_records(s, std::min<std::size_t>(10'000, units - s), 1, "b0b0b0b0b0b0b0b0"));
        }
      }
      cal::CalibrationServer server(config);
      cal::Client client = client_of(server.port());
      const double cpu_before = cpu_seconds();
      const auto t = Clock::now();
      const cal::VersionInfo v = client.freeze_version(
          {"b0b0b0b0b0b0b0b0", "cvar0.30", {0.1, 0.05}, cal::AllSessions{}, ""});
      const double wall = seconds_since(t);
      std::printf("FreezeVersion over %llu units (eta 0.1, 0.05): %.2f s wall, %.2f s CPU\n",
                  static_cast<unsigned long long>(v.n), wall, cpu_seconds() - cpu_before);
    }
  }

  // 4. The freeze from windows and from summaries, on both back ends.
  bool same = true;
  {
    const auto database = dir / "paths/calibration.db";
    {
      auto store = cal::open_sqlite_store(database);
      same = compare_freeze_paths("sqlite", *store, freeze_sessions, freeze_windows) && same;
    }
    freeze_rpc("sqlite", dir / "paths", database.string());
  }
  if (skip_postgres) {
    std::printf("postgres: skipped (--skip-postgres)\n");
  } else if (const auto why = cal::testing::PostgresServer::unavailable()) {
    std::printf("postgres: skipped (%s)\n", why->c_str());
  } else {
    cal::testing::PostgresServer server;
    {
      auto store = cal::open_postgres_store(server.uri());
      same = compare_freeze_paths("postgres", *store, freeze_sessions, freeze_windows) && same;
    }
    freeze_rpc("postgres", dir / "paths", server.uri());
  }
  std::filesystem::remove_all(dir);
  return same ? 0 : 1;
}
