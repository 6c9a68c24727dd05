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
  for (double v : samples) require(!std::isnan(v), "samples", "must not contain NaN");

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
  double sum = 0;
  for (std::size_t i = 0; i < whole; ++i) sum += lowest[i];
  if (fraction > 0) sum += fraction * lowest[whole];
  return sum / tail;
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
