#include "clearcert/session_rate.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <string_view>

#include "clearcert/error.hpp"
#include "clearcert/percentile.hpp"
#include "clearcert/rng.hpp"
#include "field.hpp"

namespace clearcert {
namespace {

using detail::element;

constexpr double kZ95 = 1.959963984540054;

// Throws naming `field` unless its length is the other argument's.
void require_same_length(std::size_t length, std::string_view field, std::size_t other_length,
                         std::string_view others) {
  if (length == other_length) return;
  throw InvalidArgument(std::string(field), std::string("length differs from ")
                                                .append(others)
                                                .append(" (")
                                                .append(std::to_string(length))
                                                .append(" vs ")
                                                .append(std::to_string(other_length))
                                                .append(")"));
}

// Draws of validated inputs.
std::vector<double> draw_ratios(std::span<const double> numerator,
                                std::span<const double> denominator, std::size_t resamples,
                                std::uint64_t seed) {
  const std::size_t n = numerator.size();
  Rng rng(seed);
  std::vector<double> out(resamples);
  for (double& draw : out) {
    double top = 0, bottom = 0;
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = rng.below(n);
      top += numerator[i];
      bottom += denominator[i];
    }
    draw = top / bottom;
  }
  return out;
}

// Wilson's bounds over the sessions, 0 or all of them successes: see window_rate.
WindowRate over_sessions(WindowRate out, std::size_t sessions) {
  const Proportion p = wilson_interval(out.rate.successes == 0 ? 0 : sessions, sessions);
  out.rate.lower = p.lower;
  out.rate.upper = p.upper;
  out.interval.kind = IntervalKind::kWilsonOverSessions;
  return out;
}

}  // namespace

std::vector<double> session_ratio_draws(std::span<const double> numerator,
                                        std::span<const double> denominator, std::size_t resamples,
                                        std::uint64_t seed) {
  require_same_length(denominator.size(), "denominator", numerator.size(), "numerator's");
  require(!numerator.empty(), "numerator", "must not be empty");
  for (std::size_t i = 0; i < numerator.size(); ++i) {
    require_finite(numerator[i], element("numerator", i));
    require(std::isfinite(denominator[i]) && denominator[i] > 0, element("denominator", i),
            "must be finite and > 0");
  }
  require(resamples > 0, "resamples", "must be positive");
  return draw_ratios(numerator, denominator, resamples, seed);
}

std::string_view interval_name(IntervalKind kind) {
  switch (kind) {
    case IntervalKind::kWilson:
      return "wilson";
    case IntervalKind::kSessionBootstrap:
      return "session_bootstrap";
    case IntervalKind::kWilsonOverSessions:
      return "wilson_over_sessions";
    case IntervalKind::kSessionLinearized:
      return "session_linearized";
  }
  return "wilson";
}

WindowRate window_rate(std::span<const std::size_t> successes, std::span<const std::size_t> windows,
                       std::size_t resamples, std::uint64_t seed) {
  require_same_length(successes.size(), "successes", windows.size(), "windows'");
  require(!windows.empty(), "windows", "must not be empty");
  require(resamples > 0, "resamples", "must be positive");
  std::size_t total_successes = 0, total_windows = 0;
  bool one_each = true;
  for (std::size_t i = 0; i < windows.size(); ++i) {
    require(windows[i] > 0, element("windows", i), "must be positive");
    require(successes[i] <= windows[i], element("successes", i),
            std::string("must not exceed ").append(element("windows", i)));
    total_successes += successes[i];
    total_windows += windows[i];
    one_each = one_each && windows[i] == 1;
  }
  WindowRate out;
  out.rate = wilson_interval(total_successes, total_windows);
  out.interval.sessions = windows.size();
  if (one_each) return out;
  if (total_successes == 0 || total_successes == total_windows) {
    return over_sessions(out, windows.size());
  }

  const std::vector<double> top(successes.begin(), successes.end());
  const std::vector<double> bottom(windows.begin(), windows.end());
  const PercentileInterval i = percentile_interval(draw_ratios(top, bottom, resamples, seed), 0.95);
  out.rate.lower = i.lower;
  out.rate.upper = i.upper;
  out.interval.kind = IntervalKind::kSessionBootstrap;
  out.interval.resamples = resamples;
  return out;
}

void SessionRateSums::add(std::uint64_t session_successes, std::uint64_t session_windows) {
  require(session_windows > 0, "windows", "must be positive");
  require(session_successes <= session_windows, "successes", "must not exceed windows");
  sessions += 1;
  windows += session_windows;
  successes += session_successes;
  successes_squared += session_successes * session_successes;
  successes_windows += session_successes * session_windows;
  windows_squared += session_windows * session_windows;
}

WindowRate linearized_window_rate(const SessionRateSums& s) {
  // Each sum bounds the next as it must when it comes from sessions with 0 ≤ c_i ≤ n_i, n_i ≥ 1.
  require(s.successes <= s.windows, "successes", "must not exceed windows");
  require(s.windows >= s.sessions && (s.sessions == 0) == (s.windows == 0), "windows",
          "must be at least sessions, and 0 exactly when sessions is");
  require(s.windows_squared >= s.windows, "windows_squared", "must be at least windows");
  require(s.successes_squared >= s.successes && s.successes_squared <= s.successes_windows,
          "successes_squared", "must be in [successes, successes_windows]");
  require(s.successes_windows <= s.windows_squared, "successes_windows",
          "must not exceed windows_squared");
  WindowRate out;
  out.rate = wilson_interval(s.successes, s.windows);
  out.interval.sessions = s.sessions;
  if (s.sessions == 0 || s.windows_squared == s.windows) return out;  // none, or one window each
  if (s.successes == 0 || s.successes == s.windows) return over_sessions(out, s.sessions);
  out.interval.kind = IntervalKind::kSessionLinearized;
  if (s.sessions == 1) {
    out.rate.lower = 0;
    out.rate.upper = 1;
    return out;
  }
  // Σ (c_i − p̂ n_i)², in long double: the three terms are of the size of Σc_i², their sum may
  // be far smaller.
  const long double n = static_cast<long double>(s.windows);
  const long double p = static_cast<long double>(s.successes) / n;
  const long double spread = static_cast<long double>(s.successes_squared) -
                             2 * p * static_cast<long double>(s.successes_windows) +
                             p * p * static_cast<long double>(s.windows_squared);
  const long double sessions = static_cast<long double>(s.sessions);
  const long double variance = std::max(0.0L, spread) * sessions / (sessions - 1) / (n * n);
  const double half = kZ95 * static_cast<double>(std::sqrt(variance));
  out.rate.lower = std::max(0.0, out.rate.value - half);
  out.rate.upper = std::min(1.0, out.rate.value + half);
  return out;
}

}  // namespace clearcert
