#include "clearcert/calibration/client.hpp"

#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <atomic>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "channel.hpp"
#include "clearcert/v1/calibration.grpc.pb.h"
#include "wire.hpp"

namespace clearcert::calibration {

const char* status_code_name(StatusCode code) {
  static constexpr const char* kNames[] = {"OK",
                                           "CANCELLED",
                                           "UNKNOWN",
                                           "INVALID_ARGUMENT",
                                           "DEADLINE_EXCEEDED",
                                           "NOT_FOUND",
                                           "ALREADY_EXISTS",
                                           "PERMISSION_DENIED",
                                           "RESOURCE_EXHAUSTED",
                                           "FAILED_PRECONDITION",
                                           "ABORTED",
                                           "OUT_OF_RANGE",
                                           "UNIMPLEMENTED",
                                           "INTERNAL",
                                           "UNAVAILABLE",
                                           "DATA_LOSS",
                                           "UNAUTHENTICATED"};
  const int i = static_cast<int>(code);
  return i >= 0 && i <= 16 ? kNames[i] : "UNKNOWN";
}

RpcError::RpcError(StatusCode code, const std::string& message)
    : std::runtime_error(std::string(status_code_name(code)) + ": " + message),
      code_(code),
      message_(message) {}

namespace {

void prepare(grpc::ClientContext& context, const ConnectOptions& options, bool unary) {
  if (!options.token.empty()) context.AddMetadata("authorization", "Bearer " + options.token);
  if (unary) context.set_deadline(std::chrono::system_clock::now() + options.deadline);
}

void check(const grpc::Status& status) {
  if (!status.ok()) {
    throw RpcError(static_cast<StatusCode>(status.error_code()), status.error_message());
  }
}

void set_ref(const VersionRef& ref, v1::GetCalibrationRequest* request) {
  if (const auto* v = std::get_if<std::uint64_t>(&ref)) {
    request->set_version(*v);
  } else if (const auto* a = std::get_if<AliasName>(&ref)) {
    request->set_alias(a->name);
  } else {
    request->set_latest(true);
  }
}

// The stream's reader thread: delivers each message, converted, then the final status, once.
template <typename Request, typename Message, typename Value>
class StreamWatch final : public Watch {
 public:
  using Open = std::unique_ptr<grpc::ClientReader<Message>> (v1::Calibration::Stub::*)(
      grpc::ClientContext*, const Request&);

  // The stream keeps the stub alive, so it may outlive the Client.
  StreamWatch(std::shared_ptr<v1::Calibration::Stub> stub, const ConnectOptions& options, Open open,
              Request request, std::function<void(const Value&)> on_value,
              std::function<void(StatusCode, const std::string&)> on_end) {
    prepare(context_, options, /*unary=*/false);
    thread_ = std::thread([this, stub = std::move(stub), open, request = std::move(request),
                           on_value = std::move(on_value), on_end = std::move(on_end)] {
      std::unique_ptr<grpc::ClientReader<Message>> reader = ((*stub).*open)(&context_, request);
      Message message;
      while (reader->Read(&message)) {
        if (on_value) on_value(wire::from_proto(message));
      }
      const grpc::Status status = reader->Finish();
      if (on_end) on_end(static_cast<StatusCode>(status.error_code()), status.error_message());
    });
  }
  ~StreamWatch() override {
    cancel();
    wait();
  }
  void cancel() override { context_.TryCancel(); }
  void wait() override {
    std::lock_guard lock(join_mutex_);
    if (thread_.joinable()) thread_.join();
  }

 private:
  grpc::ClientContext context_;
  std::mutex join_mutex_;
  std::thread thread_;
};

}  // namespace

struct Client::Impl {
  ConnectOptions options;
  std::shared_ptr<v1::Calibration::Stub> stub;

  // SubmitResiduals requests kept from earlier calls, cleared: Clear() keeps the records and
  // their strings' buffers, which the next call's records are copied into, so a steady stream of
  // batches builds its requests without allocating. A request of a larger batch is freed.
  static constexpr std::size_t kKeptRequests = 4;
  static constexpr std::size_t kKeptRecords = 10'000;
  std::mutex requests_mutex;
  std::vector<std::unique_ptr<v1::SubmitResidualsRequest>> requests;

  std::unique_ptr<v1::SubmitResidualsRequest> take_request() {
    std::lock_guard lock(requests_mutex);
    if (requests.empty()) return std::make_unique<v1::SubmitResidualsRequest>();
    std::unique_ptr<v1::SubmitResidualsRequest> r = std::move(requests.back());
    requests.pop_back();
    return r;
  }
  void give_back(std::unique_ptr<v1::SubmitResidualsRequest> r) {
    if (static_cast<std::size_t>(r->records_size()) > kKeptRecords) return;
    r->Clear();
    std::lock_guard lock(requests_mutex);
    if (requests.size() < kKeptRequests) requests.push_back(std::move(r));
  }

  // One blocking call of a unary stub method, with the token and the deadline.
  template <typename Request, typename Response>
  void call(grpc::Status (v1::Calibration::Stub::*method)(grpc::ClientContext*, const Request&,
                                                          Response*),
            const Request& request, Response* response) const {
    grpc::ClientContext context;
    prepare(context, options, /*unary=*/true);
    check(((*stub).*method)(&context, request, response));
  }
};

Client::Client(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Client::Client(Client&&) noexcept = default;
Client& Client::operator=(Client&&) noexcept = default;
Client::~Client() = default;

Client Client::connect(const ConnectOptions& options) {
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->stub = v1::Calibration::NewStub(make_channel(options));
  return Client(std::move(impl));
}

SubmitResult Client::submit_residuals(std::span<const ResidualRecord> records) {
  // A reused request (Impl::requests): docs/benchmarks.md, "Batches in reused messages".
  struct Lease {
    Impl& impl;
    std::unique_ptr<v1::SubmitResidualsRequest> request = impl.take_request();
    ~Lease() { impl.give_back(std::move(request)); }
  } lease{*impl_};
  v1::SubmitResidualsRequest& request = *lease.request;
  request.mutable_records()->Reserve(static_cast<int>(records.size()));
  for (const ResidualRecord& r : records) wire::to_proto(r, request.add_records());
  v1::SubmitResidualsResponse response;
  impl_->call(&v1::Calibration::Stub::SubmitResiduals, request, &response);
  return {response.stored(), response.duplicates()};
}

VersionInfo Client::freeze_version(const FreezeRequest& in) {
  v1::FreezeVersionRequest request;
  request.set_fingerprint(in.fingerprint);
  request.set_statistic(in.statistic);
  for (double eta : in.etas) request.add_etas(eta);
  wire::to_proto(in.selection, request.mutable_selection());
  request.set_note(in.note);
  v1::FreezeVersionResponse response;
  impl_->call(&v1::Calibration::Stub::FreezeVersion, request, &response);
  return wire::from_proto(response.version());
}

Calibration Client::get_calibration(const std::string& fingerprint, const std::string& statistic,
                                    double eta, const VersionRef& ref) {
  v1::GetCalibrationRequest request;
  request.set_fingerprint(fingerprint);
  request.set_statistic(statistic);
  request.set_eta(eta);
  set_ref(ref, &request);
  v1::GetCalibrationResponse r;
  impl_->call(&v1::Calibration::Stub::GetCalibration, request, &r);
  return {r.fingerprint(), r.statistic(),
          r.version(),     r.eta(),
          r.n(),           r.k() == 0 ? std::nullopt : std::optional<std::uint64_t>(r.k()),
          r.q_hat(),       r.created_at_unix_ms()};
}

VersionList Client::list_versions(const std::string& fingerprint, bool include_sessions) {
  v1::ListVersionsRequest request;
  request.set_fingerprint(fingerprint);
  request.set_include_sessions(include_sessions);
  v1::ListVersionsResponse response;
  impl_->call(&v1::Calibration::Stub::ListVersions, request, &response);
  VersionList out;
  for (const v1::CalibrationVersion& v : response.versions()) {
    out.versions.push_back(wire::from_proto(v));
  }
  for (const v1::Alias& a : response.aliases()) out.aliases.emplace_back(a.name(), a.version());
  return out;
}

std::optional<std::uint64_t> Client::set_alias(const std::string& fingerprint,
                                               const std::string& alias, std::uint64_t version) {
  v1::SetAliasRequest request;
  request.set_fingerprint(fingerprint);
  request.set_alias(alias);
  request.set_version(version);
  v1::SetAliasResponse response;
  impl_->call(&v1::Calibration::Stub::SetAlias, request, &response);
  if (response.previous_version() == 0) return std::nullopt;
  return response.previous_version();
}

HeldOutMetrics Client::evaluate_version(const EvaluateRequest& in) {
  v1::EvaluateVersionRequest request;
  request.set_fingerprint(in.fingerprint);
  request.set_version(in.version);
  request.set_eta(in.eta);
  request.set_rho(in.rho);
  wire::to_proto(in.selection, request.mutable_selection());
  request.set_exclude_calibration_sessions(in.exclude_calibration_sessions);
  v1::EvaluateVersionResponse r;
  impl_->call(&v1::Calibration::Stub::EvaluateVersion, request, &r);
  return {r.q_hat(),
          r.units(),
          r.windows(),
          wire::from_proto(r.coverage()),
          wire::from_proto(r.certificate_rate()),
          wire::from_proto(r.false_certification())};
}

std::unique_ptr<Watch> Client::watch_calibration(
    const std::string& fingerprint, const std::string& alias,
    std::function<void(const VersionInfo&)> on_version,
    std::function<void(StatusCode, const std::string&)> on_end) {
  v1::WatchCalibrationRequest request;
  request.set_fingerprint(fingerprint);
  request.set_alias(alias);
  using Stream = StreamWatch<v1::WatchCalibrationRequest, v1::CalibrationVersion, VersionInfo>;
  return std::make_unique<Stream>(impl_->stub, impl_->options,
                                  &v1::Calibration::Stub::WatchCalibration, std::move(request),
                                  std::move(on_version), std::move(on_end));
}

MonitorReport Client::get_monitor(const std::string& fingerprint, const std::string& alias) {
  v1::GetMonitorRequest request;
  request.set_fingerprint(fingerprint);
  request.set_alias(alias);
  v1::MonitorReport r;
  impl_->call(&v1::Calibration::Stub::GetMonitor, request, &r);
  return wire::from_proto(r);
}

std::unique_ptr<Watch> Client::watch_monitor(
    const std::string& fingerprint, const std::string& alias,
    std::function<void(const MonitorReport&)> on_report,
    std::function<void(StatusCode, const std::string&)> on_end) {
  v1::GetMonitorRequest request;
  request.set_fingerprint(fingerprint);
  request.set_alias(alias);
  using Stream = StreamWatch<v1::GetMonitorRequest, v1::MonitorReport, MonitorReport>;
  return std::make_unique<Stream>(impl_->stub, impl_->options, &v1::Calibration::Stub::WatchMonitor,
                                  std::move(request), std::move(on_report), std::move(on_end));
}

}  // namespace clearcert::calibration
