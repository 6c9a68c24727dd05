#include "clearcert/replay/clearance_stats.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "clearcert/error.hpp"

namespace clearcert::replay {
namespace {

std::string indexed(const char* name, std::size_t i) {
  return std::string(name) + "[" + std::to_string(i) + "]";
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

std::vector<double> draw_differences(std::span<const double> native,
                                     std::span<const double> proposed, std::size_t resamples,
                                     std::uint64_t seed) {
  // Differencing per session first is what makes the bootstrap paired, and it also makes a
  // constant shift come out exact instead of as a difference of two noisy resampled means.
  std::vector<double> per_session(native.size());
  for (std::size_t i = 0; i < native.size(); ++i) per_session[i] = proposed[i] - native[i];
  const std::vector<double> ones(per_session.size(), 1.0);
  return session_ratio_draws(per_session, ones, resamples, seed);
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
  s.p5 = percentile(present, 5.0);
  s.overlap = share_below(0.0);
  s.below_half = share_below(0.5);
  s.below_one = share_below(1.0);
  s.frames = present.size();
  return s;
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

  const PercentileInterval interval =
      percentile_interval(draw_differences(native, proposed, resamples, seed), level);
  PairedDifference out;
  out.native_mean = mean(native);
  out.proposed_mean = mean(proposed);
  out.difference = out.proposed_mean - out.native_mean;
  out.lower = interval.lower;
  out.upper = interval.upper;
  out.sessions = native.size();
  out.resamples = resamples;
  return out;
}

}  // namespace clearcert::replay
