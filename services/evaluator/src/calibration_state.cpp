#include "clearcert/evaluator/calibration_state.hpp"

#include <sstream>

namespace clearcert::evaluator {

CalibrationState::CalibrationState(std::map<std::string, std::string> pipelines,
                                   Clock::duration stale_after, double eta)
    : stale_after_(stale_after), eta_(eta) {
  const auto now = Clock::now();
  for (auto& [fingerprint, statistic] : pipelines) {
    Entry e;
    e.statistic = statistic;
    e.lost_since = now;
    entries_.emplace(fingerprint, std::move(e));
  }
}

void CalibrationState::add(const std::string& fingerprint, const std::string& statistic) {
  std::lock_guard lock(mutex_);
  Entry e;
  e.statistic = statistic;
  e.lost_since = Clock::now();
  entries_.emplace(fingerprint, std::move(e));
}

void CalibrationState::remove(const std::string& fingerprint) {
  std::lock_guard lock(mutex_);
  entries_.erase(fingerprint);
}

void CalibrationState::disable() {
  std::lock_guard lock(mutex_);
  disabled_ = true;
}

bool CalibrationState::apply(const std::string& watched, const VersionUpdate& update) {
  std::lock_guard lock(mutex_);
  auto it = entries_.find(watched);
  if (it == entries_.end() || update.fingerprint != watched ||
      update.statistic != it->second.statistic) {
    return false;  // Assumption 1: another pipeline's q̂ is never applied
  }
  it->second.version = update;
  return true;
}

void CalibrationState::stream_up(const std::string& fingerprint) {
  std::lock_guard lock(mutex_);
  auto it = entries_.find(fingerprint);
  if (it != entries_.end()) it->second.connected = true;
}

void CalibrationState::stream_lost(const std::string& fingerprint, Clock::time_point now) {
  std::lock_guard lock(mutex_);
  auto it = entries_.find(fingerprint);
  if (it == entries_.end() || !it->second.connected) return;
  it->second.connected = false;
  it->second.lost_since = now;
}

std::map<std::string, std::string> CalibrationState::pipelines() const {
  std::lock_guard lock(mutex_);
  std::map<std::string, std::string> out;
  for (const auto& [fingerprint, e] : entries_) out.emplace(fingerprint, e.statistic);
  return out;
}

CalibrationView CalibrationState::view(const std::string& fingerprint,
                                       Clock::time_point now) const {
  std::lock_guard lock(mutex_);
  CalibrationView v;
  auto it = entries_.find(fingerprint);
  if (it == entries_.end()) {
    v.reason = "fingerprint: this evaluator runs no pipeline with fingerprint " + fingerprint;
    return v;
  }
  const Entry& e = it->second;
  if (!e.version) {
    v.reason = disabled_ ? "calibration_version: calibration is disabled on this evaluator "
                           "(config calibration.enabled: false)"
                         : "calibration_version: no version of fingerprint " + fingerprint +
                               " on the watched alias yet";
    return v;
  }
  v.version = e.version->version;
  v.created_at_unix_ms = e.version->created_at_unix_ms;
  if (!e.version->q_hat) {
    std::ostringstream s;
    s << "q_hat: version " << v.version << " has no q̂ for eta " << eta_;
    v.reason = s.str();
    return v;
  }
  v.q_hat = *e.version->q_hat;
  if (!e.connected && now - e.lost_since > stale_after_) {
    v.status = CalibrationStatus::kStale;
    const auto lost = std::chrono::duration_cast<std::chrono::milliseconds>(now - e.lost_since);
    const auto allowed = std::chrono::duration_cast<std::chrono::milliseconds>(stale_after_);
    std::ostringstream s;
    s << "calibration_version: the watch stream of version " << v.version << " was lost "
      << lost.count() / 1000.0 << " s ago (stale after " << allowed.count() / 1000.0 << " s)";
    v.reason = s.str();
    return v;
  }
  v.status = CalibrationStatus::kOk;
  return v;
}

}  // namespace clearcert::evaluator
