// What the stores keep per session on ingest (store.hpp, SessionSummary), as one accumulator
// both back ends fold their newly inserted windows into. Merging is max / min / sum, so two
// accumulators of disjoint window sets merge into the accumulator of their union, in any
// order: that is what lets a store add a batch's windows to a row written by earlier batches.
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>

#include "clearcert/calibration/store.hpp"

namespace clearcert::calibration {

struct SessionAccumulator {
  std::uint64_t windows = 0;
  double unit_score = -std::numeric_limits<double>::infinity();
  double coverage_slack = std::numeric_limits<double>::infinity();
  // The range of plan times, for TimeRange selections (all windows in [start, end)).
  double first_plan_time = std::numeric_limits<double>::infinity();
  double last_plan_time = -std::numeric_limits<double>::infinity();

  // One stored window, with its values as the store reads them back.
  void add(double plan_time_margin, double realized_certified_margin, double realized_distance,
           double plan_time);

  SessionSummary summary() const { return {windows, unit_score, coverage_slack}; }
};

}  // namespace clearcert::calibration
