#include "health.hpp"

#include <spdlog/spdlog.h>

namespace clearcert::calibration {

HealthMonitor::HealthMonitor(ResidualStore& store, grpc::HealthCheckServiceInterface& health,
                             Probed probed)
    : store_(store), health_(health), probed_(std::move(probed)) {
  probe();
  thread_ = std::thread([this] {
    std::unique_lock lock(mutex_);
    while (!cv_.wait_for(lock, kInterval, [&] { return stop_; })) {
      lock.unlock();
      probe();
      lock.lock();
    }
  });
}

HealthMonitor::~HealthMonitor() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void HealthMonitor::probe() {
  std::string why;
  const auto start = std::chrono::steady_clock::now();
  try {
    store_.check_available();
  } catch (const std::exception& e) {
    why = e.what();
  }
  const bool serving = why.empty();
  if (probed_) probed_(serving, std::chrono::steady_clock::now() - start);
  if (serving_ == serving) return;
  health_.SetServingStatus("", serving);
  health_.SetServingStatus("clearcert.v1.Calibration", serving);
  if (serving) {
    if (serving_) spdlog::info("health: SERVING (the store is reachable again)");
  } else {
    spdlog::warn("health: NOT_SERVING: {}", why);
  }
  serving_ = serving;
}

}  // namespace clearcert::calibration
