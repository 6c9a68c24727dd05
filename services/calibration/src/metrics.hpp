// The calibration service's Prometheus metrics (docs/calibration-service.md, "Metrics"). One
// Registry per server; every counter the service touches on a call is resolved once, so a call
// costs a few atomic adds (an RPC's {method, code} child is created on its first use, under a
// mutex, then read through an atomic pointer). serve() exposes the registry over HTTP
// (prometheus-cpp's Exposer) at /metrics; it is optional, the metrics exist either way.
#pragma once

#include <prometheus/counter.h>
#include <prometheus/exposer.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <array>
#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

#include "clearcert/calibration/store.hpp"
#include "clearcert/calibration/types.hpp"

namespace clearcert::calibration {

class CalibrationMetrics {
 public:
  CalibrationMetrics();
  ~CalibrationMetrics();

  // Serves /metrics on `listen` (HOST:PORT, port 0: ephemeral); throws std::runtime_error when
  // the address cannot be bound. Returns the bound port.
  int serve(const std::string& listen);
  int port() const { return port_; }

  // `method` is one of the service's RPC names (unknown ones count as "other").
  void rpc_done(const char* method, int grpc_code, std::chrono::steady_clock::duration elapsed);
  void residuals_submitted(std::uint64_t stored, std::uint64_t duplicates) {
    residuals_stored_.Increment(static_cast<double>(stored));
    residual_duplicates_.Increment(static_cast<double>(duplicates));
  }
  void version_frozen() { versions_frozen_.Increment(); }
  void alias_set() { aliases_set_.Increment(); }
  void store_probed(bool available, std::chrono::steady_clock::duration elapsed);
  void store_stats(const StoreStats& stats);
  // The coverage monitor's state of one (fingerprint, alias), after a pass.
  void monitor_updated(const MonitorReport& report);

  // Open WatchCalibration streams: each accepted one, from its start until its end.
  void watch_stream_opened() { watch_streams_.Increment(); }
  void watch_stream_closed() { watch_streams_.Decrement(); }

 private:
  static constexpr std::size_t kMethods = 10;  // 9 RPCs and "other"
  static constexpr std::size_t kCodes = 17;    // grpc::StatusCode 0..16

  std::shared_ptr<prometheus::Registry> registry_;
  prometheus::Family<prometheus::Histogram>& rpc_family_;
  std::mutex rpc_mutex_;  // creating a {method, code} child
  std::array<std::array<std::atomic<prometheus::Histogram*>, kCodes>, kMethods> rpc_{};
  prometheus::Counter& residuals_stored_;
  prometheus::Counter& residual_duplicates_;
  prometheus::Counter& versions_frozen_;
  prometheus::Counter& aliases_set_;
  prometheus::Gauge& watch_streams_;
  prometheus::Gauge& store_up_;
  prometheus::Gauge& store_probe_seconds_;
  prometheus::Family<prometheus::Gauge>& versions_;
  prometheus::Gauge& database_bytes_;
  prometheus::Family<prometheus::Gauge>& coverage_alarm_;
  prometheus::Family<prometheus::Gauge>& monitor_martingale_;
  prometheus::Family<prometheus::Gauge>& monitor_units_;
  prometheus::Family<prometheus::Gauge>& monitor_version_;
  prometheus::Family<prometheus::Gauge>& monitor_coverage_;
  // The coverage series of each monitored (fingerprint, alias), by η label: those of an η the
  // alias's new version lacks are removed rather than left at their last value.
  std::map<std::pair<std::string, std::string>, std::map<std::string, prometheus::Gauge*>>
      coverage_by_eta_;
  std::unique_ptr<prometheus::Exposer> exposer_;
  int port_ = 0;
};

}  // namespace clearcert::calibration
