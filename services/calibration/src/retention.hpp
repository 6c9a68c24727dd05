// Retention of raw residual windows (docs/calibration-service.md, "Retention"): the day a
// session belongs to, the first day a retention keeps, and the server's periodic pass that
// retires older sessions (ResidualStore::retire_windows_before).
#pragma once

#include <chrono>
#include <cstdint>

#include "clearcert/calibration/store.hpp"
#include "periodic_task.hpp"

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

 private:
  PeriodicTask task_;
};

}  // namespace clearcert::calibration
