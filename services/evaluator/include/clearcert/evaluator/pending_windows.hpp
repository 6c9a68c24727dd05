// Windows waiting for their Outcome: per (vehicle, session, window, planner identity) the
// selected trajectory and m̂ of every pipeline that answered the query. One Outcome answers
// the window of every planner identity that asked it (an A/B test on one vehicle). Bounded in size
// and age: the oldest entry is evicted when full, entries older than the TTL expire; both are
// counted (and logged by the service). Thread safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <list>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "clearcert/evaluator/calibration_state.hpp"
#include "clearcert/geometry.hpp"

namespace clearcert::evaluator {

struct WindowKey {
  std::string vehicle;
  std::string session;
  std::uint32_t window = 0;
  std::string planner;  // planner_fingerprint; last, so one window's planners are adjacent
  auto operator<=>(const WindowKey&) const = default;
};

struct PendingSelection {
  std::string fingerprint;
  std::string statistic;
  std::uint32_t selected = 0;
  double plan_time_margin = 0;
  std::vector<Pose> poses;  // the selected candidate's K poses
};

struct PendingWindow {
  std::string planner;
  std::string site;
  double plan_time = 0;
  Box ego_box{};
  std::size_t steps = 0;
  std::vector<PendingSelection> selections;
};

class PendingWindows {
 public:
  PendingWindows(std::size_t capacity, Clock::duration ttl);

  // A repeated key replaces the earlier entry (the planner re-planned the same window).
  void put(const WindowKey& key, PendingWindow window, Clock::time_point now);
  // Removes and returns the window (vehicle, session, window) of every planner identity.
  std::vector<PendingWindow> take(const std::string& vehicle, const std::string& session,
                                  std::uint32_t window);
  // Drops entries older than the TTL; returns how many.
  std::size_t expire(Clock::time_point now);

  std::size_t size() const;
  std::uint64_t evicted() const;  // dropped because full
  std::uint64_t expired() const;  // dropped because too old

 private:
  struct Entry {
    PendingWindow window;
    Clock::time_point added;
    std::list<WindowKey>::iterator order;
  };
  mutable std::mutex mutex_;
  std::size_t capacity_;
  Clock::duration ttl_;
  std::map<WindowKey, Entry> entries_;
  std::list<WindowKey> order_;  // oldest first
  std::uint64_t evicted_ = 0;
  std::uint64_t expired_ = 0;
};

}  // namespace clearcert::evaluator
