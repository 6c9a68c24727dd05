// The coverage monitor (docs/calibration-service.md, "Coverage monitor"; docs/math.md, "Drift
// alarm"). For every fingerprint on which a followed alias is set, it follows the version the
// alias points to on the sessions that began after that version was frozen and are not in its
// calibration set, one unit per session once the session has been quiet (no new window) for
// `quiet_seconds`: exact coverage, certificate rate and unit false certification for each η of
// the version, and a conformal test martingale of the unit scores against the calibration's.
// When the martingale reaches 1/δ the alarm is raised (and stays raised for that version); with
// `canary_sessions` > 0 a candidate version is frozen from the latest units and the alias
// `canary` pointed at it. `production` is never moved.
//
// Every pass is saved with compare-and-set (ResidualStore::save_monitor): replicas sharing a
// database may all run the monitor, and each unit is taken exactly once. A replica that loses a
// race reloads the record. The state survives restarts; only the quiet timers start again.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "clearcert/calibration/config.hpp"
#include "clearcert/calibration/store.hpp"
#include "clearcert/exchangeability.hpp"
#include "monitor_state.hpp"

namespace clearcert::calibration {

// The state of (fingerprint, alias) now: the version the alias points to and its record.
struct MonitorView {
  std::uint64_t version = 0;
  std::uint64_t revision = 0;
  std::int64_t updated_at_unix_ms = 0;
  MonitorState state;
};

// Reads what any replica saved. nullopt when the alias is unset or its version not yet
// followed (the monitor's first pass on it has not run).
std::optional<MonitorView> read_monitor(ResidualStore& store, const std::string& fingerprint,
                                        const std::string& alias);

// The view as GetMonitor reports it: proportions with Wilson intervals, M_n and its maximum.
MonitorReport report_of(const std::string& fingerprint, const std::string& alias,
                        const MonitorView& view);

// θ ∈ (0, 1) for the p-value of `session`: the same on every replica and after a restart.
double tie_breaker(const std::string& fingerprint, const std::string& alias, std::uint64_t version,
                   const std::string& session);

class CoverageMonitor {
 public:
  using Clock = std::function<std::int64_t()>;  // Unix milliseconds
  // Called after each pass for every followed (fingerprint, alias), with this replica's view
  // (the metrics).
  using OnUpdate = std::function<void(const std::string& fingerprint, const std::string& alias,
                                      const MonitorView& view)>;
  // Called after a candidate version was frozen and `canary` moved (watch streams to wake).
  using OnCanary = std::function<void()>;

  CoverageMonitor(ResidualStore& store, MonitorConfig config, Clock clock = {},
                  OnUpdate on_update = {}, OnCanary on_canary = {});

  // One pass over every followed (fingerprint, alias); returns the units it took. One caller
  // at a time.
  std::size_t run_pass();

  // The session summaries the last pass read. A pass reads the sessions created since about a
  // minute before the previous pass and those not yet taken, not every session since the
  // freeze (the first passes after a version is followed read those).
  std::size_t sessions_read() const { return sessions_read_; }

  // The taken sessions this replica holds so as not to take them again, over every follower: a
  // pass re-reads only the last minute's sessions and its pending ones, so it holds the units
  // of a loaded record until its first pass past a minute, and the ones it takes for about a
  // minute, not every unit since the freeze.
  std::size_t sessions_held() const;

 private:
  struct Follower {
    std::uint64_t version = 0;
    MonitorRecord record;  // as last saved (units not kept here)
    MonitorState state;
    std::optional<ConformalTestMartingale> martingale;
    std::vector<std::string> calibration_sessions;  // ascending
    // Taken sessions a pass may read again: the record's, by name, until a pass reads above a
    // mark (their ids are at or below it); those taken since, by id, until the mark is past
    // them.
    std::vector<std::string> taken_before_load;  // ascending
    std::set<std::uint64_t> taken_ids;
    std::vector<MonitorUnit> recent;  // the last canary_sessions units, in order
    // Sessions not yet taken, by store id: their summary as last read, and since when its
    // window count has not changed.
    struct Pending {
      std::string session;
      SessionSummary summary;
      std::int64_t since = 0;
    };
    std::map<std::uint64_t, Pending> pending;
    // (pass time, the largest session id the store had then), for the margin each pass
    // re-reads.
    std::deque<std::pair<std::int64_t, std::uint64_t>> marks;
  };

  std::size_t follow(const std::string& fingerprint, const std::string& alias,
                     std::uint64_t version);
  // Loads the record of `version`, or starts one. false when the version is gone.
  bool load(Follower& f, const std::string& fingerprint, const std::string& alias,
            std::uint64_t version);
  void freeze_canary(Follower& f, const std::string& fingerprint, const std::string& alias);

  ResidualStore& store_;
  MonitorConfig config_;
  Clock clock_;
  OnUpdate on_update_;
  OnCanary on_canary_;
  std::map<std::pair<std::string, std::string>, Follower> followers_;
  std::size_t sessions_read_ = 0;
};

}  // namespace clearcert::calibration
