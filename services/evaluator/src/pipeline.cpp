#include "clearcert/evaluator/pipeline.hpp"

#include <algorithm>

#include "clearcert/error.hpp"
#include "clearcert/fingerprint.hpp"

namespace clearcert::evaluator {

std::vector<Pipeline> make_pipelines(const std::string& planner, const PipelineSettings& settings) {
  std::vector<Pipeline> out;
  for (const Statistic& s : settings.statistics) {
    const EvaluationSettings evaluation{s, settings.margin, settings.selector};
    out.push_back({s, statistic_name(s),
                   planner.empty() ? std::string() : pipeline_fingerprint(planner, evaluation),
                   evaluation});
  }
  return out;
}

PlannerRegistry::PlannerRegistry(PipelineSettings settings, std::vector<std::string> allowed,
                                 std::size_t max_planners, Clock::duration idle)
    : settings_(std::move(settings)),
      allowed_(std::move(allowed)),
      max_planners_(max_planners),
      idle_(idle),
      unbound_(make_pipelines("", settings_)) {}

PlannerRegistry::Lookup PlannerRegistry::pipelines_of(const std::string& planner,
                                                      Clock::time_point now) {
  std::lock_guard lock(mutex_);
  if (auto it = planners_.find(planner); it != planners_.end()) {
    it->second.last_query = now;
    return {it->second.pipelines, false, {}};
  }
  validate_fingerprint(planner, "planner_fingerprint");
  if (!allowed_.empty()) {
    require(std::find(allowed_.begin(), allowed_.end(), planner) != allowed_.end(),
            "planner_fingerprint",
            planner + " is not a planner this evaluator serves (config planners)");
  }
  Lookup out;
  if (planners_.size() >= max_planners_) out.released = release_idle_locked(now);
  require(planners_.size() < max_planners_, "planner_fingerprint",
          planner + " would be planner identity " + std::to_string(planners_.size() + 1) +
              ", more than the limit " + std::to_string(max_planners_) +
              " (config limits.max_planners); a served identity frees its slot after "
              "limits.planner_idle_seconds without a query");
  out.pipelines = std::make_shared<const std::vector<Pipeline>>(make_pipelines(planner, settings_));
  out.added = true;
  planners_.emplace(planner, Served{out.pipelines, now});
  return out;
}

std::vector<PlannerRegistry::Released> PlannerRegistry::release_idle(Clock::time_point now) {
  std::lock_guard lock(mutex_);
  return release_idle_locked(now);
}

std::vector<PlannerRegistry::Released> PlannerRegistry::release_idle_locked(Clock::time_point now) {
  std::vector<Released> out;
  for (auto it = planners_.begin(); it != planners_.end();) {
    const bool pinned = std::find(allowed_.begin(), allowed_.end(), it->first) != allowed_.end();
    if (!pinned && now - it->second.last_query >= idle_) {
      out.push_back({it->first, it->second.pipelines});
      it = planners_.erase(it);
    } else {
      ++it;
    }
  }
  return out;
}

}  // namespace clearcert::evaluator
