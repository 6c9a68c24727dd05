#include "clearcert/percentile.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <span>
#include <string>
#include <string_view>

#include "clearcert/error.hpp"
#include "field.hpp"

namespace clearcert {
namespace {

using detail::element;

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

void validate_sample(const std::vector<double>& values, std::string_view name) {
  require(!values.empty(), name, "must not be empty");
  for (std::size_t i = 0; i < values.size(); ++i) require_finite(values[i], element(name, i));
}

}  // namespace

double percentile(std::vector<double> values, double p) {
  validate_sample(values, "values");
  require(p >= 0.0 && p <= 100.0, "p", "must be in [0, 100]");
  std::sort(values.begin(), values.end());
  return percentile_sorted(values, p);
}

PercentileInterval percentile_interval(std::vector<double> draws, double level) {
  validate_sample(draws, "draws");
  require(level > 0.0 && level < 1.0, "level", "must be in (0, 1)");
  std::sort(draws.begin(), draws.end());
  // 50 - 50 * level rather than 100 * (1 - level) / 2: for level 0.95 it is exactly 2.5.
  return {percentile_sorted(draws, 50.0 - 50.0 * level),
          percentile_sorted(draws, 50.0 + 50.0 * level)};
}

}  // namespace clearcert
