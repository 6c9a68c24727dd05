#include "clearcert/evaluator/service.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fstream>
#include <sstream>

#include "clearcert/calibration/client.hpp"
#include "clearcert/error.hpp"
#include "clearcert/evaluator/certifier.hpp"
#include "clearcert/evaluator/dds.hpp"
#include "clearcert/evaluator/messages.hpp"
#include "clearcert/evaluator/pending_windows.hpp"
#include "clearcert/evaluator/shipper.hpp"
#include "clearcert/evaluator/spool.hpp"
#include "clearcert/evaluator/watcher.hpp"
#include "clearcert/v2/residual.h"
#include "metrics.hpp"

namespace clearcert::evaluator {
namespace dds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + p.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

calibration::ResidualRecord to_record(const ResidualRow& r) {
  calibration::ResidualRecord out;
  out.fingerprint = r.fingerprint;
  out.statistic = r.statistic;
  out.vehicle = r.vehicle;
  out.session = r.session;
  out.window = r.window;
  out.plan_time_margin = r.plan_time_margin;
  out.realized_certified_margin = r.realized_certified_margin;
  out.realized_distance = r.realized_distance;
  out.plan_time = r.plan_time;
  out.site = r.site;
  return out;
}

v2::ResidualReport to_report(const ResidualRow& r) {
  v2::ResidualReport out;
  out.vehicle_id(r.vehicle);
  out.planner_fingerprint(r.planner);
  out.session_id(r.session);
  out.window_id(r.window);
  out.site(r.site);
  out.statistic(r.statistic);
  out.fingerprint(r.fingerprint);
  out.selected_index(r.selected);
  out.plan_time(r.plan_time);
  out.plan_time_margin(r.plan_time_margin);
  out.realized_certified_margin(r.realized_certified_margin);
  out.realized_signed_distance(r.realized_distance);
  out.residual(r.residual);
  return out;
}

// The DDS endpoints take their QoS from the profiles in config.dds.qos_file.
template <typename Make>
auto with_profile_of_qos_file(Make make) {
  try {
    return make();
  } catch (const InvalidArgument& e) {
    throw InvalidArgument("config.dds.qos_file", e.reason());
  }
}

// An unusable path is a configuration error, named as such rather than by the filesystem.
ResidualSpool open_spool(const std::filesystem::path& path) {
  try {
    return ResidualSpool(path);
  } catch (const std::exception& e) {
    throw InvalidArgument("config.spool.path", e.what());
  }
}

}  // namespace

struct EvaluatorService::Impl : dds::DataReaderListener {
  EvaluatorConfig config;
  PlannerRegistry planners;
  CalibrationState calibration_state;
  PendingWindows pending;
  ResidualSpool spool;
  std::optional<calibration::Client> client;
  std::unique_ptr<CalibrationWatcher> watcher;
  std::unique_ptr<ResidualShipper> shipper;
  std::unique_ptr<DdsParticipant> participant;
  dds::DataReader* query_reader = nullptr;
  dds::DataReader* outcome_reader = nullptr;
  dds::DataWriter* certificate_writer = nullptr;
  dds::DataWriter* residual_writer = nullptr;

  std::mutex identities_mutex;                       // serving an identity and releasing idle ones
  std::atomic<std::uint64_t> refused_identities{0};  // queries of identities not served
  // Ready once: an evaluator whose identities were all released for idleness (a parked vehicle)
  // is as ready as before, not failing.
  mutable std::atomic<bool> been_ready{false};

  std::mutex outcome_mutex;
  std::condition_variable outcome_wake;
  std::deque<v2::Outcome> outcomes;
  bool stop = false;
  std::thread outcome_worker;

  mutable std::mutex stats_mutex;
  ServiceStats counters;
  std::atomic<bool> started{false};  // every DDS entity exists
  // Last: destroyed first, so no scrape reads a member being destroyed.
  EvaluatorMetrics metrics{statistic_names(config.pipeline.statistics)};

  static std::vector<std::string> statistic_names(const std::vector<Statistic>& statistics) {
    std::vector<std::string> out;
    for (const auto& s : statistics) out.push_back(statistic_name(s));
    return out;
  }

  // A configuration made in code is checked as a loaded one is: the durations below are only
  // defined for validated values.
  static const EvaluatorConfig& validated(const EvaluatorConfig& c) {
    validate(c);
    return c;
  }

  explicit Impl(const EvaluatorConfig& c)
      : config(validated(c)),
        planners(c.pipeline, c.planners, c.limits.max_planners,
                 to_duration<Clock::duration>(c.limits.planner_idle_seconds)),
        calibration_state({}, to_duration<Clock::duration>(c.calibration.stale_after_seconds),
                          c.calibration.eta),
        pending(c.pending.capacity, to_duration<Clock::duration>(c.pending.ttl_seconds)),
        spool(open_spool(c.spool.path)) {
    if (config.calibration.enabled) {
      calibration::ConnectOptions o;
      o.address = config.calibration.address;
      o.address_option = "config.calibration.address";
      o.insecure = config.calibration.insecure;
      if (!config.calibration.root_certificate.empty()) {
        o.root_certificate_pem = read_file(config.calibration.root_certificate);
      }
      o.token = config.calibration.token;
      client.emplace(calibration::Client::connect(o));
      watcher = std::make_unique<CalibrationWatcher>(
          *client, calibration_state, std::map<std::string, std::string>{},
          config.calibration.alias, config.calibration.eta,
          to_duration<std::chrono::milliseconds>(config.calibration.reconnect_seconds));
    } else {
      calibration_state.disable();
      spdlog::warn(
          "calibration: disabled (calibration.enabled: false): every certificate is "
          "NO_CALIBRATION, and outcomes are counted but no residual is computed or spooled");
    }
    // The configured planners are watched from the start: their first query can be certified.
    for (const auto& planner : config.planners) serve(planner);
    if (config.planners.empty()) {
      spdlog::info("planners: any identity is served (up to {}), each watched from its first query",
                   config.limits.max_planners);
    }
    participant = std::make_unique<DdsParticipant>(config.dds, "clearcert-evaluator");
    participant->register_clearcert_topics();
    certificate_writer =
        with_profile_of_qos_file([&] { return participant->writer("certificate"); });
    residual_writer = with_profile_of_qos_file([&] { return participant->writer("residual"); });
    if (client) {
      shipper = std::make_unique<ResidualShipper>(
          spool,
          [this](std::span<const ResidualRow> rows) {
            std::vector<calibration::ResidualRecord> records;
            records.reserve(rows.size());
            for (const auto& r : rows) records.push_back(to_record(r));
            client->submit_residuals(records);
          },
          [](const std::exception& e) {
            const auto* rpc = dynamic_cast<const calibration::RpcError*>(&e);
            return rpc != nullptr && rpc->code() == calibration::StatusCode::kInvalidArgument;
          },
          [this](std::span<const ResidualRow> rows) {
            for (const auto& r : rows) {
              v2::ResidualReport report = to_report(r);
              residual_writer->write(&report);
            }
          },
          config.spool.batch_size,
          to_duration<std::chrono::milliseconds>(config.spool.retry_seconds),
          config.spool.keep_shipped,
          to_duration<std::chrono::milliseconds>(config.spool.linger_seconds));
    }
    if (!config.metrics_listen.empty()) {
      metrics.serve(config.metrics_listen, [this] { return snapshot(); });
    }
    query_reader = with_profile_of_qos_file([&] { return participant->reader("query", this); });
    outcome_reader = with_profile_of_qos_file([&] { return participant->reader("outcome", this); });
    outcome_worker = std::thread([this] { run_outcomes(); });
    started = query_reader && outcome_reader && certificate_writer && residual_writer;
  }

  ~Impl() override {
    metrics.stop();
    stop_intake();
    shipper.reset();
    watcher.reset();
    participant.reset();
  }

  // Readers first (no more callbacks), then the worker they feed; the writers stay for the
  // shipper's reports.
  void stop_intake() {
    started = false;  // not ready any more
    if (participant) {
      participant->remove_reader(query_reader);
      participant->remove_reader(outcome_reader);
      query_reader = outcome_reader = nullptr;
    }
    {
      std::lock_guard lock(outcome_mutex);
      stop = true;
    }
    outcome_wake.notify_all();
    if (outcome_worker.joinable()) outcome_worker.join();
  }

  void on_data_available(dds::DataReader* reader) override {
    dds::SampleInfo info;
    if (reads_topic(reader, kQueryTopic)) {
      v2::PlanningQuery query;
      while (reader->take_next_sample(&query, &info) == ReturnCode_t::RETCODE_OK) {
        if (info.valid_data) handle_query(query);
      }
    } else if (reads_topic(reader, kOutcomeTopic)) {
      v2::Outcome outcome;
      while (reader->take_next_sample(&outcome, &info) == ReturnCode_t::RETCODE_OK) {
        if (!info.valid_data) continue;
        {
          std::lock_guard lock(outcome_mutex);
          outcomes.push_back(std::move(outcome));
        }
        outcome_wake.notify_one();
        outcome = v2::Outcome();
      }
    }
  }

  // The QoS of deploy/qos/clearcert.xml made visible: a planner that stops querying (deadline)
  // or whose participant vanished (liveliness) is logged; nothing else changes — certificates
  // are only ever answers to queries.
  void on_requested_deadline_missed(
      dds::DataReader* reader,
      const eprosima::fastrtps::RequestedDeadlineMissedStatus& status) override {
    const auto total = static_cast<std::uint64_t>(status.total_count);
    if (reads_topic(reader, kQueryTopic) && status.total_count_change > 0) {
      metrics.deadline_missed(static_cast<std::uint64_t>(status.total_count_change));
    }
    if (reads_topic(reader, kQueryTopic) && status.total_count_change > 0 && worth_logging(total)) {
      spdlog::warn("dds: a planner missed its query deadline ({} times in total)",
                   status.total_count);
    }
  }

  void on_liveliness_changed(dds::DataReader* reader,
                             const eprosima::fastrtps::LivelinessChangedStatus& status) override {
    if (reads_topic(reader, kQueryTopic) && status.not_alive_count_change > 0) {
      metrics.liveliness_lost(static_cast<std::uint64_t>(status.not_alive_count_change));
      spdlog::warn("dds: a planner lost liveliness ({} alive)", status.alive_count);
    }
  }

  // The pipelines of `planner`; a new identity's calibrations are watched from now on.
  std::shared_ptr<const std::vector<Pipeline>> serve(const std::string& planner) {
    std::lock_guard lock(identities_mutex);
    PlannerRegistry::Lookup found = planners.pipelines_of(planner, Clock::now());
    release(found.released);
    if (found.added) {
      for (const auto& p : *found.pipelines) {
        spdlog::info("planner {}: pipeline {} has fingerprint {}", planner, p.statistic_name,
                     p.fingerprint);
        calibration_state.add(p.fingerprint, p.statistic_name);
        if (watcher) watcher->watch(p.fingerprint, p.statistic_name);
      }
    }
    return found.pipelines;
  }

  void release_idle_planners() {
    std::lock_guard lock(identities_mutex);
    release(planners.release_idle(Clock::now()));
  }

  // Under identities_mutex, so that an identity served again meanwhile keeps its watches.
  void release(const std::vector<PlannerRegistry::Released>& released) {
    for (const auto& r : released) {
      spdlog::info("planner {}: released after {} s without a query", r.planner,
                   config.limits.planner_idle_seconds);
      for (const auto& p : *r.pipelines) {
        if (watcher) watcher->unwatch(p.fingerprint);
        calibration_state.remove(p.fingerprint);
      }
    }
  }

  // The 1st, 2nd, 4th, 8th ... time: a planner that keeps querying must not flood the log.
  static bool worth_logging(std::uint64_t total) { return (total & (total - 1)) == 0; }

  void handle_query(const v2::PlanningQuery& message) {
    const auto start = Clock::now();
    std::vector<v2::Certificate> certificates;
    std::shared_ptr<const std::vector<Pipeline>> pipelines;
    bool invalid = false;
    try {
      // The identity first: a rejected query is still answered per pipeline of its planner.
      pipelines = serve(message.planner_fingerprint());
      const QueryView query = view_query(message, config.limits);
      CertifiedQuery result =
          certify_query(query, *pipelines, calibration_state, config.calibration, start);
      // Without calibration no residual is ever shipped: nothing waits for an outcome.
      if (client) remember(query, *pipelines, result, start);
      certificates = std::move(result.certificates);
    } catch (const InvalidArgument& e) {
      invalid = true;
      if (pipelines) {
        spdlog::warn("query {} {} {} #{}: INVALID_QUERY {}", message.vehicle_id(),
                     message.planner_fingerprint(), message.session_id(), message.window_id(),
                     e.what());
      } else if (const std::uint64_t total = ++refused_identities; worth_logging(total)) {
        spdlog::warn(
            "query {} {} {} #{}: INVALID_QUERY {} ({} queries of unserved identities "
            "in total)",
            message.vehicle_id(), message.planner_fingerprint(), message.session_id(),
            message.window_id(), e.what(), total);
      }
      certificates =
          rejected_query_certificates(message, pipelines ? *pipelines : planners.unbound(),
                                      config.calibration, v2::INVALID_QUERY, e.what());
    } catch (const std::exception& e) {
      spdlog::error("query {} {} {} #{}: {}", message.vehicle_id(), message.planner_fingerprint(),
                    message.session_id(), message.window_id(), e.what());
      certificates = rejected_query_certificates(
          message, pipelines ? *pipelines : planners.unbound(), config.calibration,
          v2::INTERNAL_ERROR, std::string("evaluator: ") + e.what());
    }
    const auto elapsed = std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - start);
    std::uint64_t certified = 0;
    for (auto& c : certificates) {
      c.compute_ns(static_cast<std::uint64_t>(elapsed.count()));
      certified += c.certified() ? 1 : 0;
      certificate_writer->write(&c);
    }
    metrics.query_answered(certificates, elapsed);
    std::lock_guard lock(stats_mutex);
    ++counters.queries;
    counters.invalid_queries += invalid ? 1 : 0;
    counters.certificates += certificates.size();
    counters.certified += certified;
  }

  void remember(const QueryView& query, const std::vector<Pipeline>& pipelines,
                const CertifiedQuery& result, Clock::time_point now) {
    PendingWindow w;
    w.planner = query.planner;
    w.site = query.site;
    w.plan_time = query.plan_time;
    w.ego_box = query.ego_box;
    w.steps = query.steps;
    for (const auto& s : result.selections) {
      const auto first =
          query.candidates.begin() + static_cast<std::ptrdiff_t>(s.selected * query.steps);
      w.selections.push_back(
          {pipelines[s.pipeline].fingerprint, pipelines[s.pipeline].statistic_name,
           static_cast<std::uint32_t>(s.selected), s.plan_time_margin,
           std::vector<Pose>(first, first + static_cast<std::ptrdiff_t>(query.steps))});
    }
    const std::uint64_t evicted = pending.evicted();
    pending.put({query.vehicle, query.session, query.window, query.planner}, std::move(w), now);
    if (pending.evicted() != evicted) {
      spdlog::warn("residual loop: pending windows full ({}), evicted the oldest ({} in total)",
                   config.pending.capacity, pending.evicted());
    }
  }

  void run_outcomes() {
    std::unique_lock lock(outcome_mutex);
    while (true) {
      outcome_wake.wait_for(lock, std::chrono::seconds(1),
                            [this] { return stop || !outcomes.empty(); });
      if (outcomes.empty() && stop) return;
      std::deque<v2::Outcome> batch;
      batch.swap(outcomes);
      lock.unlock();
      for (const auto& o : batch) handle_outcome(o);
      if (const std::size_t n = pending.expire(Clock::now()); n > 0) {
        spdlog::warn("residual loop: {} windows expired without an outcome ({} in total)", n,
                     pending.expired());
      }
      release_idle_planners();
      lock.lock();
    }
  }

  void handle_outcome(const v2::Outcome& message) {
    if (!client) {  // calibration disabled: no window waits (see handle_query)
      std::lock_guard lock(stats_mutex);
      ++counters.outcomes;
      return;
    }
    const std::vector<PendingWindow> windows =
        pending.take(message.vehicle_id(), message.session_id(), message.window_id());
    const auto where = [&message] {
      return message.vehicle_id() + " " + message.session_id() + " #" +
             std::to_string(message.window_id());
    };
    if (windows.empty()) {
      spdlog::warn("outcome {}: no pending query (expired, evicted or never seen)", where());
      std::lock_guard lock(stats_mutex);
      ++counters.outcomes;
      ++counters.unmatched_outcomes;
      return;
    }
    std::vector<ResidualRow> rows;
    std::uint64_t unscorable = 0;
    try {
      for (const PendingWindow& window : windows) {
        const LoggedData logged = outcome_from_message(message, window.steps, config.limits);
        for (const auto& s : window.selections) {
          if (!std::isfinite(s.plan_time_margin)) {
            ++unscorable;  // no predicted agent: never certified, and no residual to calibrate
            continue;
          }
          const RealizedMargins r = realized_margins(s.poses, window.ego_box, logged.futures(),
                                                     config.pipeline.margin, s.plan_time_margin);
          if (!std::isfinite(r.residual) || !std::isfinite(r.signed_distance)) {
            ++unscorable;  // no agent on one side: no finite residual to calibrate with
            continue;
          }
          rows.push_back({0, s.fingerprint, s.statistic, message.vehicle_id(), window.planner,
                          message.session_id(), message.window_id(), window.site, s.selected,
                          window.plan_time, s.plan_time_margin, r.certified_margin,
                          r.signed_distance, r.residual});
        }
      }
    } catch (const InvalidArgument& e) {
      spdlog::warn("outcome {}: invalid: {}", where(), e.what());
      std::lock_guard lock(stats_mutex);
      ++counters.outcomes;
      ++counters.invalid_outcomes;
      return;
    }
    // Durable before anything else: a crash from here on loses nothing.
    const std::size_t added = spool.append(rows);
    if (shipper) shipper->notify(added);
    std::lock_guard lock(stats_mutex);
    ++counters.outcomes;
    counters.residuals_spooled += added;
    counters.unscorable += unscorable;
  }

  ServiceStats stats() const;
  bool ready() const;
  MetricsSnapshot snapshot();  // on the exposer's thread, at each scrape
};

bool EvaluatorService::Impl::ready() const {
  if (!started) return false;
  const auto now = Clock::now();
  const auto served = calibration_state.pipelines();
  if (served.empty()) return been_ready;
  const bool usable = std::all_of(served.begin(), served.end(), [&](const auto& p) {
    return calibration_state.view(p.first, now).status == CalibrationStatus::kOk;
  });
  if (usable) been_ready = true;
  return usable;
}

MetricsSnapshot EvaluatorService::Impl::snapshot() {
  MetricsSnapshot m;
  if (!started) return m;  // still starting: the members the rest reads may not exist yet
  m.ready = ready();
  const auto now = Clock::now();
  for (const auto& [fingerprint, statistic] : calibration_state.pipelines()) {
    const CalibrationView v = calibration_state.view(fingerprint, now);
    m.pipelines.push_back({fingerprint, statistic, v.version, v.created_at_unix_ms,
                           v.status == CalibrationStatus::kOk});
  }
  const ServiceStats s = stats();
  m.queries = s.queries;
  m.invalid_queries = s.invalid_queries;
  m.outcomes = s.outcomes;
  m.unmatched_outcomes = s.unmatched_outcomes;
  m.invalid_outcomes = s.invalid_outcomes;
  m.residuals_spooled = s.residuals_spooled;
  m.residuals_shipped = s.residuals_shipped;
  m.ship_failures = s.ship_failures;
  m.pending_expired = s.pending_expired;
  m.pending_evicted = s.pending_evicted;
  try {
    m.spool_unshipped = spool.unshipped_count();
    const std::optional<std::int64_t> oldest = spool.oldest_unshipped_spooled_at();
    const std::int64_t now = std::chrono::duration_cast<std::chrono::milliseconds>(
                                 std::chrono::system_clock::now().time_since_epoch())
                                 .count();
    m.spool_oldest_unshipped_age_seconds =
        oldest ? std::max<double>(0, static_cast<double>(now - *oldest) / 1000) : 0.0;
  } catch (const std::exception& e) {
    spdlog::warn("metrics: cannot count the spool: {}", e.what());
  }
  return m;
}

EvaluatorService::EvaluatorService(const EvaluatorConfig& config)
    : impl_(std::make_unique<Impl>(config)) {}

EvaluatorService::~EvaluatorService() = default;

std::vector<Pipeline> EvaluatorService::pipelines_of(const std::string& planner) {
  return *impl_->serve(planner);
}

void EvaluatorService::stop_intake() { impl_->stop_intake(); }

int EvaluatorService::metrics_port() const { return impl_->metrics.port(); }

bool EvaluatorService::ready() const { return impl_->ready(); }

ServiceStats EvaluatorService::stats() const { return impl_->stats(); }

ServiceStats EvaluatorService::Impl::stats() const {
  ServiceStats s;
  {
    std::lock_guard lock(stats_mutex);
    s = counters;
  }
  if (shipper) {
    s.residuals_shipped = shipper->shipped();
    s.ship_failures = shipper->failures();
  }
  s.pending_expired = pending.expired();
  s.pending_evicted = pending.evicted();
  return s;
}

}  // namespace clearcert::evaluator
