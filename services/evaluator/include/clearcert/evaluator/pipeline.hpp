// The pipelines one evaluator runs: per planner identity, one per configured statistic, each
// with the fingerprint pipeline_fingerprint(planner, settings) — the one `clearcert replay`
// computes for the same planner and settings — so q̂ calibrated on either side applies only
// to a bit-identical pipeline (Assumption 1).
#pragma once

#include <chrono>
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
//
// The allow-list's identities are served for as long as the evaluator runs. Any other identity
// holds one of `max_planners` slots while it queries: one whose last query is older than
// `idle` is released (release_idle, or at once when a new identity would exceed the limit), so
// a planner restarted with another configuration, or a participant that queried once, does
// not hold its slot until the evaluator restarts.
class PlannerRegistry {
 public:
  using Clock = std::chrono::steady_clock;

  // `allowed` empty serves any identity, up to `max_planners`.
  PlannerRegistry(PipelineSettings settings, std::vector<std::string> allowed,
                  std::size_t max_planners, Clock::duration idle = Clock::duration::max());

  struct Released {
    std::string planner;
    std::shared_ptr<const std::vector<Pipeline>> pipelines;
  };
  struct Lookup {
    std::shared_ptr<const std::vector<Pipeline>> pipelines;
    bool added = false;  // first sight of this identity: its calibrations need watching
    std::vector<Released> released;  // idle identities released to make room for it
  };
  // Throws InvalidArgument("planner_fingerprint", …) for an identity not served: not in the
  // allow-list, or a new one when max_planners are served already and none is idle.
  // `planner` is validated.
  Lookup pipelines_of(const std::string& planner, Clock::time_point now = Clock::now());

  // Releases every identity outside the allow-list whose last query is older than `idle`.
  std::vector<Released> release_idle(Clock::time_point now);

  const std::vector<Pipeline>& unbound() const { return unbound_; }

 private:
  struct Served {
    std::shared_ptr<const std::vector<Pipeline>> pipelines;
    Clock::time_point last_query;
  };
  std::vector<Released> release_idle_locked(Clock::time_point now);

  PipelineSettings settings_;
  std::vector<std::string> allowed_;
  std::size_t max_planners_;
  Clock::duration idle_;
  std::vector<Pipeline> unbound_;
  std::mutex mutex_;
  std::map<std::string, Served> planners_;
};

}  // namespace clearcert::evaluator
