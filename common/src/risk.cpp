#include "clearcert/risk.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "clearcert/error.hpp"
#include "decimal.hpp"

namespace clearcert {

double lower_cvar(std::span<const double> samples, double beta) {
  require(!samples.empty(), "samples", "must not be empty");
  require(std::isfinite(beta) && beta > 0 && beta <= 1, "beta", "must be in (0, 1]");
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (std::isnan(samples[i])) {
      throw InvalidArgument(std::string("samples[").append(std::to_string(i)).append("]"),
                            "must not be NaN");
    }
  }

  // β·N split exactly into whole samples and the fractional one, for β as written (β = 0.3 of
  // 10 samples is 3 whole samples, not 3.0000000000000004).
  const std::size_t n = samples.size();
  const detail::ScaledDecimal tail_count = detail::scale_by_decimal(n, beta);
  const auto whole = static_cast<std::size_t>(tail_count.whole);
  const double fraction = tail_count.fraction;
  const double tail = static_cast<double>(whole) + fraction;
  const std::size_t used = std::min(n, whole + (fraction > 0 ? 1 : 0));

  std::vector<double> lowest(samples.begin(), samples.end());
  std::partial_sort(lowest.begin(), lowest.begin() + static_cast<std::ptrdiff_t>(used),
                    lowest.end());
  // The mean of a tail with an infinite sample is that infinity, −∞ first: a −∞ sample is in
  // every tail, and the last sample used has weight > 0. Summing instead gives −∞ + ∞ = NaN,
  // or (finite samples that overflow to −∞) + ∞ = NaN; finite samples alone cannot.
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (lowest[0] == -kInf) return -kInf;
  if (lowest[used - 1] == kInf) return kInf;
  // β·N < 1: the tail lies within the lowest sample, which is its mean. (Weighting it by β·N
  // and dividing again rounds in subnormals for a tiny β.)
  if (whole == 0) return lowest[0];
  // Summed at a power-of-two scale that brings the largest |sample| of the tail below 2, so
  // that no partial sum overflows: finite samples whose plain sum overflows would have a mean
  // of ±∞, beyond every sample. Scaling by 2^±e is exact (down to normal numbers), so for
  // samples of any realistic size this is bit for bit the plain sum / tail.
  double largest = 0;
  for (std::size_t i = 0; i < used; ++i) largest = std::max(largest, std::abs(lowest[i]));
  const int e = largest < 1 ? 0 : std::ilogb(largest);
  const double down = std::ldexp(1.0, -e);
  double sum = 0;
  for (std::size_t i = 0; i < whole; ++i) sum += lowest[i] * down;
  if (fraction > 0) sum += fraction * (lowest[whole] * down);
  const double mean = sum / tail * std::ldexp(1.0, e);
  // Samples within a few ulps of the largest double: rounding can carry their mean to ±∞.
  if (std::isinf(mean)) return mean > 0 ? lowest[used - 1] : lowest[0];
  return mean;
}

std::string statistic_name(const Statistic& statistic) {
  if (statistic.kind == StatisticKind::kNominal) return "nominal";
  char buf[32];
  std::snprintf(buf, sizeof buf, "cvar%.2f", statistic.beta);
  return buf;
}

Statistic parse_statistic(const std::string& name) {
  if (name == "nominal") return {StatisticKind::kNominal, 1.0};
  constexpr std::string_view prefix = "cvar";
  require(name.rfind(prefix, 0) == 0, "statistic",
          "must be \"nominal\" or \"cvar<beta>\", got \"" + name + "\"");
  double beta = 0;
  const char* first = name.data() + prefix.size();
  const char* last = name.data() + name.size();
  const auto [ptr, ec] = std::from_chars(first, last, beta);
  require(ec == std::errc() && ptr == last, "statistic", "cannot read beta from \"" + name + "\"");
  Statistic s{StatisticKind::kCvar, beta};
  validate(s);
  // Names are two-decimal (statistic_name): a β they cannot write ("cvar0.095") would be
  // reported, stored and looked up as another pipeline's (cvar0.10), so it is no statistic.
  const std::string written = statistic_name(s);
  double written_beta = 0;
  std::from_chars(written.data() + prefix.size(), written.data() + written.size(), written_beta);
  require(written_beta == beta, "statistic.beta",
          "must have at most two decimals, as statistic names write it (" + written +
              " is another statistic)");
  return s;
}

void validate(const Statistic& statistic) {
  if (statistic.kind == StatisticKind::kCvar) {
    require(std::isfinite(statistic.beta) && statistic.beta > 0 && statistic.beta <= 1,
            "statistic.beta", "must be in (0, 1]");
  }
}

double plan_time_statistic(const Statistic& statistic, double nominal_margin,
                           std::span<const double> sample_margins) {
  validate(statistic);
  if (statistic.kind == StatisticKind::kNominal) {
    require(!std::isnan(nominal_margin), "nominal_margin", "must not be NaN");
    return nominal_margin;
  }
  return lower_cvar(sample_margins, statistic.beta);
}

}  // namespace clearcert
