// The gRPC service clearcert.v1.Calibration over a ResidualStore: authorization first, then
// validation of the whole request (nothing is stored when any part is invalid), then one store
// call. clearcert::InvalidArgument becomes INVALID_ARGUMENT with the field in the message,
// store NotFound becomes NOT_FOUND, StoreUnavailable UNAVAILABLE (retry, perhaps on another
// replica), other back-end failures INTERNAL.
#pragma once

#include "auth.hpp"
#include "clearcert/calibration/config.hpp"
#include "clearcert/calibration/store.hpp"
#include "clearcert/v1/calibration.grpc.pb.h"
#include "metrics.hpp"
#include "notifier.hpp"
#include "version_cache.hpp"

namespace clearcert::calibration {

class CalibrationService final : public v1::Calibration::Service {
 public:
  // `metrics` outlives the service.
  CalibrationService(ResidualStore& store, Authorizer authorizer, std::size_t max_batch_records,
                     CalibrationMetrics& metrics, MonitorConfig monitor = {});

  // Ends every WatchCalibration stream (OK), for a clean shutdown.
  void stop_watches() { notifier_.stop(); }
  // Wakes every watch stream to re-read the store: another process changed it (or may have).
  void store_changed() { notifier_.notify(); }

  grpc::Status SubmitResiduals(grpc::ServerContext* context,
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
  grpc::Status WatchCalibration(grpc::ServerContext* context,
                                const v1::WatchCalibrationRequest* request,
                                grpc::ServerWriter<v1::CalibrationVersion>* writer) override;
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
  grpc::Status serve(const grpc::ServerContext& context, Role role, const char* rpc, F&& body);

  ResidualStore& store_;
  Authorizer authorizer_;
  std::size_t max_batch_records_;
  VersionCache versions_;
  ChangeNotifier notifier_;
  CalibrationMetrics& metrics_;
  MonitorConfig monitor_;
};

}  // namespace clearcert::calibration
