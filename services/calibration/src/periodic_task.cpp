#include "periodic_task.hpp"

#include <spdlog/spdlog.h>

namespace clearcert::calibration {

PeriodicTask::PeriodicTask(std::string name, std::chrono::milliseconds period,
                           std::function<void()> pass)
    : name_(std::move(name)), period_(period), pass_(std::move(pass)), thread_([this] { run(); }) {}

PeriodicTask::~PeriodicTask() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void PeriodicTask::run() {
  std::unique_lock lock(mutex_);
  while (!stopping_) {
    lock.unlock();
    try {
      pass_();
    } catch (const std::exception& e) {
      spdlog::warn("{} pass failed (tried again in {} ms): {}", name_, period_.count(), e.what());
    }
    lock.lock();
    cv_.wait_for(lock, period_, [this] { return stopping_; });
  }
}

}  // namespace clearcert::calibration
