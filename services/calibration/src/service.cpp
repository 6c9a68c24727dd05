#include "service.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <boost/asio/post.hpp>
#include <charconv>
#include <chrono>
#include <cmath>
#include <thread>

#include "calibration.hpp"
#include "clearcert/calibration/validation.hpp"
#include "clearcert/conformal.hpp"
#include "clearcert/error.hpp"
#include "freeze.hpp"
#include "monitor.hpp"
#include "wire.hpp"

namespace clearcert::calibration {
namespace {

// A request that is well-formed but cannot be served (e.g. nothing to freeze).
struct Failure {
  grpc::StatusCode code;
  std::string message;
};

// The one place where exceptions become wire status.
template <typename F>
grpc::Status run_mapped(const char* rpc, F&& body) {
  try {
    body();
    return grpc::Status::OK;
  } catch (const InvalidArgument& e) {
    return {grpc::StatusCode::INVALID_ARGUMENT, e.what()};
  } catch (const NotFound& e) {
    return {grpc::StatusCode::NOT_FOUND, e.what()};
  } catch (const Failure& f) {
    return {f.code, f.message};
  } catch (const NothingToFreeze& e) {
    return {grpc::StatusCode::FAILED_PRECONDITION, e.what()};
  } catch (const StoreUnavailable& e) {
    spdlog::warn("{}: {}", rpc, e.what());
    return {grpc::StatusCode::UNAVAILABLE, std::string("store: ") + e.what()};
  } catch (const StoreError& e) {
    spdlog::error("{}: {}", rpc, e.what());
    return {grpc::StatusCode::INTERNAL, std::string("store: ") + e.what()};
  } catch (const std::exception& e) {
    spdlog::error("{}: {}", rpc, e.what());
    return {grpc::StatusCode::INTERNAL, e.what()};
  }
}

std::int64_t now_unix_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

SessionSelection selection_of(const v1::SessionSelection& in, bool has, const std::string& field,
                              bool default_all) {
  std::optional<SessionSelection> s = has ? wire::from_proto(in) : std::nullopt;
  if (!s) {
    require(default_all, field, "must be set (all, sessions, tag or time_range)");
    s = AllSessions{};
  }
  if (const auto* all = std::get_if<AllSessions>(&*s)) {
    (void)all;
    require(!has || in.all(), field + ".all", "must be true when set");
  }
  validate_selection(*s, field);
  return *s;
}

VersionInfo require_version(VersionCache& versions, const std::string& fingerprint,
                            std::uint64_t version) {
  std::optional<VersionInfo> v = versions.get(fingerprint, version);
  if (!v) {
    throw NotFound("version " + std::to_string(version) + " of fingerprint " + fingerprint +
                   " does not exist");
  }
  return *v;
}

const Quantile& require_quantile(const VersionInfo& v, double eta) {
  for (const Quantile& q : v.quantiles) {
    if (q.eta == eta) return q;
  }
  // Shortest round-trip form: η matches exactly, so 0.1000001 must not print as 0.100000.
  const auto text = [](double x) {
    char buf[32];
    return std::string(buf, std::to_chars(buf, buf + sizeof buf, x).ptr);
  };
  std::string have;
  for (const Quantile& q : v.quantiles) have += (have.empty() ? "" : ", ") + text(q.eta);
  throw NotFound("version " + std::to_string(v.version) + " has no q_hat for eta " + text(eta) +
                 " (it has " + have + ")");
}

}  // namespace

CalibrationService::CalibrationService(ResidualStore& store, Authorizer authorizer,
                                       std::size_t max_batch_records, std::size_t ingest_workers,
                                       CalibrationMetrics& metrics, MonitorConfig monitor)
    : store_(store),
      authorizer_(std::move(authorizer)),
      max_batch_records_(max_batch_records),
      versions_(store),
      metrics_(metrics),
      monitor_(std::move(monitor)),
      ingest_workers_(ingest_workers),
      watches_(
          [this](const WatchHub::Key& key) -> std::optional<VersionInfo> {
            if (key.alias == "latest") return store_.latest_version(key.fingerprint, std::nullopt);
            const std::optional<std::uint64_t> target =
                store_.get_alias(key.fingerprint, key.alias);
            return target ? versions_.get(key.fingerprint, *target) : std::nullopt;
          },
          [](std::exception_ptr e) {
            return run_mapped("WatchCalibration", [&] { std::rethrow_exception(e); });
          },
          metrics) {
  require(ingest_workers >= 1, "ingest_workers", "must be at least 1");
  SetMessageAllocatorFor_SubmitResiduals(&submit_messages_);
}

template <typename F>
grpc::Status CalibrationService::serve(const grpc::ServerContextBase& context, Role role,
                                       const char* rpc, F&& body) {
  const auto start = std::chrono::steady_clock::now();
  grpc::Status s = authorizer_.check(context, role, rpc);
  if (s.ok()) s = run_mapped(rpc, std::forward<F>(body));
  metrics_.rpc_done(rpc, s.error_code(), std::chrono::steady_clock::now() - start);
  return s;
}

grpc::ServerUnaryReactor* CalibrationService::SubmitResiduals(
    grpc::CallbackServerContext* context, const v1::SubmitResidualsRequest* /*request*/,
    v1::SubmitResidualsResponse* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  // The context, request and response stay valid until Finish. The request is the one
  // submit_messages_ made, so it is ours to change: its strings swap with the records'.
  SubmitMessages::Holder& holder = SubmitMessages::holder_of(context->GetRpcAllocatorState());
  v1::SubmitResidualsRequest* batch = holder.request();
  const auto queued = std::chrono::steady_clock::now();
  boost::asio::post(ingest_workers_, [=, this, &holder] {
    // A call cancelled while it waited for a worker (its deadline passed, its client left) is
    // not stored: no one waits for its answer, and under overload the workers go to calls that
    // still do. A retry of it is stored once, as any retry.
    if (context->IsCancelled()) {
      const grpc::Status cancelled(grpc::StatusCode::CANCELLED,
                                   "cancelled while waiting for an ingest worker: nothing stored");
      metrics_.rpc_done("SubmitResiduals", cancelled.error_code(),
                        std::chrono::steady_clock::now() - queued);
      reactor->Finish(cancelled);
      return;
    }
    reactor->Finish(serve(*context, Role::kVehicle, "SubmitResiduals", [&] {
      const std::size_t n = static_cast<std::size_t>(batch->records_size());
      require(n > 0, "records", "must not be empty");
      require(n <= max_batch_records_, "records",
              "batch of " + std::to_string(n) + " records exceeds the limit of " +
                  std::to_string(max_batch_records_));
      const std::span<ResidualRecord> records = holder.records(n);
      StatisticNames statistics;  // a batch has one or a few statistics: parse each once
      for (std::size_t i = 0; i < n; ++i) {
        wire::swap_from_proto(*batch->mutable_records(static_cast<int>(i)), records[i]);
        validate_record(records[i], i, statistics);
      }
      const SubmitResult r = store_.append_residuals(records);
      metrics_.residuals_submitted(r.stored, r.duplicates);
      response->set_stored(r.stored);
      response->set_duplicates(r.duplicates);
    }));
  });
  return reactor;
}

grpc::Status CalibrationService::FreezeVersion(grpc::ServerContext* context,
                                               const v1::FreezeVersionRequest* request,
                                               v1::FreezeVersionResponse* response) {
  return serve(*context, Role::kOperator, "FreezeVersion", [&] {
    validate_fingerprint(request->fingerprint(), "fingerprint");
    const std::string statistic = canonical_statistic(request->statistic(), "statistic");
    std::vector<double> etas(request->etas().begin(), request->etas().end());
    validate_etas(etas, "etas");
    SessionSelection selection =
        selection_of(request->selection(), request->has_selection(), "selection", true);
    require(request->note().size() <= 4096, "note", "must be at most 4096 bytes");

    VersionInfo v = freeze_version(
        store_,
        {request->fingerprint(), statistic, std::move(etas), std::move(selection), request->note()},
        now_unix_ms(), "selection");
    metrics_.version_frozen();
    watches_.changed();
    v.sessions.clear();
    wire::to_proto(v, response->mutable_version());
  });
}

grpc::Status CalibrationService::GetCalibration(grpc::ServerContext* context,
                                                const v1::GetCalibrationRequest* request,
                                                v1::GetCalibrationResponse* response) {
  return serve(*context, Role::kVehicle, "GetCalibration", [&] {
    const std::string& fingerprint = request->fingerprint();
    validate_fingerprint(fingerprint, "fingerprint");
    const std::string statistic = canonical_statistic(request->statistic(), "statistic");
    validate_eta(request->eta());
    std::optional<VersionInfo> v;
    switch (request->ref_case()) {
      case v1::GetCalibrationRequest::kVersion:
        require(request->version() > 0, "version", "must be at least 1");
        v = require_version(versions_, fingerprint, request->version());
        break;
      case v1::GetCalibrationRequest::kAlias: {
        validate_alias(request->alias(), "alias", /*allow_latest=*/false);
        const std::optional<std::uint64_t> target = store_.get_alias(fingerprint, request->alias());
        if (!target) {
          throw NotFound("alias \"" + request->alias() + "\" is not set for fingerprint " +
                         fingerprint);
        }
        v = require_version(versions_, fingerprint, *target);
        break;
      }
      case v1::GetCalibrationRequest::kLatest:
        require(request->latest(), "latest", "must be true when set");
        v = store_.latest_version(fingerprint, statistic);
        if (!v) {
          throw NotFound("no version of fingerprint " + fingerprint + " for statistic " +
                         statistic);
        }
        break;
      case v1::GetCalibrationRequest::REF_NOT_SET:
        throw InvalidArgument("ref", "one of version, alias or latest must be set");
    }
    if (v->statistic != statistic) {
      throw NotFound("version " + std::to_string(v->version) + " of fingerprint " + fingerprint +
                     " is for statistic " + v->statistic + ", not " + statistic);
    }
    const Quantile& q = require_quantile(*v, request->eta());
    response->set_fingerprint(fingerprint);
    response->set_statistic(statistic);
    response->set_version(v->version);
    response->set_eta(q.eta);
    response->set_n(v->n);
    response->set_k(q.k.value_or(0));
    response->set_q_hat(q.q_hat);
    response->set_created_at_unix_ms(v->created_at_unix_ms);
  });
}

grpc::Status CalibrationService::ListVersions(grpc::ServerContext* context,
                                              const v1::ListVersionsRequest* request,
                                              v1::ListVersionsResponse* response) {
  return serve(*context, Role::kVehicle, "ListVersions", [&] {
    validate_fingerprint(request->fingerprint(), "fingerprint");
    for (VersionInfo& v : store_.list_versions(request->fingerprint())) {
      if (request->include_sessions()) {
        v.sessions = store_.version_sessions(v.fingerprint, v.version);
      }
      wire::to_proto(v, response->add_versions());
    }
    for (const auto& [name, version] : store_.list_aliases(request->fingerprint())) {
      v1::Alias* a = response->add_aliases();
      a->set_name(name);
      a->set_version(version);
    }
  });
}

grpc::Status CalibrationService::SetAlias(grpc::ServerContext* context,
                                          const v1::SetAliasRequest* request,
                                          v1::SetAliasResponse* response) {
  return serve(*context, Role::kOperator, "SetAlias", [&] {
    validate_fingerprint(request->fingerprint(), "fingerprint");
    validate_alias(request->alias(), "alias", /*allow_latest=*/false);
    require(request->version() > 0, "version", "must be at least 1");
    const std::optional<std::uint64_t> previous =
        store_.set_alias(request->fingerprint(), request->alias(), request->version());
    metrics_.alias_set();
    watches_.changed();
    spdlog::info("SetAlias: fingerprint {} alias {} -> version {} (was {})", request->fingerprint(),
                 request->alias(), request->version(),
                 previous ? std::to_string(*previous) : "unset");
    response->set_previous_version(previous.value_or(0));
  });
}

grpc::ServerWriteReactor<v1::CalibrationVersion>* CalibrationService::WatchCalibration(
    grpc::CallbackServerContext* context, const v1::WatchCalibrationRequest* request) {
  constexpr const char* kRpc = "WatchCalibration";
  WatchHub::Key key;
  grpc::Status s = authorizer_.check(*context, Role::kVehicle, kRpc);
  if (s.ok()) {
    s = run_mapped(kRpc, [&] {
      validate_fingerprint(request->fingerprint(), "fingerprint");
      validate_alias(request->alias(), "alias", /*allow_latest=*/true);
      key = {request->fingerprint(), request->alias()};
    });
  }
  return s.ok() ? watches_.open(std::move(key)) : watches_.refuse(s);
}

grpc::Status CalibrationService::EvaluateVersion(grpc::ServerContext* context,
                                                 const v1::EvaluateVersionRequest* request,
                                                 v1::EvaluateVersionResponse* response) {
  return serve(*context, Role::kOperator, "EvaluateVersion", [&] {
    const std::string& fingerprint = request->fingerprint();
    validate_fingerprint(fingerprint, "fingerprint");
    require(request->version() > 0, "version", "must be at least 1");
    validate_eta(request->eta());
    require(std::isfinite(request->rho()) && request->rho() >= 0, "rho", "must be finite and >= 0");
    const SessionSelection selection =
        selection_of(request->selection(), request->has_selection(), "selection", false);

    const VersionInfo v = require_version(versions_, fingerprint, request->version());
    const Quantile& q = require_quantile(v, request->eta());
    const std::vector<std::string> calibration = store_.version_sessions(fingerprint, v.version);
    WindowSet set = store_.list_windows(fingerprint, v.statistic, selection);
    require_listed_sessions_present(selection, set.sessions, "selection");
    std::vector<StoredWindow>& windows = set.windows;
    auto in_calibration = [&](const StoredWindow& w) {
      return std::binary_search(calibration.begin(), calibration.end(), set.sessions[w.unit]);
    };
    if (request->exclude_calibration_sessions()) {
      std::erase_if(windows, in_calibration);
    } else if (const auto it = std::find_if(windows.begin(), windows.end(), in_calibration);
               it != windows.end()) {
      throw InvalidArgument("selection", "session \"" + set.sessions[it->unit] +
                                             "\" is in the calibration set of version " +
                                             std::to_string(v.version) +
                                             "; held-out sessions must be disjoint from it");
    }
    if (windows.empty()) {
      throw Failure{grpc::StatusCode::FAILED_PRECONDITION,
                    "no held-out residuals for version " + std::to_string(v.version) +
                        " and selection " + describe(selection)};
    }
    const HeldOutMetrics m = evaluate_held_out(windows, q.q_hat, request->rho());
    response->set_q_hat(m.q_hat);
    response->set_units(m.units);
    response->set_windows(m.windows);
    wire::to_proto(m.coverage, response->mutable_coverage());
    wire::to_proto(m.certificate_rate, response->mutable_certificate_rate());
    wire::to_proto(m.false_certification, response->mutable_false_certification());
  });
}

MonitorReport CalibrationService::monitor_report(const v1::GetMonitorRequest& request) {
  validate_fingerprint(request.fingerprint(), "fingerprint");
  validate_alias(request.alias(), "alias", /*allow_latest=*/false);
  if (std::find(monitor_.aliases.begin(), monitor_.aliases.end(), request.alias()) ==
      monitor_.aliases.end()) {
    throw Failure{grpc::StatusCode::FAILED_PRECONDITION,
                  "alias \"" + request.alias() +
                      "\" is not monitored by this server (configuration monitor.aliases)"};
  }
  const std::optional<MonitorView> view =
      read_monitor(store_, request.fingerprint(), request.alias());
  if (!view) {
    throw NotFound("no monitor record for alias \"" + request.alias() + "\" of fingerprint " +
                   request.fingerprint() + " (the alias is unset, or the monitor's first pass " +
                   "on its version has not run yet)");
  }
  return report_of(request.fingerprint(), request.alias(), *view);
}

grpc::Status CalibrationService::GetMonitor(grpc::ServerContext* context,
                                            const v1::GetMonitorRequest* request,
                                            v1::MonitorReport* response) {
  return serve(*context, Role::kOperator, "GetMonitor",
               [&] { wire::to_proto(monitor_report(*request), response); });
}

grpc::Status CalibrationService::WatchMonitor(grpc::ServerContext* context,
                                              const v1::GetMonitorRequest* request,
                                              grpc::ServerWriter<v1::MonitorReport>* writer) {
  return serve(*context, Role::kOperator, "WatchMonitor", [&] {
    // Passes may run on any replica and notify no one: the record is read again at the pace
    // of the passes (at most once a second), and sent when its version or revision moved.
    const auto period = std::chrono::milliseconds(std::clamp<std::int64_t>(
        static_cast<std::int64_t>(monitor_.interval_seconds * 1000), 50, 1000));
    constexpr std::chrono::milliseconds kCancelCheck{50};
    std::optional<std::pair<std::uint64_t, std::uint64_t>> sent;
    bool first = true;
    while (!context->IsCancelled() && !watches_stopped_) {
      std::optional<MonitorReport> report;
      try {
        report = monitor_report(*request);
      } catch (const NotFound&) {
        // Not followed yet: the stream waits for the first pass.
      } catch (const StoreUnavailable& e) {
        if (first) throw;
        spdlog::warn("WatchMonitor: {} (the stream waits for it)", e.what());
      }
      first = false;
      if (report && sent != std::pair{report->version, report->revision}) {
        v1::MonitorReport message;
        wire::to_proto(*report, &message);
        if (!writer->Write(message)) return;
        sent = std::pair{report->version, report->revision};
      }
      const auto until = std::chrono::steady_clock::now() + period;
      while (std::chrono::steady_clock::now() < until && !context->IsCancelled() &&
             !watches_stopped_) {
        std::this_thread::sleep_for(kCancelCheck);
      }
    }
  });
}

}  // namespace clearcert::calibration
