// Plan-time statistics of section IV-A: what m̂ is for one candidate, given its certified
// margin under the nominal future Ô_0 and under N sampled futures Ô_1..Ô_N.
#pragma once

#include <span>
#include <string>

namespace clearcert {

// Empirical lower-tail CVaR_β: the mean of the lowest β·N samples, the sample at the boundary
// weighted by the fractional part of β·N. CVaR_1 is the mean; for β·N < 1 it is the minimum.
// Finite samples give a finite mean, within rounding of the tail's lowest and highest sample.
// Throws InvalidArgument for no samples, a NaN sample, or β outside (0, 1]. +∞ samples (no
// agent present) are allowed, and so is −∞: a tail holding an infinity has it as its mean
// (−∞ before +∞), never NaN.
double lower_cvar(std::span<const double> samples, double beta);

enum class StatisticKind { kNominal, kCvar };

struct Statistic {
  StatisticKind kind = StatisticKind::kNominal;
  double beta = 1.0;  // only for kCvar
};

// "nominal", or "cvar" followed by β with two decimals ("cvar0.30"): the name used on the
// wire, in the database and in reports.
std::string statistic_name(const Statistic& statistic);
// Inverse of statistic_name; also accepts β written otherwise ("cvar0.3", "cvar3e-1"), but
// not a β with more than two decimals ("cvar0.095": its name would be cvar0.10's). Throws
// InvalidArgument.
Statistic parse_statistic(const std::string& name);
void validate(const Statistic& statistic);

// m̂: the nominal margin for kNominal, lower_cvar(sample_margins, β) for kCvar.
double plan_time_statistic(const Statistic& statistic, double nominal_margin,
                           std::span<const double> sample_margins);

}  // namespace clearcert
