#include "bench_support.hpp"

#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>

namespace clearcert::calibration::bench {

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

double minor_faults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_minflt);
}

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

std::vector<ResidualRecord> make_records(std::size_t first_session, std::size_t sessions,
                                         std::size_t windows, const std::string& fingerprint,
                                         bool ascending_names) {
  std::vector<ResidualRecord> out;
  out.reserve(sessions * windows);
  for (std::size_t s = first_session; s < first_session + sessions; ++s) {
    std::string session = "DR_USA_Roundabout_FT/vehicle_tracks_";
    if (ascending_names) {
      char number[16];
      std::snprintf(number, sizeof number, "%07zu", s);
      session.append("0.csv.gz#").append(number);
    } else {
      session.append(std::to_string(s % 100)).append(".csv.gz#").append(std::to_string(s));
    }
    for (std::size_t w = 0; w < windows; ++w) {
      const double x = static_cast<double>((s * 7919 + w * 104729) % 10007) / 10007.0;
      out.push_back({fingerprint, "cvar0.30", "vehicle-" + std::to_string(s % 32), session,
                     static_cast<std::uint32_t>(w), 1.0 + x, 1.5 - x, 1.6 - x,
                     1.7e9 + static_cast<double>(s), "DR_USA_Roundabout_FT", "Berkeley"});
    }
  }
  return out;
}

std::vector<ResidualRecord> ingest_records(std::size_t rows, const SessionShape& shape,
                                           const std::string& fingerprint, std::size_t batch) {
  const std::size_t windows_per_session = shape.windows;
  const std::size_t sessions = std::max<std::size_t>(1, rows / windows_per_session);
  std::vector<ResidualRecord> by_session =
      make_records(0, sessions, windows_per_session, fingerprint, shape.ascending_names);
  if (windows_per_session <= batch) return by_session;
  std::vector<ResidualRecord> out;
  out.reserve(by_session.size());
  for (std::size_t first = 0; first < windows_per_session; first += batch) {
    const std::size_t last = std::min(windows_per_session, first + batch);
    for (std::size_t s = 0; s < sessions; ++s) {
      for (std::size_t w = first; w < last; ++w)
        out.push_back(std::move(by_session[s * windows_per_session + w]));
    }
  }
  return out;
}

void add_session_shape_options(CLI::App& app, SessionShape& shape) {
  app.add_option("--windows-per-session", shape.windows,
                 "windows per ingested session: 10 as in a recorded replay; above 1 000 as a "
                 "vehicle ships them, each session in ascending 1 000-window batches")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_flag("--ascending-names", shape.ascending_names,
               "ingested sessions named in ascending order (by default their names begin with "
               "one of 100 track files, so each new session lands at its own place in the "
               "stores' name index)");
}

ServerConfig server_config(const std::string& database) {
  ServerConfig c;
  c.listen = "127.0.0.1:0";
  c.database = database;
  c.insecure = true;
  c.tokens = {{"bench", Role::kOperator, token_hash("bench-token")}};
  c.max_message_bytes = 64u << 20;
  c.max_batch_records = 10'000;
  c.log_level = "warn";
  return c;
}

Client client_of(int port) {
  ConnectOptions o;
  o.address = "127.0.0.1:" + std::to_string(port);
  o.insecure = true;
  o.token = "bench-token";
  o.deadline = std::chrono::seconds(120);
  return Client::connect(o);
}

void print_get_calibration_latency(Client& client, std::size_t calls) {
  const std::string fingerprint = "a7f3dab546d09f99";
  client.submit_residuals(make_records(0, 1000, 1, fingerprint));
  client.freeze_version({fingerprint, "cvar0.30", {0.1, 0.05}, AllSessions{}, ""});
  client.set_alias(fingerprint, "production", 1);
  // Alternately by alias (the store reads the alias's target) and by version number (served
  // from the replica's cache of immutable versions, no database read), so that both see the
  // same moments of this machine.
  std::vector<double> by_alias, by_version;
  by_alias.reserve(calls);
  by_version.reserve(calls);
  for (std::size_t i = 0; i < calls + 1000; ++i) {
    const bool alias = i % 2 == 0;
    const auto t = Clock::now();
    if (alias) {
      client.get_calibration(fingerprint, "cvar0.30", 0.1, AliasName{"production"});
    } else {
      client.get_calibration(fingerprint, "cvar0.30", 0.1, std::uint64_t{1});
    }
    if (i < 1000) continue;  // the first 1000 warm up
    (alias ? by_alias : by_version).push_back(seconds_since(t) * 1e6);
  }
  const auto print = [](const char* ref, std::vector<double>& us) {
    std::sort(us.begin(), us.end());
    std::printf(
        "GetCalibration (%s, loopback, sequential, %zu calls): p50 %.0f us | p99 %.0f us | max "
        "%.0f us\n",
        ref, us.size(), us[us.size() / 2], us[us.size() * 99 / 100], us.back());
  };
  print("alias", by_alias);
  print("version number, cached", by_version);
}

}  // namespace clearcert::calibration::bench
