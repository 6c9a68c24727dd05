// The fleet store's benchmarks, on a real PostgreSQL server this program starts (numbers go to
// docs/benchmarks.md, "Calibration service on PostgreSQL"), all in one run:
//   1. GetCalibration latency through one replica: p50 / p99 / max over sequential calls;
//   2. ingest with durable acknowledgements (synchronous_commit on, fsync on): the same rows
//      through 2 in-process replicas serving one database, 4 clients (2 per replica) sending
//      1 000-row batches — side by side with raw COPYs of the same rows on the same server, 4
//      connections, one 1 000-row COPY per transaction: into a table of the text-keyed columns
//      and primary key the store had up to schema 3, and into a table of the store's columns
//      since schema 4 (integer session ids, which that client hands out itself), each after a
//      CHECKPOINT — and the bytes on disk per residual;
//   3. FreezeVersion over --units stored units (one window each).
// --windows-per-session sets the sessions' length and --ascending-names their names' order
// (bench_support.hpp, ingest_records);
// --batch-rows and --clients the batches' size and the number of clients (and of the raw
// COPY's connections), for the small batches of many vehicles that each ship once a second.
// --spread-sessions sends the ingest window by window, so that most batches add windows to
// sessions stored before (the store then looks up which of them it holds already).
// --raw-binary sends the integer-keyed raw COPY in the binary format, the store's own.
// The server runs with the allocator setting deploy/fleet/up.sh gives it (kServerMalloc;
// docs/calibration-service.md, "Running a fleet store"); --server-malloc sets other glibc
// tunables for it, --server-malloc-defaults runs it with glibc's defaults; --server-setting adds
// a postgresql.conf line (repeatable), such as 'shared_buffers = 2GB'.
// Beside each ingest rate: the CPU time and minor page faults of the PostgreSQL server per row
// (the postmaster, its live processes and the backends it reaped, from /proc).
// --statement-stats loads pg_stat_statements and prints, for the integer-keyed raw COPY and for
// the service, what each statement cost the server per batch (execution and planning).
#include <libpq-fe.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>
#include <string_view>
#include <thread>
#include <unordered_map>

#include "bench_support.hpp"
#include "clearcert/calibration/client.hpp"
#include "clearcert/calibration/config.hpp"
#include "clearcert/calibration/server.hpp"
#include "postgres_server.hpp"

namespace cal = clearcert::calibration;
using cal::bench::client_of;
using cal::bench::Clock;
using cal::bench::cpu_seconds;
using cal::bench::make_records;
using cal::bench::seconds_since;

namespace {

[[noreturn]] void fail(const char* what, PGconn* c) {
  std::fprintf(stderr, "%s: %s\n", what, PQerrorMessage(c));
  std::exit(1);
}

void exec(PGconn* c, const char* sql) {
  std::unique_ptr<PGresult, decltype(&PQclear)> r(PQexec(c, sql), &PQclear);
  const ExecStatusType s = PQresultStatus(r.get());
  if (s != PGRES_COMMAND_OK && s != PGRES_TUPLES_OK) fail(sql, c);
}

using Connection = std::unique_ptr<PGconn, decltype(&PQfinish)>;
Connection connect(const std::string& uri) {
  Connection c(PQconnectdb(uri.c_str()), &PQfinish);
  if (PQstatus(c.get()) != CONNECTION_OK) fail("connect", c.get());
  return c;
}

// One record as a line of COPY's text format (no value here needs escaping): the text-keyed
// columns, or (session_id >= 0) the integer-keyed ones.
void append_copy_line(std::string& out, const cal::ResidualRecord& r, long long session_id) {
  char numbers[160];
  if (session_id >= 0) {
    std::snprintf(numbers, sizeof numbers, "%lld\t%u\t0\t%.17g\t%.17g\t%.17g\t%.17g\t0\t",
                  session_id, r.window, r.plan_time_margin, r.realized_certified_margin,
                  r.realized_distance, r.plan_time);
    out.append(numbers).append(r.vehicle).append("\t").append(r.site).append("\t");
    out.append(r.city).append("\n");
    return;
  }
  std::snprintf(numbers, sizeof numbers, "\t%u\t%s\t%.17g\t%.17g\t%.17g\t%.17g\t", r.window,
                r.vehicle.c_str(), r.plan_time_margin, r.realized_certified_margin,
                r.realized_distance, r.plan_time);
  out.append(r.fingerprint).append("\t").append(r.statistic).append("\t").append(r.session);
  out.append(numbers).append(r.site).append("\t").append(r.city).append("\t0\n");
}

void put_big_endian(std::string& out, std::uint64_t v, int bytes) {
  for (int shift = 8 * (bytes - 1); shift >= 0; shift -= 8) {
    out += static_cast<char>((v >> shift) & 0xff);
  }
}

// The same integer-keyed row in COPY's binary format (as postgres/copy_in.cpp writes it).
void append_binary_row(std::string& out, const cal::ResidualRecord& r, long long session_id) {
  const auto int8 = [&](std::uint64_t v) {
    put_big_endian(out, 8, 4);
    put_big_endian(out, v, 8);
  };
  const auto float8 = [&](double d) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &d, sizeof bits);
    int8(bits);
  };
  const auto text = [&](const std::string& t) {
    put_big_endian(out, t.size(), 4);
    out.append(t);
  };
  put_big_endian(out, 11, 2);
  int8(static_cast<std::uint64_t>(session_id));
  int8(r.window);
  int8(0);
  float8(r.plan_time_margin);
  float8(r.realized_certified_margin);
  float8(r.realized_distance);
  float8(r.plan_time);
  int8(0);
  text(r.vehicle);
  text(r.site);
  text(r.city);
}

// glibc keeps 4 MiB at the top of each server process's heap when it trims: a backend that frees
// its statement's memory no longer hands it back to the kernel after every statement and takes
// page faults to get it again (docs/benchmarks.md, "PostgreSQL's allocator").
constexpr const char* kServerMalloc = "glibc.malloc.top_pad=4194304";

// What the server's processes have used so far: the postmaster's own and reaped children's
// times and faults, and those of its live children (background processes, open backends).
struct ServerUsage {
  double cpu_seconds = 0;
  double minor_faults = 0;
  int live_children = 0;
};

ServerUsage server_usage(pid_t postmaster) {
  const double tick = static_cast<double>(sysconf(_SC_CLK_TCK));
  // Fields after "pid (comm)": state ppid ... minflt(10) cminflt(11) ... utime(14) stime(15)
  // cutime(16) cstime(17), numbered as in proc(5).
  auto read_stat = [&](const std::string& path, pid_t& ppid, double f[18]) {
    std::ifstream in(path);
    std::string line;
    if (!std::getline(in, line)) return false;
    const std::size_t close = line.rfind(')');
    if (close == std::string::npos) return false;
    std::istringstream rest(line.substr(close + 2));
    std::string state;
    rest >> state >> ppid;
    for (int i = 5; i <= 17; ++i) rest >> f[i];
    return static_cast<bool>(rest);
  };
  ServerUsage u;
  pid_t ppid = 0;
  double f[18] = {};
  if (!read_stat("/proc/" + std::to_string(postmaster) + "/stat", ppid, f)) {
    std::fprintf(stderr, "fleet_bench: cannot read the postmaster's /proc stat\n");
    std::exit(1);
  }
  u.cpu_seconds = (f[14] + f[15] + f[16] + f[17]) / tick;
  u.minor_faults = f[10] + f[11];
  for (const auto& e : std::filesystem::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.empty() || name[0] < '0' || name[0] > '9') continue;
    double g[18] = {};
    if (!read_stat(e.path().string() + "/stat", ppid, g) || ppid != postmaster) continue;
    u.cpu_seconds += (g[14] + g[15]) / tick;
    u.minor_faults += g[10];
    ++u.live_children;
  }
  return u;
}

// Usage after a phase whose connections are closed: once the backends have exited and been
// reaped (the count of live children is back to `before`'s), or after 5 s.
ServerUsage server_usage_after(pid_t postmaster, const ServerUsage& before) {
  ServerUsage u = server_usage(postmaster);
  for (int i = 0; i < 100 && u.live_children > before.live_children; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    u = server_usage(postmaster);
  }
  return u;
}

enum class Shape { kTextKeys, kIntegerKeys, kIntegerKeysBinary };

// PostgreSQL alone: COPY into a table of the store's residual columns and primary key (those
// of schema 3, or of schema 4 with one day partition), 4 connections, one 1 000-row COPY per
// transaction, synchronous_commit on.
double raw_copy_rows_per_second(const std::string& uri,
                                const std::vector<cal::ResidualRecord>& records, int writers,
                                std::size_t batch, Shape shape) {
  // A session's id: the count of sessions that came before it, as the store hands them out.
  std::vector<long long> session_ids(records.size(), -1);
  if (shape != Shape::kTextKeys) {
    std::unordered_map<std::string_view, long long> ids;
    for (std::size_t i = 0; i < records.size(); ++i) {
      session_ids[i] =
          ids.emplace(records[i].session, static_cast<long long>(ids.size())).first->second;
    }
  }
  {
    Connection c = connect(uri);
    if (shape == Shape::kTextKeys) {
      exec(c.get(), R"sql(CREATE TABLE raw_residuals (
           fingerprint TEXT COLLATE "C" NOT NULL, statistic TEXT COLLATE "C" NOT NULL,
           session TEXT COLLATE "C" NOT NULL, window_index BIGINT NOT NULL,
           vehicle TEXT NOT NULL, plan_time_margin DOUBLE PRECISION NOT NULL,
           realized_certified_margin DOUBLE PRECISION NOT NULL,
           realized_distance DOUBLE PRECISION NOT NULL, plan_time DOUBLE PRECISION NOT NULL,
           site TEXT COLLATE "C" NOT NULL, city TEXT COLLATE "C" NOT NULL,
           received_at_unix_ms BIGINT NOT NULL,
           PRIMARY KEY (fingerprint, statistic, session, window_index)))sql");
    } else {
      exec(c.get(), R"sql(CREATE TABLE raw_residuals (
           session_id BIGINT NOT NULL, window_index BIGINT NOT NULL, day BIGINT NOT NULL,
           plan_time_margin DOUBLE PRECISION NOT NULL,
           realized_certified_margin DOUBLE PRECISION NOT NULL,
           realized_distance DOUBLE PRECISION NOT NULL, plan_time DOUBLE PRECISION NOT NULL,
           received_at_unix_ms BIGINT NOT NULL, vehicle TEXT NOT NULL,
           site TEXT COLLATE "C" NOT NULL, city TEXT COLLATE "C" NOT NULL,
           PRIMARY KEY (session_id, window_index, day)) PARTITION BY RANGE (day))sql");
      exec(c.get(),
           "CREATE TABLE raw_residuals_0 PARTITION OF raw_residuals FOR VALUES FROM (0) TO (1)");
    }
  }
  std::atomic<std::size_t> next{0};
  std::vector<std::thread> threads;
  const auto start = Clock::now();
  for (int w = 0; w < writers; ++w) {
    threads.emplace_back([&] {
      Connection c = connect(uri);
      exec(c.get(), "SET synchronous_commit = on");
      std::string buffer;
      const bool binary = shape == Shape::kIntegerKeysBinary;
      for (std::size_t i; (i = next.fetch_add(batch)) < records.size();) {
        buffer.clear();
        if (binary) buffer.append("PGCOPY\n\377\r\n\0\0\0\0\0\0\0\0\0", 19);
        for (std::size_t j = i; j < std::min(records.size(), i + batch); ++j) {
          if (binary) {
            append_binary_row(buffer, records[j], session_ids[j]);
          } else {
            append_copy_line(buffer, records[j], session_ids[j]);
          }
        }
        if (binary) put_big_endian(buffer, 0xffff, 2);  // the trailer
        exec(c.get(), "BEGIN");
        std::unique_ptr<PGresult, decltype(&PQclear)> r(
            PQexec(c.get(), binary ? "COPY raw_residuals FROM STDIN (FORMAT binary)"
                                   : "COPY raw_residuals FROM STDIN"),
            &PQclear);
        if (PQresultStatus(r.get()) != PGRES_COPY_IN) fail("COPY", c.get());
        if (PQputCopyData(c.get(), buffer.data(), static_cast<int>(buffer.size())) != 1 ||
            PQputCopyEnd(c.get(), nullptr) != 1)
          fail("COPY data", c.get());
        std::unique_ptr<PGresult, decltype(&PQclear)> done(PQgetResult(c.get()), &PQclear);
        if (PQresultStatus(done.get()) != PGRES_COMMAND_OK) fail("COPY end", c.get());
        while (PGresult* extra = PQgetResult(c.get())) PQclear(extra);
        exec(c.get(), "COMMIT");
      }
    });
  }
  for (auto& t : threads) t.join();
  return static_cast<double>(records.size()) / seconds_since(start);
}

cal::ServerConfig replica_config(const std::string& uri) { return cal::bench::server_config(uri); }

// 2 replicas on one database; client c sends through replica c % 2.
// `at_start` runs once the replicas are up (connected, the schema migrated), as the clock starts.
double service_rows_per_second(const std::string& uri,
                               const std::vector<cal::ResidualRecord>& records, int clients,
                               std::size_t batch, const std::function<void()>& at_start) {
  cal::CalibrationServer a(replica_config(uri));
  cal::CalibrationServer b(replica_config(uri));
  at_start();
  std::atomic<std::size_t> next{0};
  std::vector<std::thread> threads;
  const auto start = Clock::now();
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      cal::Client client = client_of(c % 2 == 0 ? a.port() : b.port());
      for (std::size_t i; (i = next.fetch_add(batch)) < records.size();) {
        client.submit_residuals(
            std::span(records.data() + i, std::min<std::size_t>(batch, records.size() - i)));
      }
    });
  }
  for (auto& t : threads) t.join();
  return static_cast<double>(records.size()) / seconds_since(start);
}

// pg_stat_statements in `uri`'s database, emptied: what follows is what gets counted.
void reset_statement_stats(const std::string& uri) {
  Connection c = connect(uri);
  exec(c.get(), "CREATE EXTENSION pg_stat_statements");
  exec(c.get(), "SELECT pg_stat_statements_reset()");
}

// What each statement in `uri`'s database cost the server per batch, the costliest first.
std::string statement_stats(const std::string& uri, const char* label, std::size_t batches) {
  Connection c = connect(uri);
  std::unique_ptr<PGresult, decltype(&PQclear)> r(
      PQexec(c.get(),
             "SELECT calls, total_exec_time, total_plan_time, "
             "left(regexp_replace(query, '\\s+', ' ', 'g'), 64) FROM pg_stat_statements "
             "WHERE dbid = (SELECT oid FROM pg_database WHERE datname = current_database()) "
             "AND query NOT LIKE '%pg_stat_statements%' "
             "ORDER BY total_exec_time + total_plan_time DESC LIMIT 12"),
      &PQclear);
  if (PQresultStatus(r.get()) != PGRES_TUPLES_OK) fail("pg_stat_statements", c.get());
  std::string out = std::string("server time per batch, ") + label +
                    " (pg_stat_statements: wall time, waits for the client's data included):\n";
  const double n = static_cast<double>(batches);
  for (int i = 0; i < PQntuples(r.get()); ++i) {
    char line[256];
    std::snprintf(line, sizeof line, "  %8.1f us exec %6.1f us plan %5s calls  %s\n",
                  std::stod(PQgetvalue(r.get(), i, 1)) * 1e3 / n,
                  std::stod(PQgetvalue(r.get(), i, 2)) * 1e3 / n, PQgetvalue(r.get(), i, 0),
                  PQgetvalue(r.get(), i, 3));
    out += line;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"calibration service benchmarks on PostgreSQL (a server this program starts)"};
  std::size_t ingest = 400'000;
  std::size_t units = 1'000'000;
  std::size_t gets = 20'000;
  app.add_option("--ingest", ingest, "residuals for the ingest comparison")->capture_default_str();
  app.add_option("--units", units, "stored units for FreezeVersion")->capture_default_str();
  app.add_option("--gets", gets, "GetCalibration calls")->capture_default_str();
  bool spread = false;
  app.add_flag("--spread-sessions", spread,
               "ingest window by window (each batch: one window of 1 000 sessions, each session "
               "in 10 batches) rather than session by session");
  cal::bench::SessionShape session_shape;
  cal::bench::add_session_shape_options(app, session_shape);
  bool raw_binary = false;
  app.add_flag("--raw-binary", raw_binary,
               "the integer-keyed raw COPY in the binary format (the store's) instead of text");
  std::size_t batch_rows = 1000;
  app.add_option("--batch-rows", batch_rows,
                 "residuals per batch (SubmitResiduals, and each raw COPY's transaction)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  int clients = 4;
  app.add_option("--clients", clients,
                 "ingest clients (half per replica), and the raw COPY's connections")
      ->capture_default_str()
      ->check(CLI::Range(1, 80));
  bool per_statement = false;
  app.add_flag("--statement-stats", per_statement,
               "print each statement's server time per batch (pg_stat_statements)");
  std::string server_malloc = kServerMalloc;
  app.add_option("--server-malloc", server_malloc,
                 "GLIBC_TUNABLES for the PostgreSQL server's processes")
      ->capture_default_str();
  bool malloc_defaults = false;
  app.add_flag("--server-malloc-defaults", malloc_defaults,
               "run PostgreSQL with glibc's allocator defaults (no GLIBC_TUNABLES)");
  std::vector<std::string> server_settings;
  app.add_option("--server-setting", server_settings,
                 "a postgresql.conf line for the server, such as 'shared_buffers = 2GB' "
                 "(repeatable)");
  CLI11_PARSE(app, argc, argv);
  if (spread && session_shape.windows != 10) {
    std::fprintf(stderr, "fleet_bench: --spread-sessions takes sessions of 10 windows\n");
    return 2;
  }
  if (const auto why = cal::testing::PostgresServer::unavailable()) {
    std::fprintf(stderr, "fleet_bench: no PostgreSQL server can run here: %s\n", why->c_str());
    return 1;
  }
  spdlog::set_level(spdlog::level::warn);  // the in-process replicas log through spdlog
  std::vector<std::string> settings = server_settings;
  if (per_statement) {
    settings.insert(settings.end(), {"shared_preload_libraries = 'pg_stat_statements'",
                                     "pg_stat_statements.track_planning = on"});
  }
  // The server's processes inherit this environment (tunables are read when a program starts,
  // so this process itself is unaffected).
  if (malloc_defaults) server_malloc.clear();
  if (server_malloc.empty()) {
    unsetenv("GLIBC_TUNABLES");
  } else {
    setenv("GLIBC_TUNABLES", server_malloc.c_str(), 1);
  }
  cal::testing::PostgresServer server(settings);
  double load[3] = {0, 0, 0};
  getloadavg(load, 3);
  std::printf(
      "machine: %u hardware threads, load average %.2f at start; PostgreSQL in %s, allocator: "
      "%s\n",
      std::thread::hardware_concurrency(), load[0], server.directory().c_str(),
      server_malloc.empty() ? "glibc defaults" : server_malloc.c_str());

  // 1. GetCalibration through one replica, before the bulk loads: right after them the server
  // is busy with checkpoints and autovacuum for a while (docs/benchmarks.md).
  {
    cal::CalibrationServer replica(replica_config(server.create_database("get")));
    cal::Client client = client_of(replica.port());
    cal::bench::print_get_calibration_latency(client, gets);
  }

  // 2. Ingest: raw COPY, then the service, the same rows, separate databases.
  auto records =
      cal::bench::ingest_records(ingest, session_shape, "a7f3dab546d09f99", batch_rows);
  std::printf("ingest: %zu residuals, %zu windows per session%s, %zu-row batches, %d clients\n",
              records.size(), session_shape.windows,
              session_shape.ascending_names ? " (ascending names)" : "", batch_rows, clients);
  if (spread) {  // a session's windows in 10 batches: 9 of them find it stored before
    std::stable_sort(records.begin(), records.end(),
                     [](const cal::ResidualRecord& a, const cal::ResidualRecord& b) {
                       return a.window < b.window;
                     });
  }
  // Each timed ingest starts with nothing dirty in the server's buffers: a CHECKPOINT (outside
  // the timing) writes out what the ingest before left, which the next would otherwise pay for
  // when it evicts those buffers.
  const auto checkpoint = [](const std::string& uri) {
    Connection c = connect(uri);
    exec(c.get(), "CHECKPOINT");
  };
  const double n = static_cast<double>(records.size());
  const std::string raw_uri = server.create_database("raw");
  checkpoint(raw_uri);
  const double cpu0 = cpu_seconds();
  const double faults0 = cal::bench::minor_faults();
  const double raw =
      raw_copy_rows_per_second(raw_uri, records, clients, batch_rows, Shape::kTextKeys);
  const std::string raw_ids_uri = server.create_database("raw_ids");
  const std::string service_uri = server.create_database("service");
  if (per_statement) reset_statement_stats(raw_ids_uri);
  checkpoint(raw_ids_uri);
  const pid_t postmaster = server.postmaster_pid();
  const ServerUsage pg0 = server_usage(postmaster);
  const double raw_ids =
      raw_copy_rows_per_second(raw_ids_uri, records, clients, batch_rows,
                               raw_binary ? Shape::kIntegerKeysBinary : Shape::kIntegerKeys);
  const ServerUsage pg1 = server_usage_after(postmaster, pg0);
  const double cpu1 = cpu_seconds();
  const double faults1 = cal::bench::minor_faults();
  const std::size_t batches = (records.size() + batch_rows - 1) / batch_rows;
  std::string stats;
  if (per_statement) {
    stats = statement_stats(raw_ids_uri, "raw COPY, integer keys", batches);
    reset_statement_stats(service_uri);  // counted from here: after the raw COPYs' statements
  }
  ServerUsage pg2;
  const double service = service_rows_per_second(service_uri, records, clients, batch_rows, [&] {
    checkpoint(service_uri);
    pg2 = server_usage(postmaster);
  });
  const ServerUsage pg3 = server_usage_after(postmaster, pg2);
  const double cpu2 = cpu_seconds();
  const double faults2 = cal::bench::minor_faults();
  if (per_statement) stats += statement_stats(service_uri, "service", batches);
  std::fputs(stats.c_str(), stdout);
  std::printf(
      "ingest in this process (clients and replicas; the PostgreSQL backends are not "
      "counted): raw COPY %.2f us CPU and %.2f minor faults per row (both) | service %.2f us "
      "CPU and %.2f minor faults per row\n",
      (cpu1 - cpu0) / (2 * n) * 1e6, (faults1 - faults0) / (2 * n), (cpu2 - cpu1) / n * 1e6,
      (faults2 - faults1) / n);
  std::printf(
      "ingest on the PostgreSQL server (its processes): raw COPY, integer keys %.2f us CPU and "
      "%.2f minor faults per row | service %.2f us CPU and %.2f minor faults per row\n",
      (pg1.cpu_seconds - pg0.cpu_seconds) / n * 1e6, (pg1.minor_faults - pg0.minor_faults) / n,
      (pg3.cpu_seconds - pg2.cpu_seconds) / n * 1e6, (pg3.minor_faults - pg2.minor_faults) / n);
  std::printf(
      "ingest, durable acks, %zu-row batches: raw COPY (%d connections), text keys %.0f rows/s, "
      "integer keys%s %.0f rows/s | service (2 replicas, %d clients) %.0f rows/s | service/raw "
      "%.2f (text keys), %.2f (integer keys)\n",
      batch_rows, clients, raw, raw_binary ? " (binary)" : "", raw_ids, clients, service,
      service / raw, service / raw_ids);
  {
    // On-disk cost: the whole database (tables, indexes, TOAST, summaries) after the ingest, less
    // an empty store's, per residual; after a CHECKPOINT so that nothing waits in the WAL only.
    Connection c = connect(service_uri);
    exec(c.get(), "CHECKPOINT");
    const std::string empty = server.create_database("empty");
    { cal::CalibrationServer schema_only(replica_config(empty)); }
    auto size_of = [&](const std::string& uri) {
      Connection d = connect(uri);
      std::unique_ptr<PGresult, decltype(&PQclear)> r(
          PQexec(d.get(), "SELECT pg_database_size(current_database())"), &PQclear);
      if (PQresultStatus(r.get()) != PGRES_TUPLES_OK) fail("pg_database_size", d.get());
      return std::stod(PQgetvalue(r.get(), 0, 0));
    };
    const double bytes = (size_of(service_uri) - size_of(empty)) / n;
    std::printf(
        "on disk: %.0f bytes per residual (database size after ingest, less an empty "
        "store's); 1 TB holds %.2e residuals\n",
        bytes, 1e12 / bytes);
  }

  // 3. FreezeVersion over `units` stored units, loaded through the replica.
  {
    cal::CalibrationServer replica(replica_config(server.create_database("freeze")));
    cal::Client client = client_of(replica.port());
    for (std::size_t s = 0; s < units; s += 10'000)
      client.submit_residuals(
          make_records(s, std::min<std::size_t>(10'000, units - s), 1, "b0b0b0b0b0b0b0b0"));
    const double cpu_before = cpu_seconds();
    const auto t = Clock::now();
    const cal::VersionInfo v = client.freeze_version(
        {"b0b0b0b0b0b0b0b0", "cvar0.30", {0.1, 0.05}, cal::AllSessions{}, ""});
    const double wall = seconds_since(t);
    std::printf(
        "FreezeVersion over %llu units (eta 0.1, 0.05): %.2f s wall, %.2f s CPU in this process\n",
        static_cast<unsigned long long>(v.n), wall, cpu_seconds() - cpu_before);
  }
  return 0;
}
