#include "clearcert/replay/clearance_stats.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <tuple>
#include <utility>

#include "clearcert/error.hpp"
#include "clearcert/replay/rng.hpp"

namespace clearcert::replay {
namespace {

std::string indexed(const char* name, std::size_t i) {
  return std::string(name) + "[" + std::to_string(i) + "]";
}

// Type 7 on already sorted, validated values. The two-sided lerp is numpy's (_lerp): it is
// exact at both ends, so a weight near 1 returns b rather than a + (b - a) rounded.
double percentile_sorted(std::span<const double> sorted, double p) {
  const double h = static_cast<double>(sorted.size() - 1) * (p / 100.0);
  const auto lo = static_cast<std::size_t>(std::floor(h));
  if (lo + 1 >= sorted.size()) return sorted.back();
  const double t = h - static_cast<double>(lo);
  const double a = sorted[lo];
  const double b = sorted[lo + 1];
  const double diff = b - a;
  return t >= 0.5 ? b - diff * (1.0 - t) : a + diff * t;
}

double mean(std::span<const double> values) {
  double sum = 0;
  for (double v : values) sum += v;
  return sum / static_cast<double>(values.size());
}

void validate_pair(std::span<const double> native, std::span<const double> proposed) {
  require(proposed.size() == native.size(), "proposed",
          "length differs from native's (" + std::to_string(proposed.size()) + " vs " +
              std::to_string(native.size()) + ")");
  require(!native.empty(), "native", "must not be empty");
  for (std::size_t i = 0; i < native.size(); ++i) {
    require_finite(native[i], indexed("native", i));
    require_finite(proposed[i], indexed("proposed", i));
  }
}

// The ratio Σ numerator / Σ denominator over each of `resamples` resamples of the sessions
// drawn with replacement by Rng(seed), in draw order. Every session bootstrap here is one: a
// mean is the ratio with denominators 1 (their sum, n, is exact), a rate over windows the one
// with the session's window count.
std::vector<double> ratio_draws(std::span<const double> numerator,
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

std::vector<double> draw_differences(std::span<const double> native,
                                     std::span<const double> proposed, std::size_t resamples,
                                     std::uint64_t seed) {
  // Differencing per session first is what makes the bootstrap paired, and it also makes a
  // constant shift come out exact instead of as a difference of two noisy resampled means.
  std::vector<double> per_session(native.size());
  for (std::size_t i = 0; i < native.size(); ++i) per_session[i] = proposed[i] - native[i];
  const std::vector<double> ones(per_session.size(), 1.0);
  return ratio_draws(per_session, ones, resamples, seed);
}

// The percentile interval at `level` of the sorted draws.
std::pair<double, double> percentile_interval(std::span<const double> sorted, double level) {
  // 50 - 50 * level rather than 100 * (1 - level) / 2: for level 0.95 it is exactly 2.5.
  return {percentile_sorted(sorted, 50.0 - 50.0 * level),
          percentile_sorted(sorted, 50.0 + 50.0 * level)};
}

}  // namespace

std::optional<ClearanceSummary> summarize_clearance(std::span<const double> trace) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < trace.size(); ++i) {
    require(!std::isnan(trace[i]) && trace[i] != -kInf, indexed("trace", i),
            "must be a distance or +inf (no agent)");
  }
  std::vector<double> present;
  present.reserve(trace.size());
  for (double d : trace) {
    if (d != kInf) present.push_back(d);
  }
  if (present.empty()) return std::nullopt;

  std::sort(present.begin(), present.end());
  const auto share_below = [&](double threshold) {
    const auto count =
        std::lower_bound(present.begin(), present.end(), threshold) - present.begin();
    return static_cast<double>(count) / static_cast<double>(present.size());
  };
  ClearanceSummary s;
  s.minimum = present.front();
  s.p5 = percentile_sorted(present, 5.0);
  s.overlap = share_below(0.0);
  s.below_half = share_below(0.5);
  s.below_one = share_below(1.0);
  s.frames = present.size();
  return s;
}

double percentile(std::vector<double> values, double p) {
  require(!values.empty(), "values", "must not be empty");
  for (std::size_t i = 0; i < values.size(); ++i) require_finite(values[i], indexed("values", i));
  require(p >= 0.0 && p <= 100.0, "p", "must be in [0, 100]");
  std::sort(values.begin(), values.end());
  return percentile_sorted(values, p);
}

std::vector<double> paired_bootstrap_differences(std::span<const double> native,
                                                 std::span<const double> proposed,
                                                 std::size_t resamples, std::uint64_t seed) {
  validate_pair(native, proposed);
  require(resamples > 0, "resamples", "must be positive");
  return draw_differences(native, proposed, resamples, seed);
}

PairedDifference paired_bootstrap(std::span<const double> native, std::span<const double> proposed,
                                  std::size_t resamples, std::uint64_t seed, double level) {
  validate_pair(native, proposed);
  require(resamples > 0, "resamples", "must be positive");
  require(level > 0.0 && level < 1.0, "level", "must be in (0, 1)");

  std::vector<double> draws = draw_differences(native, proposed, resamples, seed);
  std::sort(draws.begin(), draws.end());
  PairedDifference out;
  out.native_mean = mean(native);
  out.proposed_mean = mean(proposed);
  out.difference = out.proposed_mean - out.native_mean;
  std::tie(out.lower, out.upper) = percentile_interval(draws, level);
  out.sessions = native.size();
  out.resamples = resamples;
  return out;
}

std::string_view interval_name(IntervalKind kind) {
  switch (kind) {
    case IntervalKind::kWilson:
      return "wilson";
    case IntervalKind::kSessionBootstrap:
      return "session_bootstrap";
    case IntervalKind::kWilsonOverSessions:
      return "wilson_over_sessions";
  }
  return "wilson";
}

WindowRate window_rate(std::span<const std::size_t> successes, std::span<const std::size_t> windows,
                       std::size_t resamples, std::uint64_t seed) {
  require(successes.size() == windows.size(), "successes",
          "length differs from windows' (" + std::to_string(successes.size()) + " vs " +
              std::to_string(windows.size()) + ")");
  require(!windows.empty(), "windows", "must not be empty");
  require(resamples > 0, "resamples", "must be positive");
  std::size_t total_successes = 0, total_windows = 0;
  bool one_each = true;
  for (std::size_t i = 0; i < windows.size(); ++i) {
    require(windows[i] > 0, indexed("windows", i), "must be positive");
    require(successes[i] <= windows[i], indexed("successes", i),
            "must not exceed windows[" + std::to_string(i) + "]");
    total_successes += successes[i];
    total_windows += windows[i];
    one_each = one_each && windows[i] == 1;
  }
  WindowRate out;
  out.rate = wilson_interval(total_successes, total_windows);
  out.interval.sessions = windows.size();
  if (one_each) return out;
  if (total_successes == 0 || total_successes == total_windows) {
    const std::size_t n = windows.size();
    const Proportion over_sessions = wilson_interval(total_successes == 0 ? 0 : n, n);
    out.rate.lower = over_sessions.lower;
    out.rate.upper = over_sessions.upper;
    out.interval.kind = IntervalKind::kWilsonOverSessions;
    return out;
  }

  std::vector<double> top(successes.begin(), successes.end());
  std::vector<double> bottom(windows.begin(), windows.end());
  std::vector<double> draws = ratio_draws(top, bottom, resamples, seed);
  std::sort(draws.begin(), draws.end());
  std::tie(out.rate.lower, out.rate.upper) = percentile_interval(draws, 0.95);
  out.interval.kind = IntervalKind::kSessionBootstrap;
  out.interval.resamples = resamples;
  return out;
}

}  // namespace clearcert::replay
