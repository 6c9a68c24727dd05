// The gRPC service clearcert.v1.Calibration over a ResidualStore: authorization first, then
// validation of the whole request (nothing is stored when any part is invalid), then one store
// call. clearcert::InvalidArgument becomes INVALID_ARGUMENT with the field in the message,
// store NotFound becomes NOT_FOUND, StoreUnavailable UNAVAILABLE (retry, perhaps on another
// replica), other back-end failures INTERNAL.
#pragma once

#include <atomic>
#include <boost/asio/thread_pool.hpp>

#include "auth.hpp"
#include "clearcert/calibration/config.hpp"
#include "clearcert/calibration/store.hpp"
#include "clearcert/v1/calibration.grpc.pb.h"
#include "metrics.hpp"
#include "submit_messages.hpp"
#include "version_cache.hpp"
#include "watch_hub.hpp"

namespace clearcert::calibration {

// WatchCalibration runs on gRPC's callback API (watch_hub.hpp), and so does SubmitResiduals:
// its batches are parsed into reused messages (submit_messages.hpp) and stored by a pool of
// ingest workers, as gRPC's callbacks must not block. Every other RPC is synchronous.
class CalibrationService final
    : public v1::Calibration::WithCallbackMethod_SubmitResiduals<
          v1::Calibration::WithCallbackMethod_WatchCalibration<v1::Calibration::Service>> {
 public:
  // At most `ingest_workers` (≥ 1) batches are stored at once. `metrics` outlives the service.
  CalibrationService(ResidualStore& store, Authorizer authorizer, std::size_t max_batch_records,
                     std::size_t ingest_workers, CalibrationMetrics& metrics,
                     MonitorConfig monitor = {});

  // Ends every WatchCalibration and WatchMonitor stream (OK), for a clean shutdown.
  void stop_watches() {
    watches_stopped_ = true;
    watches_.stop();
  }
  // Waits for the batches being stored; after the server's Shutdown and Wait, before the
  // store goes.
  void drain() { ingest_workers_.join(); }
  // Makes the watch streams read the store again: another process changed it (or may have).
  void store_changed() { watches_.changed(); }

  grpc::ServerUnaryReactor* SubmitResiduals(grpc::CallbackServerContext* context,
                                            const v1::SubmitResidualsRequest* request,
                                            v1::SubmitResidualsResponse* response) override;
  grpc::Status FreezeVersion(grpc::ServerContext* context, const v1::FreezeVersionRequest* request,
                             v1::FreezeVersionResponse* response) override;
  grpc::Status GetCalibration(grpc::ServerContext* context,
                              const v1::GetCalibrationRequest* request,
                              v1::GetCalibrationResponse* response) override;
  grpc::Status ListVersions(grpc::ServerContext* context, const v1::ListVersionsRequest* request,
                            v1::ListVersionsResponse* response) override;
  grpc::Status SetAlias(grpc::ServerContext* context, const v1::SetAliasRequest* request,
                        v1::SetAliasResponse* response) override;
  grpc::ServerWriteReactor<v1::CalibrationVersion>* WatchCalibration(
      grpc::CallbackServerContext* context, const v1::WatchCalibrationRequest* request) override;
  grpc::Status EvaluateVersion(grpc::ServerContext* context,
                               const v1::EvaluateVersionRequest* request,
                               v1::EvaluateVersionResponse* response) override;
  grpc::Status GetMonitor(grpc::ServerContext* context, const v1::GetMonitorRequest* request,
                          v1::MonitorReport* response) override;
  grpc::Status WatchMonitor(grpc::ServerContext* context, const v1::GetMonitorRequest* request,
                            grpc::ServerWriter<v1::MonitorReport>* writer) override;

 private:
  // Authorizes `role`, then runs `body`, mapping its exceptions to a status; times the call.
  // The monitor report of a validated request (NOT_FOUND while there is none yet).
  MonitorReport monitor_report(const v1::GetMonitorRequest& request);

  template <typename F>
  grpc::Status serve(const grpc::ServerContextBase& context, Role role, const char* rpc, F&& body);

  ResidualStore& store_;
  Authorizer authorizer_;
  std::size_t max_batch_records_;
  VersionCache versions_;
  CalibrationMetrics& metrics_;
  MonitorConfig monitor_;
  SubmitMessages submit_messages_;
  // The batches stored at once (config ingest_workers: by default enough for SQLite's group
  // commits and the default PostgreSQL pool).
  boost::asio::thread_pool ingest_workers_;
  std::atomic<bool> watches_stopped_{false};  // ends WatchMonitor's streams
  WatchHub watches_;                          // last: its thread reads store_ and versions_
};

}  // namespace clearcert::calibration
