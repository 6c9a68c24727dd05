// What the calibration benchmarks share: clocks, the replay-style residual rows they load, and
// the GetCalibration latency loop, so that calibration_bench (SQLite) and fleet_bench
// (PostgreSQL) measure the same thing the same way.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>
#include <vector>

#include "clearcert/calibration/client.hpp"
#include "clearcert/calibration/config.hpp"
#include "clearcert/calibration/types.hpp"

namespace CLI {
class App;
}

namespace clearcert::calibration::bench {

using Clock = std::chrono::steady_clock;

// User + system time of the whole process (clients and in-process servers).
double cpu_seconds();
// Minor page faults of the whole process so far.
double minor_faults();
double seconds_since(Clock::time_point t);

// `sessions` sessions from `first_session` on, `windows` windows each: replay-style session
// names, one fingerprint, statistic cvar0.30, deterministic values. The names begin with one of
// 100 track files, so consecutive sessions are far apart in name order; `ascending_names` keeps
// about that length and makes them ascend with the session number instead.
std::vector<ResidualRecord> make_records(std::size_t first_session, std::size_t sessions,
                                         std::size_t windows, const std::string& fingerprint,
                                         bool ascending_names = false);

// The sessions of the ingest workload.
struct SessionShape {
  std::size_t windows = 10;      // per session
  bool ascending_names = false;  // make_records
};

// The ingest workload: `rows` residuals in sessions of `shape.windows` windows, in the order
// clients send them. With 10 windows per session (the default; a recorded replay's sessions)
// batches are session by session, each batch holding 100 whole new sessions. With more windows
// per session than a batch holds (a vehicle at 10 Hz: thousands of windows per session and
// pipeline), each session's windows go out in ascending 1 000-window batches, the sessions'
// batches interleaved as concurrent vehicles' shippers send them: a session's first batch
// makes it, the later ones add to it. `batch` is the batch size of that interleaving.
std::vector<ResidualRecord> ingest_records(std::size_t rows, const SessionShape& shape,
                                           const std::string& fingerprint,
                                           std::size_t batch = 1000);
// Registers --windows-per-session and --ascending-names (the fields of `shape`) on `app`.
void add_session_shape_options(CLI::App& app, SessionShape& shape);

// A plaintext server on 127.0.0.1:0 over `database` (a SQLite path or a postgresql:// URI), one
// operator token, 64 MiB messages and 10 000-record batches; and a client of it with that token.
ServerConfig server_config(const std::string& database);
Client client_of(int port);

// Stores 1 000 one-window sessions, freezes version 1, points `production` at it, then times
// `calls` sequential GetCalibration calls after 1 000 warm-up calls, half by alias and half by
// version number, alternately, and prints p50 / p99 / max of each.
void print_get_calibration_latency(Client& client, std::size_t calls);

}  // namespace clearcert::calibration::bench
