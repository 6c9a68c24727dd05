// Statistics of the closed-loop clearance diagnostic (the paper's "Safety clearance diagnostic"
// table): per-rollout clearance summaries and a paired, session-clustered bootstrap of the
// native-vs-proposed difference. The interval of a rate over windows when a session has several
// (window_rate), and the percentiles, are the core's (clearcert/session_rate.hpp, percentile.hpp).
//
// A clearance trace holds, per executed frame, the exact OBB signed distance d* of the ego to
// its closest agent; +inf marks a frame with no agent. Such frames carry no clearance
// information, so they are left out of every statistic, denominators included: an exposure is
// the share of frames *with an agent* whose d* is strictly below the threshold (d* == 0 is
// touching, not overlap). This keeps a rollout's exposure independent of how long the ego
// drove alone. -inf and NaN are never valid distances and are rejected.
//
// The bootstrap resamples sessions (the exchangeability units), not frames, and keeps each
// session's native and proposed values together, so session-to-session variation common to both
// arms cancels. Draws come from the project's portable Rng: the same inputs and seed give the
// same interval on every platform (the core's session_ratio_draws). Invalid input throws
// InvalidArgument (error.hpp) before any work is done.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "clearcert/percentile.hpp"
#include "clearcert/session_rate.hpp"

namespace clearcert::replay {

struct ClearanceSummary {
  double minimum = 0;      // min d* over frames with an agent
  double p5 = 0;           // percentile(d*, 5) over those frames
  double overlap = 0;      // share of those frames with d* < 0
  double below_half = 0;   // share with d* < 0.5 m
  double below_one = 0;    // share with d* < 1.0 m
  std::size_t frames = 0;  // frames with an agent (the denominator of the shares)
};

// nullopt when no frame has an agent. Throws InvalidArgument ("trace[i]") for NaN or -inf.
std::optional<ClearanceSummary> summarize_clearance(std::span<const double> trace);

struct PairedDifference {
  double native_mean = 0;
  double proposed_mean = 0;
  double difference = 0;  // proposed_mean - native_mean
  double lower = 0;       // percentile interval of the bootstrap differences at `level`
  double upper = 0;
  std::size_t sessions = 0;
  std::size_t resamples = 0;
};

// The mean differences (proposed - native) of `resamples` resamples of sessions drawn with
// replacement by Rng(seed), in draw order: the distribution paired_bootstrap takes its interval
// from. `native[i]` and `proposed[i]` are the same session's values; all must be finite.
// Throws InvalidArgument naming the argument: "proposed" when the lengths differ, "native" when
// empty, "native[i]" / "proposed[i]" when not finite, "resamples" when zero.
std::vector<double> paired_bootstrap_differences(std::span<const double> native,
                                                 std::span<const double> proposed,
                                                 std::size_t resamples, std::uint64_t seed);

// Means, their difference and its percentile interval: percentile() of the bootstrap
// differences at 50(1 - level) and 50(1 + level). Deterministic in the inputs and the seed.
// Throws as paired_bootstrap_differences does, and names "level" unless 0 < level < 1.
PairedDifference paired_bootstrap(std::span<const double> native, std::span<const double> proposed,
                                  std::size_t resamples, std::uint64_t seed, double level = 0.95);

}  // namespace clearcert::replay
