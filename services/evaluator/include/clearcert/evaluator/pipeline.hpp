// The pipelines one evaluator runs: per planner identity, one per configured statistic, each
// with the fingerprint pipeline_fingerprint(planner, settings) — the one `clearcert replay`
// computes for the same planner and settings — so q̂ calibrated on either side applies only
// to a bit-identical pipeline (Assumption 1).
#pragma once

#include <cstddef>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "clearcert/evaluation.hpp"
#include "clearcert/evaluator/config.hpp"

namespace clearcert::evaluator {

struct Pipeline {
  Statistic statistic{};
  std::string statistic_name;  // statistic_name(statistic), as on the wire
  std::string fingerprint;     // pipeline_fingerprint(planner, settings); empty when unbound
  EvaluationSettings settings{};
};

// The pipelines of one planner identity; `planner` empty gives them unbound (no fingerprint:
// what a query whose planner_fingerprint is rejected is answered with).
std::vector<Pipeline> make_pipelines(const std::string& planner, const PipelineSettings& settings);

// The planner identities an evaluator serves, and their pipelines. Thread safe.
class PlannerRegistry {
 public:
  // `allowed` empty serves any identity, up to `max_planners`.
  PlannerRegistry(PipelineSettings settings, std::vector<std::string> allowed,
                  std::size_t max_planners);

  struct Lookup {
    std::shared_ptr<const std::vector<Pipeline>> pipelines;
    bool added = false;  // first sight of this identity: its calibrations need watching
  };
  // Throws InvalidArgument("planner_fingerprint", …) for an identity not served: not in the
  // allow-list, or a new one when max_planners are served already. `planner` is validated.
  Lookup pipelines_of(const std::string& planner);

  const std::vector<Pipeline>& unbound() const { return unbound_; }

 private:
  PipelineSettings settings_;
  std::vector<std::string> allowed_;
  std::size_t max_planners_;
  std::vector<Pipeline> unbound_;
  std::mutex mutex_;
  std::map<std::string, std::shared_ptr<const std::vector<Pipeline>>> planners_;
};

}  // namespace clearcert::evaluator
