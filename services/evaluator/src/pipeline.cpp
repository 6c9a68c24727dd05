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
                                 std::size_t max_planners)
    : settings_(std::move(settings)),
      allowed_(std::move(allowed)),
      max_planners_(max_planners),
      unbound_(make_pipelines("", settings_)) {}

PlannerRegistry::Lookup PlannerRegistry::pipelines_of(const std::string& planner) {
  std::lock_guard lock(mutex_);
  if (auto it = planners_.find(planner); it != planners_.end()) return {it->second, false};
  validate_fingerprint(planner, "planner_fingerprint");
  if (!allowed_.empty()) {
    require(std::find(allowed_.begin(), allowed_.end(), planner) != allowed_.end(),
            "planner_fingerprint",
            planner + " is not a planner this evaluator serves (config planners)");
  }
  require(planners_.size() < max_planners_, "planner_fingerprint",
          planner + " would be planner identity " + std::to_string(planners_.size() + 1) +
              ", more than the limit " + std::to_string(max_planners_) +
              " (config limits.max_planners)");
  auto pipelines =
      std::make_shared<const std::vector<Pipeline>>(make_pipelines(planner, settings_));
  planners_.emplace(planner, pipelines);
  return {pipelines, true};
}

}  // namespace clearcert::evaluator
