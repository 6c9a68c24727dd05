// Retention of raw residual windows (docs/calibration-service.md, "Retention"): the day a
// session belongs to, the first day a retention keeps, and the server's periodic pass that
// retires older sessions (ResidualStore::retire_windows_before).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>

#include "clearcert/calibration/store.hpp"

namespace clearcert::calibration {

// Days since the Unix epoch (UTC) of a time in Unix milliseconds, rounded down.
std::int64_t utc_day(std::int64_t unix_ms);

// With `retention_days` = N >= 1, a session first stored on day d keeps its windows through
// day d + N: on day `today` the first day kept is today − N.
std::int64_t first_kept_day(std::int64_t today, int retention_days);

// Runs a retention pass at start and then every `period` on a thread of its own, until
// destroyed. A failed pass is logged and tried again at the next period.
class RetentionTask {
 public:
  RetentionTask(ResidualStore& store, int retention_days, std::chrono::milliseconds period);
  ~RetentionTask();
  RetentionTask(const RetentionTask&) = delete;
  RetentionTask& operator=(const RetentionTask&) = delete;

 private:
  void run();

  ResidualStore& store_;
  int retention_days_;
  std::chrono::milliseconds period_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stopping_ = false;
  std::thread thread_;  // last: starts once the rest is set
};

}  // namespace clearcert::calibration
