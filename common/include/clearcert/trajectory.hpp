// Trajectory margins: minima of the pair margins over all evaluated time steps and agents.
//
// An ego trajectory is K poses at a fixed step. A set of agent futures holds F joint futures
// (for a planning query: index 0 the nominal prediction Ô_0, then N samples; for a realized
// outcome: F = 1) of J agents over the same K steps, with a per-(agent, step) validity mask
// because agents appear and disappear. A margin over no valid pair is +∞.
//
// certified_margins is the batched hot path of every planning query: C candidates × F futures
// × J agents × K steps. It returns exactly the minimum of smooth_margin over valid pairs (the
// pruning h_sat − log2/α ≤ h_c ≤ h_sat only skips pairs that cannot be the minimum).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "clearcert/geometry.hpp"

namespace clearcert {

// C ego candidates of K poses each, row-major [candidate][step].
struct EgoCandidates {
  std::size_t count = 0;
  std::size_t steps = 0;
  std::span<const Pose> poses;
  Box box{};
};

// F joint futures of J agents over K steps.
struct AgentFutures {
  std::size_t futures = 0;
  std::size_t agents = 0;
  std::size_t steps = 0;
  std::span<const Pose> poses;          // [future][agent][step]
  std::span<const Box> boxes;           // [agent]
  std::span<const std::uint8_t> valid;  // [agent][step], non-zero = present; empty = all present
};

struct MarginParams {
  Padding padding{};
  double alpha = 10.0;
};

// Checks shapes (spans of the stated sizes, equal K), finiteness and sizes; throws
// InvalidArgument naming the first offending element.
void validate(const EgoCandidates& ego);
void validate(const AgentFutures& agents);
void validate(const MarginParams& params);

// out[c * F + f] = min over valid (j, k) of h_c(candidate c at k, agent j of future f at k).
// `out` must hold C·F values.
void certified_margins(const EgoCandidates& ego, const AgentFutures& agents,
                       const MarginParams& params, std::span<double> out);

// The instruction set certified_margins picked at run time for this machine: "avx512"
// (x86-64-v4), "avx2" (x86-64-v3) or "baseline" (SSE2 / generic). For benchmark reports.
// The environment variable CLEARCERT_KERNEL_ISA=avx2|baseline caps the choice (tests and
// benchmarks use it to run the portable variants); the variants agree to within rounding.
const char* batched_kernel_isa();

// Single-trajectory forms (F must be 1): min over valid (j, k) of h_c, h_sat and d*.
double trajectory_certified_margin(std::span<const Pose> ego, const Box& ego_box,
                                   const AgentFutures& agents, const MarginParams& params);
double trajectory_sat_margin(std::span<const Pose> ego, const Box& ego_box,
                             const AgentFutures& agents, const Padding& padding = {});
double trajectory_signed_distance(std::span<const Pose> ego, const Box& ego_box,
                                  const AgentFutures& agents);

}  // namespace clearcert
