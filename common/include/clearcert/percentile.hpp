// Percentiles of a sample (Hyndman–Fan type 7, numpy's default) and the percentile interval of
// bootstrap draws. Pure computation; invalid input throws InvalidArgument (error.hpp).
#pragma once

#include <vector>

namespace clearcert {

// The p-th percentile, p in [0, 100], by linear interpolation between order statistics
// (Hyndman–Fan type 7, numpy's default, with numpy's interpolation arithmetic). Throws
// InvalidArgument for empty `values`, a non-finite value (`values[i]`) or p outside [0, 100].
double percentile(std::vector<double> values, double p);

struct PercentileInterval {
  double lower = 0;
  double upper = 0;
};

// The percentiles 50(1 − level) and 50(1 + level) of `draws` (for level 0.95: 2.5 and 97.5,
// exactly). Throws InvalidArgument for empty `draws`, a non-finite draw (`draws[i]`), or a
// level outside (0, 1).
PercentileInterval percentile_interval(std::vector<double> draws, double level);

}  // namespace clearcert
