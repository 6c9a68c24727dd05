// Wakes WatchCalibration streams when a version or an alias changes: a generation counter
// under a mutex and a condition variable, so a change reaches every watcher at once instead of
// being found by polling.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>

namespace clearcert::calibration {

class ChangeNotifier {
 public:
  std::uint64_t generation() const {
    std::lock_guard lock(mutex_);
    return generation_;
  }
  void notify() {
    {
      std::lock_guard lock(mutex_);
      ++generation_;
    }
    cv_.notify_all();
  }
  // Returns when the generation differs from `seen`, on stop(), or after `timeout` (so the
  // caller can check for a cancelled stream); the result is the generation now.
  std::uint64_t wait(std::uint64_t seen, std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex_);
    cv_.wait_for(lock, timeout, [&] { return generation_ != seen || stopped_; });
    return generation_;
  }
  void stop() {
    {
      std::lock_guard lock(mutex_);
      stopped_ = true;
    }
    cv_.notify_all();
  }
  bool stopped() const {
    std::lock_guard lock(mutex_);
    return stopped_;
  }

 private:
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::uint64_t generation_ = 0;
  bool stopped_ = false;
};

}  // namespace clearcert::calibration
