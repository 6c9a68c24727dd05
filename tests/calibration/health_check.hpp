// grpc.health.v1.Health/Check on a server at 127.0.0.1:port, called by method name with a
// generic stub and hand-encoded messages (HealthCheckRequest{service = 1},
// HealthCheckResponse{status = 1}), so the tests need no generated health code.
#pragma once

#include <grpcpp/grpcpp.h>

#include <string>

namespace clearcert::calibration::testing {

inline constexpr int kServing = 1, kNotServing = 2;

struct HealthReply {
  grpc::StatusCode code = grpc::StatusCode::UNKNOWN;
  std::string bytes;  // the encoded HealthCheckResponse when code is OK
  // The status field (kServing, kNotServing, ...), or -1 when the call failed.
  int status() const;
};

HealthReply check_health(int port, const std::string& service);

}  // namespace clearcert::calibration::testing
