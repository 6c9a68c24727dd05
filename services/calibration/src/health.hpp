// The serving status a replica reports through grpc.health.v1, for "" (the server) and
// "clearcert.v1.Calibration": SERVING while its store can serve calls, NOT_SERVING while it
// cannot (ResidualStore::check_available throws: the database is down or unreachable). A
// thread probes every 500 ms, so the status follows the database both ways by itself and
// clients and load balancers move to another replica meanwhile. The first probe runs in the
// constructor: the status is right from the moment the server listens. Changes are logged.
#pragma once

#include <grpcpp/health_check_service_interface.h>

#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "clearcert/calibration/store.hpp"

namespace clearcert::calibration {

class HealthMonitor {
 public:
  static constexpr std::chrono::milliseconds kInterval{500};

  // `probed` (optional) hears every probe: whether the store answered, and how long it took.
  using Probed = std::function<void(bool available, std::chrono::steady_clock::duration)>;
  HealthMonitor(ResidualStore& store, grpc::HealthCheckServiceInterface& health,
                Probed probed = {});
  ~HealthMonitor();  // stops probing (it waits for a probe in progress)
  HealthMonitor(const HealthMonitor&) = delete;
  HealthMonitor& operator=(const HealthMonitor&) = delete;

 private:
  void probe();

  ResidualStore& store_;
  grpc::HealthCheckServiceInterface& health_;
  Probed probed_;
  std::optional<bool> serving_;  // as last reported; only the probing thread touches it
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace clearcert::calibration
