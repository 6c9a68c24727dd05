// The calibration server in-process: opens the store, builds the gRPC server with TLS (or
// plaintext when the config says insecure), bearer-token authorization, message-size limits,
// grpc.health.v1 health checking and server reflection, and starts listening. Used by
// clearcert-calibration's main() and by the tests.
#pragma once

#include <memory>

#include "clearcert/calibration/config.hpp"

namespace clearcert::calibration {

class CalibrationServer {
 public:
  // Throws clearcert::InvalidArgument for unreadable TLS files, StoreError for the database,
  // std::runtime_error when the address cannot be bound.
  explicit CalibrationServer(const ServerConfig& config);
  ~CalibrationServer();  // shuts down
  CalibrationServer(const CalibrationServer&) = delete;
  CalibrationServer& operator=(const CalibrationServer&) = delete;

  // The bound port (the ephemeral one when the config asked for port 0).
  int port() const;
  // The bound port of the metrics endpoint (config.metrics_listen), 0 when it is off.
  int metrics_port() const;
  // Ends watch streams, stops accepting, finishes in-flight calls (cancelling them after a
  // grace period) and closes the store. Idempotent.
  void shutdown();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace clearcert::calibration
