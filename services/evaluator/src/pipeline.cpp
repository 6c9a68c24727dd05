#include "clearcert/evaluator/pipeline.hpp"

#include "clearcert/fingerprint.hpp"

namespace clearcert::evaluator {

std::vector<Pipeline> make_pipelines(const replay::ReplayConfig& config) {
  std::vector<Pipeline> out;
  for (const Statistic& s : config.statistics) {
    out.push_back({s, statistic_name(s), pipeline_fingerprint(replay::pipeline_config(config, s)),
                   EvaluationSettings{s, config.margin, config.selector}});
  }
  return out;
}

}  // namespace clearcert::evaluator
