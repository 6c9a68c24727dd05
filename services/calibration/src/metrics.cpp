#include "metrics.hpp"

#include <spdlog/spdlog.h>

#include <charconv>
#include <cstring>
#include <stdexcept>

namespace clearcert::calibration {
namespace {

constexpr const char* kMethodNames[] = {
    "SubmitResiduals", "FreezeVersion", "GetCalibration", "ListVersions", "SetAlias",
    "WatchCalibration", "EvaluateVersion", "GetMonitor", "WatchMonitor", "other"};

// grpc::StatusCode names, as grpc_cli and the clients print them.
constexpr const char* kCodeNames[] = {
    "OK",        "CANCELLED",      "UNKNOWN",           "INVALID_ARGUMENT",   "DEADLINE_EXCEEDED",
    "NOT_FOUND", "ALREADY_EXISTS", "PERMISSION_DENIED", "RESOURCE_EXHAUSTED", "FAILED_PRECONDITION",
    "ABORTED",   "OUT_OF_RANGE",   "UNIMPLEMENTED",     "INTERNAL",           "UNAVAILABLE",
    "DATA_LOSS", "UNAUTHENTICATED"};

double seconds(std::chrono::steady_clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

}  // namespace

CalibrationMetrics::CalibrationMetrics()
    : registry_(std::make_shared<prometheus::Registry>()),
      rpc_family_(prometheus::BuildHistogram()
                      .Name("clearcert_calibration_rpc_seconds")
                      .Help("Time to serve an RPC (a WatchCalibration: the stream's lifetime), by "
                            "method and gRPC status code")
                      .Register(*registry_)),
      residuals_stored_(prometheus::BuildCounter()
                            .Name("clearcert_calibration_residuals_stored_total")
                            .Help("Residual records stored by SubmitResiduals")
                            .Register(*registry_)
                            .Add({})),
      residual_duplicates_(prometheus::BuildCounter()
                               .Name("clearcert_calibration_residual_duplicates_total")
                               .Help("Submitted records already stored (ignored, idempotent retry)")
                               .Register(*registry_)
                               .Add({})),
      versions_frozen_(prometheus::BuildCounter()
                           .Name("clearcert_calibration_versions_frozen_total")
                           .Help("Calibration versions frozen by FreezeVersion on this replica")
                           .Register(*registry_)
                           .Add({})),
      aliases_set_(prometheus::BuildCounter()
                       .Name("clearcert_calibration_aliases_set_total")
                       .Help("SetAlias calls that moved an alias on this replica")
                       .Register(*registry_)
                       .Add({})),
      watch_streams_(prometheus::BuildGauge()
                         .Name("clearcert_calibration_watch_streams")
                         .Help("Open WatchCalibration streams")
                         .Register(*registry_)
                         .Add({})),
      store_up_(
          prometheus::BuildGauge()
              .Name("clearcert_calibration_store_up")
              .Help("1 while the store answers the health probe (gRPC health SERVING), else 0")
              .Register(*registry_)
              .Add({})),
      store_probe_seconds_(prometheus::BuildGauge()
                               .Name("clearcert_calibration_store_probe_seconds")
                               .Help("Duration of the last store health probe (every 500 ms)")
                               .Register(*registry_)
                               .Add({})),
      versions_(prometheus::BuildGauge()
                    .Name("clearcert_calibration_versions")
                    .Help("Calibration versions of each fingerprint (the highest version number)")
                    .Register(*registry_)),
      database_bytes_(prometheus::BuildGauge()
                          .Name("clearcert_calibration_database_bytes")
                          .Help("Size of the store on disk (SQLite: file and WAL; PostgreSQL: "
                                "pg_database_size)")
                          .Register(*registry_)
                          .Add({})),
      coverage_alarm_(prometheus::BuildGauge()
                          .Name("clearcert_coverage_alarm")
                          .Help("1 once the coverage monitor's test martingale reached 1/delta "
                                "for the version the alias points to, else 0")
                          .Register(*registry_)),
      monitor_martingale_(prometheus::BuildGauge()
                              .Name("clearcert_monitor_martingale")
                              .Help("The coverage monitor's conformal test martingale M_n")
                              .Register(*registry_)),
      monitor_units_(prometheus::BuildGauge()
                         .Name("clearcert_monitor_units")
                         .Help("Sessions the coverage monitor took for the alias's version")
                         .Register(*registry_)),
      monitor_version_(prometheus::BuildGauge()
                           .Name("clearcert_monitor_version")
                           .Help("The version the monitored alias points to")
                           .Register(*registry_)),
      monitor_coverage_(prometheus::BuildGauge()
                            .Name("clearcert_monitor_coverage")
                            .Help("Exact coverage of the alias's version on the sessions after "
                                  "its freeze, by eta")
                            .Register(*registry_)) {
  for (auto& row : rpc_)
    for (auto& h : row) h.store(nullptr, std::memory_order_relaxed);
}

CalibrationMetrics::~CalibrationMetrics() = default;

int CalibrationMetrics::serve(const std::string& listen) {
  try {
    exposer_ = std::make_unique<prometheus::Exposer>(listen, /*num_threads=*/1);
  } catch (const std::exception& e) {
    throw std::runtime_error("metrics: cannot listen on " + listen + ": " + e.what());
  }
  exposer_->RegisterCollectable(registry_);
  const std::vector<int> ports = exposer_->GetListeningPorts();
  port_ = ports.empty() ? 0 : ports.front();
  // The URL with the port bound, not the configured one (port 0: ephemeral).
  const std::string host = listen.substr(0, listen.rfind(':'));
  spdlog::info("metrics: serving http://{}:{}/metrics", host, port_);
  return port_;
}

void CalibrationMetrics::rpc_done(const char* method, int grpc_code,
                                  std::chrono::steady_clock::duration elapsed) {
  std::size_t m = 0;
  while (m + 1 < kMethods && std::strcmp(kMethodNames[m], method) != 0) ++m;
  const std::size_t c = grpc_code >= 0 && grpc_code < static_cast<int>(kCodes)
                            ? static_cast<std::size_t>(grpc_code)
                            : 2;  // UNKNOWN
  prometheus::Histogram* h = rpc_[m][c].load(std::memory_order_acquire);
  if (h == nullptr) {
    std::lock_guard lock(rpc_mutex_);
    h = rpc_[m][c].load(std::memory_order_relaxed);
    if (h == nullptr) {
      // 100 µs .. 10 s: a GetCalibration from the cache to a large FreezeVersion.
      h = &rpc_family_.Add(
          {{"method", kMethodNames[m]}, {"code", kCodeNames[c]}},
          prometheus::Histogram::BucketBoundaries{0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005,
                                                  0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 10});
      rpc_[m][c].store(h, std::memory_order_release);
    }
  }
  h->Observe(seconds(elapsed));
}

void CalibrationMetrics::store_stats(const StoreStats& stats) {
  for (const auto& [fingerprint, versions] : stats.versions) {
    versions_.Add({{"fingerprint", fingerprint}}).Set(static_cast<double>(versions));
  }
  if (stats.bytes) database_bytes_.Set(static_cast<double>(*stats.bytes));
}

void CalibrationMetrics::monitor_updated(const MonitorReport& r) {
  const prometheus::Labels labels{{"fingerprint", r.fingerprint}, {"alias", r.alias}};
  coverage_alarm_.Add(labels).Set(r.alarm ? 1 : 0);
  monitor_martingale_.Add(labels).Set(r.martingale);
  monitor_units_.Add(labels).Set(static_cast<double>(r.units));
  monitor_version_.Add(labels).Set(static_cast<double>(r.version));
  std::map<std::string, prometheus::Gauge*>& series = coverage_by_eta_[{r.fingerprint, r.alias}];
  std::map<std::string, prometheus::Gauge*> now;
  for (const MonitorEtaReport& e : r.etas) {
    // Shortest round-trip form: "%g" gave 0.1 and 0.1000001 one series.
    char eta[32];
    const std::string label(eta, std::to_chars(eta, eta + sizeof eta, e.eta).ptr);
    prometheus::Labels by_eta = labels;
    by_eta.emplace("eta", label);
    prometheus::Gauge& g = monitor_coverage_.Add(by_eta);
    g.Set(e.coverage.value);
    now.emplace(label, &g);
  }
  for (const auto& [label, gauge] : series) {
    if (!now.contains(label)) monitor_coverage_.Remove(gauge);
  }
  series = std::move(now);
}

void CalibrationMetrics::store_probed(bool available, std::chrono::steady_clock::duration elapsed) {
  store_up_.Set(available ? 1 : 0);
  store_probe_seconds_.Set(seconds(elapsed));
}

}  // namespace clearcert::calibration
