// The evaluator's Prometheus metrics (docs/evaluator.md, "Metrics"). The query path only adds
// to relaxed atomics resolved at start-up — no lock, no allocation, no label lookup beyond
// comparing the certificate's statistic with the few configured names — and everything else
// (calibration per pipeline, spool, shipping, readiness) is read from the service when
// Prometheus scrapes, through `Snapshot`. serve() exposes /metrics over HTTP with
// prometheus-cpp's Exposer; without it the counters still count, at no measurable cost.
#pragma once

#include <prometheus/collectable.h>
#include <prometheus/exposer.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "clearcert/v2/certificate.h"

namespace clearcert::evaluator {

// What the service reports at scrape time.
struct MetricsSnapshot {
  struct Pipeline {
    std::string fingerprint;
    std::string statistic;
    std::uint64_t version = 0;            // 0: none yet
    std::int64_t created_at_unix_ms = 0;  // of `version`
    bool usable = false;                  // its certificates would be OK (not NO/STALE)
  };
  bool ready = false;
  std::vector<Pipeline> pipelines;
  std::uint64_t queries = 0, invalid_queries = 0;
  std::uint64_t outcomes = 0, unmatched_outcomes = 0, invalid_outcomes = 0;
  std::uint64_t residuals_spooled = 0, residuals_shipped = 0, ship_failures = 0;
  std::uint64_t pending_expired = 0, pending_evicted = 0;
  std::optional<std::uint64_t> spool_unshipped;  // nullopt: the spool could not be read
  // now − when the oldest unshipped residual was spooled; 0 when none waits.
  std::optional<double> spool_oldest_unshipped_age_seconds;
};

class EvaluatorMetrics {
 public:
  // `statistics`: the configured statistic names (certificates of others count as "other").
  explicit EvaluatorMetrics(std::vector<std::string> statistics);
  ~EvaluatorMetrics();
  EvaluatorMetrics(const EvaluatorMetrics&) = delete;
  EvaluatorMetrics& operator=(const EvaluatorMetrics&) = delete;

  // Serves /metrics on `listen` (HOST:PORT, port 0: ephemeral); `snapshot` is called on every
  // scrape, from the exposer's thread. Throws std::runtime_error when it cannot bind; returns
  // the bound port.
  int serve(const std::string& listen, std::function<MetricsSnapshot()> snapshot);
  int port() const { return port_; }
  // Stops serving (before what `snapshot` reads goes away). Idempotent.
  void stop();

  // One answered query: its certificates and the time to compute them.
  void query_answered(std::span<const v2::Certificate> certificates,
                      std::chrono::nanoseconds compute);
  void deadline_missed(std::uint64_t n) { deadline_misses_.fetch_add(n, kRelaxed); }
  void liveliness_lost(std::uint64_t n) { liveliness_lost_.fetch_add(n, kRelaxed); }

  // For the tests and the collector: the bucket upper bounds of the compute histogram.
  static constexpr std::array<double, 12> kComputeBuckets{
      50e-6, 100e-6, 250e-6, 500e-6, 1e-3, 2.5e-3, 5e-3, 10e-3, 25e-3, 50e-3, 100e-3, 1.0};
  // certified, not_certified, then the non-OK statuses in the IDL's order.
  static constexpr std::size_t kStatuses = 6;

  class Collector;

 private:
  static constexpr auto kRelaxed = std::memory_order_relaxed;

  std::vector<std::string> statistics_;
  // [statistic index (the last is "other")][status]
  std::vector<std::array<std::atomic<std::uint64_t>, kStatuses>> certificates_;
  std::array<std::atomic<std::uint64_t>, kComputeBuckets.size() + 1> compute_buckets_{};
  std::atomic<std::uint64_t> compute_sum_ns_{0};
  std::atomic<std::uint64_t> deadline_misses_{0}, liveliness_lost_{0};
  std::shared_ptr<Collector> collector_;
  std::unique_ptr<prometheus::Exposer> exposer_;
  int port_ = 0;
};

}  // namespace clearcert::evaluator
