#include "metrics.hpp"

#include <prometheus/metric_family.h>
#include <spdlog/spdlog.h>

#include <limits>
#include <stdexcept>

namespace clearcert::evaluator {
namespace {

constexpr const char* kStatusNames[EvaluatorMetrics::kStatuses] = {
    "certified",         "not_certified", "no_calibration",
    "stale_calibration", "invalid_query", "internal_error"};

std::size_t status_index(const v2::Certificate& c) {
  switch (c.status()) {
    case v2::OK:
      return c.certified() ? 0 : 1;
    case v2::NO_CALIBRATION:
      return 2;
    case v2::STALE_CALIBRATION:
      return 3;
    case v2::INVALID_QUERY:
      return 4;
    case v2::INTERNAL_ERROR:
      break;
  }
  return 5;
}

double now_unix_seconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

prometheus::MetricFamily family(const char* name, const char* help, prometheus::MetricType type) {
  prometheus::MetricFamily f;
  f.name = name;
  f.help = help;
  f.type = type;
  return f;
}

prometheus::ClientMetric value(double v, prometheus::MetricType type,
                               std::vector<prometheus::ClientMetric::Label> labels = {}) {
  prometheus::ClientMetric m;
  m.label = std::move(labels);
  if (type == prometheus::MetricType::Counter) {
    m.counter.value = v;
  } else {
    m.gauge.value = v;
  }
  return m;
}

}  // namespace

// Builds the exposition on each scrape: the atomics, then the service's snapshot.
class EvaluatorMetrics::Collector : public prometheus::Collectable {
 public:
  Collector(const EvaluatorMetrics& m, std::function<MetricsSnapshot()> snapshot)
      : m_(m), snapshot_(std::move(snapshot)) {}

  std::vector<prometheus::MetricFamily> Collect() const override {
    using prometheus::MetricType;
    std::vector<prometheus::MetricFamily> out;
    const MetricsSnapshot s = snapshot_();
    const auto add = [&out](const char* name, const char* help, MetricType type, double v) {
      out.push_back(family(name, help, type));
      out.back().metric.push_back(value(v, type));
    };
    const auto counter = [&add](const char* name, const char* help, std::uint64_t v) {
      add(name, help, MetricType::Counter, static_cast<double>(v));
    };
    add("clearcert_evaluator_ready",
        "1 when the evaluator is up, has its DDS entities and a usable calibration for every "
        "pipeline it serves (and serves at least one), else 0",
        MetricType::Gauge, s.ready ? 1 : 0);
    counter("clearcert_queries_total", "PlanningQuery messages received", s.queries);
    counter("clearcert_queries_rejected_total", "Queries answered INVALID_QUERY",
            s.invalid_queries);

    prometheus::MetricFamily certs =
        family("clearcert_certificates_total",
               "Certificates published, by pipeline statistic and status", MetricType::Counter);
    for (std::size_t i = 0; i < m_.certificates_.size(); ++i) {
      const std::string& statistic = i < m_.statistics_.size() ? m_.statistics_[i] : kOther;
      for (std::size_t k = 0; k < kStatuses; ++k) {
        certs.metric.push_back(value(static_cast<double>(m_.certificates_[i][k].load(kRelaxed)),
                                     MetricType::Counter,
                                     {{"statistic", statistic}, {"status", kStatusNames[k]}}));
      }
    }
    out.push_back(std::move(certs));

    prometheus::MetricFamily compute =
        family("clearcert_query_compute_seconds",
               "Time from a query's arrival to its certificates (validation and certify_query)",
               MetricType::Histogram);
    prometheus::ClientMetric h;
    std::uint64_t cumulative = 0;
    for (std::size_t b = 0; b < m_.compute_buckets_.size(); ++b) {
      cumulative += m_.compute_buckets_[b].load(kRelaxed);
      h.histogram.bucket.push_back({cumulative, b < kComputeBuckets.size()
                                                    ? kComputeBuckets[b]
                                                    : std::numeric_limits<double>::infinity()});
    }
    h.histogram.sample_count = cumulative;
    h.histogram.sample_sum = static_cast<double>(m_.compute_sum_ns_.load(kRelaxed)) * 1e-9;
    compute.metric.push_back(std::move(h));
    out.push_back(std::move(compute));

    prometheus::MetricFamily version =
        family("clearcert_calibration_version",
               "Calibration version in use per pipeline (0: none yet)", MetricType::Gauge);
    prometheus::MetricFamily age =
        family("clearcert_calibration_age_seconds",
               "Seconds since the pipeline's calibration version was frozen", MetricType::Gauge);
    prometheus::MetricFamily usable = family(
        "clearcert_calibration_usable",
        "1 when the pipeline's certificates would apply its q-hat (not NO/STALE_CALIBRATION)",
        MetricType::Gauge);
    const double now = now_unix_seconds();
    for (const auto& p : s.pipelines) {
      std::vector<prometheus::ClientMetric::Label> labels{{"fingerprint", p.fingerprint},
                                                          {"statistic", p.statistic}};
      version.metric.push_back(value(static_cast<double>(p.version), MetricType::Gauge, labels));
      usable.metric.push_back(value(p.usable ? 1 : 0, MetricType::Gauge, labels));
      if (p.version != 0 && p.created_at_unix_ms > 0) {
        age.metric.push_back(value(now - static_cast<double>(p.created_at_unix_ms) * 1e-3,
                                   MetricType::Gauge, std::move(labels)));
      }
    }
    out.push_back(std::move(version));
    out.push_back(std::move(age));
    out.push_back(std::move(usable));

    counter("clearcert_outcomes_total", "Outcome messages received", s.outcomes);
    counter("clearcert_outcomes_unmatched_total",
            "Outcomes with no pending query (expired, evicted or never seen)",
            s.unmatched_outcomes);
    counter("clearcert_outcomes_invalid_total", "Outcomes rejected as invalid", s.invalid_outcomes);
    counter("clearcert_pending_windows_expired_total",
            "Windows whose outcome did not come within pending.ttl_seconds", s.pending_expired);
    counter("clearcert_pending_windows_evicted_total",
            "Windows evicted because pending.capacity was full", s.pending_evicted);
    counter("clearcert_residuals_spooled_total", "Residuals written to the local spool",
            s.residuals_spooled);
    counter("clearcert_residuals_shipped_total",
            "Residuals acknowledged by the calibration service", s.residuals_shipped);
    counter("clearcert_shipping_errors_total", "Failed SubmitResiduals shipments (each is retried)",
            s.ship_failures);
    if (s.spool_unshipped) {
      add("clearcert_spool_unshipped", "Residuals in the spool not shipped yet", MetricType::Gauge,
          static_cast<double>(*s.spool_unshipped));
    }
    if (s.spool_oldest_unshipped_age_seconds) {
      add("clearcert_spool_oldest_unshipped_age_seconds",
          "Time since the oldest residual still waiting in the spool was spooled (0: none waits)",
          MetricType::Gauge, *s.spool_oldest_unshipped_age_seconds);
    }
    counter("clearcert_dds_query_deadline_misses_total",
            "Query deadline misses reported by DDS (a planner stopped querying)",
            m_.deadline_misses_.load(kRelaxed));
    counter("clearcert_dds_planners_lost_total",
            "Planner writers that lost liveliness (their participant vanished)",
            m_.liveliness_lost_.load(kRelaxed));
    return out;
  }

  static inline const std::string kOther = "other";

 private:
  const EvaluatorMetrics& m_;
  std::function<MetricsSnapshot()> snapshot_;
};

EvaluatorMetrics::EvaluatorMetrics(std::vector<std::string> statistics)
    : statistics_(std::move(statistics)), certificates_(statistics_.size() + 1) {
  for (auto& row : certificates_)
    for (auto& c : row) c.store(0, kRelaxed);
}

EvaluatorMetrics::~EvaluatorMetrics() { stop(); }

int EvaluatorMetrics::serve(const std::string& listen, std::function<MetricsSnapshot()> snapshot) {
  collector_ = std::make_shared<Collector>(*this, std::move(snapshot));
  try {
    exposer_ = std::make_unique<prometheus::Exposer>(listen, /*num_threads=*/1);
  } catch (const std::exception& e) {
    throw std::runtime_error("metrics: cannot listen on " + listen + ": " + e.what());
  }
  exposer_->RegisterCollectable(collector_);
  const std::vector<int> ports = exposer_->GetListeningPorts();
  port_ = ports.empty() ? 0 : ports.front();
  spdlog::info("metrics: serving http://{}/metrics (port {})", listen, port_);
  return port_;
}

void EvaluatorMetrics::stop() { exposer_.reset(); }

void EvaluatorMetrics::query_answered(std::span<const v2::Certificate> certificates,
                                      std::chrono::nanoseconds compute) {
  for (const v2::Certificate& c : certificates) {
    std::size_t i = 0;
    while (i < statistics_.size() && statistics_[i] != c.statistic()) ++i;
    certificates_[i][status_index(c)].fetch_add(1, kRelaxed);
  }
  const double seconds = static_cast<double>(compute.count()) * 1e-9;
  std::size_t b = 0;
  while (b < kComputeBuckets.size() && seconds > kComputeBuckets[b]) ++b;
  compute_buckets_[b].fetch_add(1, kRelaxed);
  compute_sum_ns_.fetch_add(static_cast<std::uint64_t>(compute.count()), kRelaxed);
}

}  // namespace clearcert::evaluator
