#include "retention.hpp"

#include <spdlog/spdlog.h>

namespace clearcert::calibration {

namespace {
constexpr std::int64_t kDayMs = 86'400'000;
}

std::int64_t utc_day(std::int64_t unix_ms) {
  return unix_ms >= 0 ? unix_ms / kDayMs : -((-unix_ms + kDayMs - 1) / kDayMs);
}

std::int64_t first_kept_day(std::int64_t today, int retention_days) {
  return today - retention_days;
}

RetentionTask::RetentionTask(ResidualStore& store, int retention_days,
                             std::chrono::milliseconds period)
    : task_("retention", period, [&store, retention_days] {
        const std::int64_t now = std::chrono::duration_cast<std::chrono::milliseconds>(
                                     std::chrono::system_clock::now().time_since_epoch())
                                     .count();
        const std::int64_t kept = first_kept_day(utc_day(now), retention_days);
        const RetireResult r = store.retire_windows_before(kept);
        if (r.sessions > 0) {
          spdlog::info(
              "retention: retired {} sessions first stored before day {}, {} windows deleted",
              r.sessions, kept, r.windows);
        }
      }) {}

}  // namespace clearcert::calibration
