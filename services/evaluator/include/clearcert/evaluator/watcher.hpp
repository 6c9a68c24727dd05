// Keeps CalibrationState current from the calibration service: one WatchCalibration stream
// per pipeline fingerprint on the configured alias (pipelines of a planner identity seen later
// are added with watch()), restarted after `reconnect` whenever it
// ends. A delivered version is reduced to the q̂ of the configured η and offered to the state,
// which refuses any version of another fingerprint.
#pragma once

#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "clearcert/calibration/client.hpp"
#include "clearcert/evaluator/calibration_state.hpp"

namespace clearcert::evaluator {

// q̂ of `eta` in the version (compared to 1e-12), nullopt when it has none.
VersionUpdate version_update(const calibration::VersionInfo& version, double eta);

class CalibrationWatcher {
 public:
  // `pipelines`: fingerprint → statistic name.
  CalibrationWatcher(calibration::Client& client, CalibrationState& state,
                     std::map<std::string, std::string> pipelines, std::string alias, double eta,
                     std::chrono::milliseconds reconnect);
  ~CalibrationWatcher();

  // Starts watching one more pipeline (no-op for one watched already).
  void watch(const std::string& fingerprint, const std::string& statistic);
  // Stops watching a pipeline: its stream is cancelled and not restarted (no-op for one not
  // watched).
  void unwatch(const std::string& fingerprint);
  CalibrationWatcher(const CalibrationWatcher&) = delete;
  CalibrationWatcher& operator=(const CalibrationWatcher&) = delete;

 private:
  void run();
  void start(const std::string& fingerprint);

  calibration::Client& client_;
  CalibrationState& state_;
  std::map<std::string, std::string> pipelines_;
  std::string alias_;
  double eta_;
  std::chrono::milliseconds reconnect_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false;
  bool fresh_ = false;  // a pipeline was added: start it now, not after `reconnect`
  std::map<std::string, std::unique_ptr<calibration::Watch>> watches_;
  std::map<std::string, bool> ended_;
  std::map<std::string, bool> quiet_;  // the loss was logged already
  std::vector<std::string> retired_;   // unwatched: their streams are to be cancelled
  std::thread thread_;
};

}  // namespace clearcert::evaluator
