#include "clearcert/evaluator/watcher.hpp"

#include <spdlog/spdlog.h>

#include <cmath>

namespace clearcert::evaluator {

VersionUpdate version_update(const calibration::VersionInfo& version, double eta) {
  VersionUpdate u{version.fingerprint, version.statistic, version.version, std::nullopt,
                  version.created_at_unix_ms};
  for (const auto& q : version.quantiles) {
    if (std::abs(q.eta - eta) <= 1e-12) u.q_hat = q.q_hat;
  }
  return u;
}

CalibrationWatcher::CalibrationWatcher(calibration::Client& client, CalibrationState& state,
                                       std::map<std::string, std::string> pipelines,
                                       std::string alias, double eta,
                                       std::chrono::milliseconds reconnect)
    : client_(client),
      state_(state),
      pipelines_(std::move(pipelines)),
      alias_(std::move(alias)),
      eta_(eta),
      reconnect_(reconnect) {
  for (const auto& [fingerprint, statistic] : pipelines_) ended_[fingerprint] = true;
  thread_ = std::thread([this] { run(); });
}

void CalibrationWatcher::watch(const std::string& fingerprint, const std::string& statistic) {
  {
    std::lock_guard lock(mutex_);
    if (!pipelines_.emplace(fingerprint, statistic).second) return;
    ended_[fingerprint] = true;  // the run loop starts it, without the reconnect hold-off
    fresh_ = true;
  }
  wake_.notify_all();
}

void CalibrationWatcher::unwatch(const std::string& fingerprint) {
  {
    std::lock_guard lock(mutex_);
    if (pipelines_.erase(fingerprint) == 0) return;
    ended_.erase(fingerprint);
    quiet_.erase(fingerprint);
    retired_.push_back(fingerprint);
    fresh_ = true;
  }
  wake_.notify_all();
}

CalibrationWatcher::~CalibrationWatcher() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
  for (auto& [fingerprint, watch] : watches_) {
    if (watch) watch->cancel();
  }
  watches_.clear();  // waits for the streams' callbacks to finish
}

void CalibrationWatcher::start(const std::string& fingerprint) {
  auto on_version = [this, fingerprint](const calibration::VersionInfo& v) {
    const VersionUpdate u = version_update(v, eta_);
    {
      std::lock_guard lock(mutex_);
      if (pipelines_.count(fingerprint) == 0) return;  // unwatched while it arrived
      quiet_[fingerprint] = false;
    }
    state_.stream_up(fingerprint);
    if (!state_.apply(fingerprint, u)) {
      spdlog::error(
          "calibration: refused version {} of fingerprint {} statistic {} on the "
          "stream of {}",
          v.version, v.fingerprint, v.statistic, fingerprint);
      return;
    }
    spdlog::info("calibration: {} ({}) now at version {} ({}), q_hat {}", fingerprint, v.statistic,
                 v.version, alias_,
                 u.q_hat ? std::to_string(*u.q_hat) : std::string("none for this eta"));
  };
  auto on_end = [this, fingerprint](calibration::StatusCode code, const std::string& message) {
    state_.stream_lost(fingerprint, Clock::now());
    {
      std::lock_guard lock(mutex_);
      if (pipelines_.count(fingerprint) == 0) return;  // unwatched: not to be restarted
      ended_[fingerprint] = true;
      // Log a lost stream once, not every reconnect attempt while the service is down.
      if (code == calibration::StatusCode::kOk && !quiet_[fingerprint]) {
        // A clean end is the server closing the stream (it is stopping), not an error of ours.
        spdlog::warn("calibration: the server closed the watch of {}; reconnecting every {} ms",
                     fingerprint, reconnect_.count());
        quiet_[fingerprint] = true;
      } else if (code != calibration::StatusCode::kCancelled && !quiet_[fingerprint]) {
        spdlog::warn("calibration: watch of {} ended ({}): {}; retrying every {} ms", fingerprint,
                     calibration::status_code_name(code), message, reconnect_.count());
        quiet_[fingerprint] = true;
      }
    }
    wake_.notify_all();
  };
  watches_[fingerprint] = client_.watch_calibration(fingerprint, alias_, on_version, on_end);
}

void CalibrationWatcher::run() {
  std::unique_lock lock(mutex_);
  while (!stop_) {
    std::vector<std::string> retired;
    retired.swap(retired_);
    lock.unlock();
    for (const auto& fingerprint : retired) {
      if (auto it = watches_.find(fingerprint); it != watches_.end()) {
        if (it->second) it->second->cancel();
        watches_.erase(it);  // waits for its callbacks, which find it unwatched
      }
    }
    lock.lock();
    std::vector<std::string> restart;
    fresh_ = false;
    for (auto& [fingerprint, ended] : ended_) {
      if (ended) {
        restart.push_back(fingerprint);
        ended = false;
      }
    }
    lock.unlock();
    for (const auto& fingerprint : restart) {
      watches_.erase(fingerprint);  // the ended stream (its callbacks are done)
      try {
        start(fingerprint);
      } catch (const std::exception& e) {
        spdlog::warn("calibration: cannot watch {}: {}", fingerprint, e.what());
        std::lock_guard relock(mutex_);
        ended_[fingerprint] = true;
      }
    }
    lock.lock();
    // Wait for a stream to end; then hold off `reconnect` before restarting it.
    wake_.wait(lock, [this] {
      if (stop_ || !retired_.empty()) return true;
      for (const auto& [fingerprint, ended] : ended_) {
        if (ended) return true;
      }
      return false;
    });
    if (!stop_) wake_.wait_for(lock, reconnect_, [this] { return stop_ || fresh_; });
  }
}

}  // namespace clearcert::evaluator
