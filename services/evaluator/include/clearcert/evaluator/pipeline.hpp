// The fixed pipelines one evaluator runs: one per configured statistic, each with the
// fingerprint that `clearcert replay` computes for the same settings (replay::pipeline_config),
// so q̂ calibrated on either side applies only to a bit-identical pipeline (Assumption 1).
#pragma once

#include <string>
#include <vector>

#include "clearcert/evaluation.hpp"
#include "clearcert/replay/config.hpp"

namespace clearcert::evaluator {

struct Pipeline {
  Statistic statistic{};
  std::string statistic_name;  // statistic_name(statistic), as on the wire
  std::string fingerprint;     // pipeline_fingerprint(pipeline_config(config, statistic))
  EvaluationSettings settings{};
};

std::vector<Pipeline> make_pipelines(const replay::ReplayConfig& config);

}  // namespace clearcert::evaluator
