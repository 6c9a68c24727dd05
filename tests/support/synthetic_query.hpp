// Seeded synthetic planning queries and outcomes (road-like geometry: the ego drives along x,
// agents 2–40 m away with noisy sampled futures), for the evaluator's tests and benchmarks.
// Deterministic for a seed on every machine (a fixed 64-bit generator, no std distributions).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "clearcert/evaluator/messages.hpp"

namespace clearcert::evaluator {

struct SyntheticSize {
  std::size_t candidates = 15;
  std::size_t steps = 41;
  std::size_t agents = 12;
  std::size_t samples = 64;
};

// The planner identity of the synthetic queries: planner_fingerprint of a PlannerConfig
// naming this generator ("synthetic/v1") and the size.
std::string synthetic_planner(const SyntheticSize& size = {});

// The paper-size query by default (15 candidates × 41 steps × 12 agents × 64 samples).
QueryData synthetic_query(std::uint64_t seed, const SyntheticSize& size = {},
                          const std::string& vehicle = "vehicle-0",
                          const std::string& session = "synthetic#0", std::uint32_t window = 0);

// A logged future for the query's agents plus `extra_agents` the predictor did not see.
LoggedData synthetic_outcome(const QueryData& query, std::uint64_t seed,
                             std::size_t extra_agents = 2);

}  // namespace clearcert::evaluator
