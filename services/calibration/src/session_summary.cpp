#include "session_summary.hpp"

#include "clearcert/conformal.hpp"

namespace clearcert::calibration {

namespace {

// Both stores read a stored −0.0 back as 0.0 (SQLite keeps an integral REAL as an integer; the
// PostgreSQL store drops the sign to match): a summary is of the values as read back.
double as_read(double value) { return value == 0 ? 0.0 : value; }

}  // namespace

void SessionAccumulator::add(double plan_time_margin, double realized_certified_margin,
                             double realized_distance, double plan_time) {
  plan_time_margin = as_read(plan_time_margin);
  realized_certified_margin = as_read(realized_certified_margin);
  realized_distance = as_read(realized_distance);
  ++windows;
  // std::max keeps the first of equal values, as unit_scores does over a unit's windows.
  unit_score = std::max(unit_score, window_residual(plan_time_margin, realized_certified_margin));
  coverage_slack = std::min(coverage_slack, realized_distance - plan_time_margin);
  first_plan_time = std::min(first_plan_time, plan_time);
  last_plan_time = std::max(last_plan_time, plan_time);
}

SessionSummaries summarize_windows(const WindowSet& set) {
  std::vector<SessionAccumulator> units(set.sessions.size());
  for (const StoredWindow& w : set.windows) {
    units.at(w.unit).add(w.plan_time_margin, w.realized_certified_margin, w.realized_distance, 0);
  }
  SessionSummaries out;
  for (std::size_t u = 0; u < units.size(); ++u) {
    if (units[u].windows == 0) continue;  // a session without windows is no unit
    out.sessions.push_back(set.sessions[u]);
    out.summaries.push_back(units[u].summary());
  }
  return out;
}

}  // namespace clearcert::calibration
