// Which q̂ each pipeline may apply right now — the fail-closed policy in one place.
//
// Per pipeline fingerprint the state holds the last calibration version the watch stream
// delivered for it and whether that stream is alive:
//   no version (never received, or the version has no q̂ for the configured η) ⇒ NO_CALIBRATION;
//   a version, stream alive, or lost for at most `stale_after`           ⇒ OK (apply its q̂);
//   a version, stream lost for longer than `stale_after`                 ⇒ STALE_CALIBRATION.
// A version whose fingerprint is not the watched one is refused and never applied. Thread
// safe: the watcher threads write, the query path reads.
#pragma once

#include <chrono>
#include <cstdint>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace clearcert::evaluator {

using Clock = std::chrono::steady_clock;

// A calibration version as it arrives, reduced to what the evaluator applies.
struct VersionUpdate {
  std::string fingerprint;
  std::string statistic;
  std::uint64_t version = 0;
  std::optional<double> q_hat;  // q̂ for the configured η, if the version has that η
  std::int64_t created_at_unix_ms = 0;  // when the version was frozen (0: unknown)
};

enum class CalibrationStatus { kOk, kNoCalibration, kStale };

struct CalibrationView {
  CalibrationStatus status = CalibrationStatus::kNoCalibration;
  std::uint64_t version = 0;                               // 0 = none
  double q_hat = std::numeric_limits<double>::infinity();  // +∞ when none
  std::string reason;                                      // why not OK
  std::int64_t created_at_unix_ms = 0;                     // of `version`; 0 when none
};

class CalibrationState {
 public:
  // `pipelines` maps fingerprint → statistic name of every pipeline served so far.
  CalibrationState(std::map<std::string, std::string> pipelines, Clock::duration stale_after,
                   double eta);

  // Serves one more pipeline (a planner identity seen for the first time), with no version
  // yet; a fingerprint served already is left as it is.
  void add(const std::string& fingerprint, const std::string& statistic);
  // Stops serving a pipeline (its planner identity was released); its version is forgotten.
  void remove(const std::string& fingerprint);

  // Calibration is off (config calibration.enabled: false): no version will ever come, and
  // the reason of NO_CALIBRATION says so.
  void disable();

  // Returns false (and changes nothing) for a version of another fingerprint or statistic.
  bool apply(const std::string& watched_fingerprint, const VersionUpdate& update);
  void stream_up(const std::string& fingerprint);
  void stream_lost(const std::string& fingerprint, Clock::time_point now);

  CalibrationView view(const std::string& fingerprint, Clock::time_point now) const;
  // Fingerprint → statistic name of every pipeline served so far (for metrics and readiness).
  std::map<std::string, std::string> pipelines() const;

 private:
  struct Entry {
    std::string statistic;
    std::optional<VersionUpdate> version;
    bool connected = false;
    Clock::time_point lost_since{};
  };
  mutable std::mutex mutex_;
  std::map<std::string, Entry> entries_;
  Clock::duration stale_after_;
  double eta_;
  bool disabled_ = false;
};

}  // namespace clearcert::evaluator
