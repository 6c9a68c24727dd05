// Rates over windows when the windows come in sessions. The session (the exchangeability unit)
// is the independent trial; the windows of one session share its traffic and its ego, so a
// rate over windows is a rate over dependent trials whenever a session has several, and a
// binomial (Wilson) interval over windows is too narrow. Two intervals that treat the session
// as the unit:
//
// - window_rate: from the per-session counts, a seeded percentile bootstrap over sessions
//   (docs/math.md, "Intervals of the held-out rates");
// - linearized_window_rate: from five running sums, the cluster-robust (linearized) variance
//   of the ratio estimator, for a state that keeps counts and not sessions (the calibration
//   service's coverage monitor).
//
// Draws come from the portable Rng (rng.hpp): the same inputs and seed give the same interval
// on every platform. Pure computation; invalid input throws InvalidArgument (error.hpp) before
// any work is done.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "clearcert/conformal.hpp"

namespace clearcert {

// Resamples of a session bootstrap where no setting chooses them: the open-loop replay's, the
// default of closed_loop.bootstrap_resamples and the calibration service's EvaluateVersion.
inline constexpr std::size_t kDefaultBootstrapResamples = 2000;

// How a rate over windows resamples sessions when a session has several windows.
struct SessionBootstrap {
  std::size_t resamples = kDefaultBootstrapResamples;
  std::uint64_t seed = 0;
};

// The ratio Σ numerator / Σ denominator over each of `resamples` resamples of the sessions
// drawn with replacement by Rng(seed), in draw order: session i contributes numerator[i] and
// denominator[i] each time it is drawn. A mean over sessions is the ratio with denominators 1,
// a rate over windows the one with the session's window count. Throws InvalidArgument naming
// "denominator" (length differs from numerator's), "numerator" (empty), "numerator[i]" (not
// finite), "denominator[i]" (not finite and > 0) or "resamples" (zero).
std::vector<double> session_ratio_draws(std::span<const double> numerator,
                                        std::span<const double> denominator, std::size_t resamples,
                                        std::uint64_t seed);

// Which 95 % interval a rate carries.
enum class IntervalKind {
  kWilson,              // binomial: the trials are independent (one window per session)
  kSessionBootstrap,    // percentile bootstrap over sessions (several dependent windows each)
  kWilsonOverSessions,  // binomial over sessions, each one trial: see window_rate
  kSessionLinearized,   // normal interval, cluster-robust variance: see linearized_window_rate
};
// "wilson", "session_bootstrap", "wilson_over_sessions", "session_linearized": the names
// results.json and the calibration service write.
std::string_view interval_name(IntervalKind kind);

struct RateInterval {
  IntervalKind kind = IntervalKind::kWilson;
  std::size_t sessions = 0;   // that the rate's windows come from
  std::size_t resamples = 0;  // 0 unless a session bootstrap
};

// A rate over windows: `rate` holds the counts, the value and the bounds of `interval`.
struct WindowRate {
  Proportion rate;
  RateInterval interval;
};

// Σ successes / Σ windows over sessions, where session i has windows[i] ≥ 1 windows of which
// successes[i] count. When every session has one window the windows are the sessions, which
// are exchangeable, and the interval is Wilson's. Otherwise the windows of a session share its
// traffic and its ego, so they are not independent trials and Wilson's interval over windows
// would be too narrow; the interval is then the percentile interval (percentile_interval at
// 0.95) of session_ratio_draws(successes, windows, resamples, seed): each resampled session
// brings all its windows. With no success, or nothing but, every resample has the same rate
// and that interval would be a point; it is then Wilson's over the sessions (0 or all of them),
// as if each session were one trial: the interval of windows that agree within each session,
// the most dependence can cost. Deterministic in the inputs and the seed. Throws
// InvalidArgument naming "successes" (length differs from windows', or exceeds a session's
// windows), "windows" (empty, or a session without windows) or "resamples" (zero).
WindowRate window_rate(std::span<const std::size_t> successes, std::span<const std::size_t> windows,
                       std::size_t resamples, std::uint64_t seed);

// What linearized_window_rate needs of sessions with c_i successes among n_i windows: five
// sums that a running state can keep, O(1) per session.
struct SessionRateSums {
  std::uint64_t sessions = 0;           // S
  std::uint64_t windows = 0;            // N = Σ n_i
  std::uint64_t successes = 0;          // C = Σ c_i
  std::uint64_t successes_squared = 0;  // Σ c_i²
  std::uint64_t successes_windows = 0;  // Σ c_i n_i
  std::uint64_t windows_squared = 0;    // Σ n_i²
  // Adds one session. Throws InvalidArgument naming "windows" (zero) or "successes" (more
  // than windows).
  void add(std::uint64_t session_successes, std::uint64_t session_windows);
};

// C / N with a 95 % interval that treats the session as the unit, from the sums alone. The
// estimate is a ratio of two session totals; its cluster-robust (linearized, "sandwich")
// variance is
//   V = S / (S − 1) · Σ (c_i − p̂ n_i)² / N²,  p̂ = C / N,
// where Σ (c_i − p̂ n_i)² = Σc_i² − 2 p̂ Σc_i n_i + p̂² Σn_i², and the interval is
// p̂ ± 1.96 √V clipped to [0, 1] (kSessionLinearized). As in window_rate: every session with
// one window (Σn_i² = N) is Wilson's interval over them; no success or nothing but, Wilson's
// over the sessions. A single session with several windows and a rate strictly inside (0, 1)
// has no between-session variation to estimate: [0, 1]. No session: the rate 0 and [0, 1],
// kWilson with no trials, as wilson_interval(0, 0). Throws InvalidArgument naming the field
// of sums that cannot come from sessions (`successes` > `windows`, `windows` < `sessions`,
// `windows_squared` < `windows`, ...).
WindowRate linearized_window_rate(const SessionRateSums& sums);

}  // namespace clearcert
