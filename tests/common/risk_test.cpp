// risk.hpp: the empirical lower-tail CVaR and the plan-time statistics.
#include "clearcert/risk.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include "test_util.hpp"

namespace clearcert {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(LowerCvar, HandComputedCases) {
  const std::vector<double> m = {5, 1, 4, 2, 3};  // sorted: 1 2 3 4 5
  EXPECT_DOUBLE_EQ(lower_cvar(m, 1.0), 3.0);      // the mean
  EXPECT_DOUBLE_EQ(lower_cvar(m, 0.4), 1.5);      // β·N = 2: mean of {1, 2}
  EXPECT_DOUBLE_EQ(lower_cvar(m, 0.2), 1.0);      // β·N = 1: the minimum
  // β·N = 1.5: (1 + 0.5·2) / 1.5 — the boundary sample weighted by the fractional part.
  EXPECT_DOUBLE_EQ(lower_cvar(m, 0.3), 4.0 / 3.0);
  // β·N = 0.5 < 1: only the minimum, with weight 0.5 / 0.5.
  EXPECT_DOUBLE_EQ(lower_cvar(m, 0.1), 1.0);
  EXPECT_DOUBLE_EQ(lower_cvar(std::vector<double>{7.5}, 0.3), 7.5);
}

TEST(LowerCvar, DecimalBetaCountsWholeSamplesExactly) {
  // 0.3 · 10 is 3.0000000000000004 in floating point; β = 0.3 still means 3 whole samples.
  std::vector<double> m(10);
  std::iota(m.begin(), m.end(), 1.0);
  EXPECT_EQ(lower_cvar(m, 0.3), 2.0);
  EXPECT_EQ(lower_cvar(m, 0.7), 4.0);  // 0.7 · 10 = 7.000000000000001
  std::vector<double> sixty_four(64);
  std::iota(sixty_four.begin(), sixty_four.end(), 0.0);
  // β·N = 19.2: samples 0..18 and 0.2 of sample 19.
  EXPECT_NEAR(lower_cvar(sixty_four, 0.30), (171.0 + 0.2 * 19.0) / 19.2, 1e-13);
  EXPECT_NEAR(lower_cvar(sixty_four, 0.10), (15.0 + 0.4 * 6.0) / 6.4, 1e-13);
}

TEST(LowerCvar, TendsToTheMinimumAsBetaShrinks) {
  const std::vector<double> m = {3, -2, 8, 0.5};
  EXPECT_DOUBLE_EQ(lower_cvar(m, 1e-9), -2.0);
  EXPECT_DOUBLE_EQ(lower_cvar(m, 1e-300), -2.0);
}

TEST(LowerCvar, InfiniteSamplesMeanNoAgent) {
  EXPECT_EQ(lower_cvar(std::vector<double>{kInf, kInf}, 0.5), kInf);
  EXPECT_DOUBLE_EQ(lower_cvar(std::vector<double>{kInf, 1, 2, kInf}, 0.5), 1.5);
  EXPECT_EQ(lower_cvar(std::vector<double>{kInf, 1}, 1.0), kInf);
}

// A −∞ sample (boxes so large that their reach overflows) is in every lower tail. With a +∞
// sample beside it in the tail the sum was −∞ + ∞ = NaN, which the selectors reject: a valid
// planning query was refused naming candidates[i].plan_time_margin (planning_query_fuzz).
TEST(LowerCvar, MinusInfinityInTheTailIsMinusInfinityEvenBesidePlusInfinity) {
  // β·N = 1.2: the lowest sample and 0.2 of the next, which is +∞.
  EXPECT_EQ(lower_cvar(std::vector<double>{kInf, -kInf, kInf, kInf}, 0.3), -kInf);
  EXPECT_EQ(lower_cvar(std::vector<double>{-kInf, kInf}, 1.0), -kInf);  // the mean
  EXPECT_EQ(lower_cvar(std::vector<double>{2, -kInf, 1}, 0.1), -kInf);
  // Finite samples whose sum overflows to −∞, and +∞ in the tail: +∞, not −∞ + ∞.
  constexpr double kHuge = 1.7e308;
  std::vector<double> ten(10, kInf);
  ten[0] = ten[1] = -kHuge;
  EXPECT_EQ(lower_cvar(ten, 0.3), kInf);  // β·N = 3: −1.7e308, −1.7e308, +∞
  ten[2] = -kHuge;
  EXPECT_DOUBLE_EQ(lower_cvar(ten, 0.3), -kHuge);  // their sum overflows, their mean does not
}

// Audit3 D6: with β·N < 1 the tail is part of the lowest sample, but (β·N)·x / (β·N) was
// formed in subnormals (0.708 and 0.667 below for a minimum of 0.7); and finite samples whose
// sum overflows had a mean of ±∞, beyond every sample (+∞ is not conservative).
TEST(LowerCvar, TinyTailsAndHugeSamplesStayWithinTheSamples) {
  const std::vector<double> m = {2, 0.7, 1};
  EXPECT_EQ(lower_cvar(m, 4e-323), 0.7);
  EXPECT_EQ(lower_cvar(m, 5e-324), 0.7);  // the smallest β
  constexpr double kMax = std::numeric_limits<double>::max();
  EXPECT_EQ(lower_cvar(std::vector<double>{1e308, 1e308}, 1.0), 1e308);
  EXPECT_EQ(lower_cvar(std::vector<double>{kMax, kMax, kMax}, 1.0), kMax);
  EXPECT_EQ(lower_cvar(std::vector<double>(4, kMax), 0.3), kMax);  // rounds up to 2^1024
  EXPECT_EQ(lower_cvar(std::vector<double>(4, -kMax), 0.3), -kMax);
  EXPECT_EQ(lower_cvar(std::vector<double>{-kMax, 5, -kMax}, 0.5), -kMax);  // β·N = 1.5
  EXPECT_EQ(lower_cvar(std::vector<double>{kMax, -kMax}, 1.0), 0.0);
}

// (1/β) ∫_0^β F⁻¹(u) du for the empirical distribution, integrated numerically on a fine
// grid of u: the definition, independent of any sorting-and-weighting shortcut.
double quantile_integral(std::vector<double> samples, double beta) {
  std::sort(samples.begin(), samples.end());
  const double n = static_cast<double>(samples.size());
  const int steps = 200000;
  double integral = 0;
  for (int i = 0; i < steps; ++i) {
    const double u = (i + 0.5) / steps * beta;                          // midpoint rule
    const auto index = static_cast<std::size_t>(std::ceil(u * n)) - 1;  // F⁻¹(u) = x_(⌈uN⌉)
    integral += samples[std::min(index, samples.size() - 1)];
  }
  return integral / steps;
}

TEST(LowerCvar, MatchesTheQuantileIntegralDefinition) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> margin(3.0, 2.0);
  for (const std::size_t n : {1u, 2u, 7u, 10u, 64u}) {
    std::vector<double> m(n);
    for (double& v : m) v = margin(rng);
    for (const double beta : {0.01, 0.1, 0.13, 0.3, 0.5, 0.77, 1.0}) {
      EXPECT_NEAR(lower_cvar(m, beta), quantile_integral(m, beta), 2e-4)
          << "n=" << n << " beta=" << beta;
    }
  }
}

TEST(LowerCvar, InvalidArguments) {
  const std::vector<double> m = {1, 2};
  EXPECT_INVALID(lower_cvar(std::vector<double>{}, 0.5), "samples");
  EXPECT_INVALID(lower_cvar(std::vector<double>{1, std::nan("")}, 0.5),
                 "samples[1]");  // audit3 D8: the index is named
  EXPECT_INVALID(lower_cvar(m, 0.0), "beta");
  EXPECT_INVALID(lower_cvar(m, -0.1), "beta");
  EXPECT_INVALID(lower_cvar(m, 1.5), "beta");
  EXPECT_INVALID(lower_cvar(m, std::nan("")), "beta");
}

TEST(Statistic, NamesRoundTrip) {
  EXPECT_EQ(statistic_name({StatisticKind::kNominal, 1.0}), "nominal");
  EXPECT_EQ(statistic_name({StatisticKind::kCvar, 0.3}), "cvar0.30");
  EXPECT_EQ(statistic_name({StatisticKind::kCvar, 0.1}), "cvar0.10");
  const Statistic s = parse_statistic("cvar0.3");
  EXPECT_EQ(s.kind, StatisticKind::kCvar);
  EXPECT_EQ(s.beta, 0.3);
  EXPECT_EQ(parse_statistic("cvar0.10").beta, 0.1);
  EXPECT_EQ(parse_statistic("nominal").kind, StatisticKind::kNominal);
  EXPECT_INVALID(parse_statistic("mean"), "statistic");
  EXPECT_INVALID(parse_statistic("cvarx"), "statistic");
  EXPECT_INVALID(parse_statistic("cvar1.5"), "statistic.beta");
  // Names are two-decimal: a β with more decimals would be named as another statistic.
  EXPECT_INVALID(parse_statistic("cvar0.095"), "statistic.beta");
  EXPECT_INVALID(parse_statistic("cvar0.304"), "statistic.beta");
  EXPECT_EQ(parse_statistic("cvar3e-1").beta, 0.3);
  EXPECT_EQ(parse_statistic("cvar1").beta, 1.0);
  EXPECT_INVALID(validate(Statistic{StatisticKind::kCvar, 0.0}), "statistic.beta");
}

TEST(Statistic, PlanTimeStatistic) {
  const std::vector<double> samples = {4, 1, 3, 2};
  EXPECT_EQ(plan_time_statistic({StatisticKind::kNominal, 1.0}, 2.5, samples), 2.5);
  EXPECT_DOUBLE_EQ(plan_time_statistic({StatisticKind::kCvar, 0.5}, 2.5, samples), 1.5);
  EXPECT_INVALID(plan_time_statistic({StatisticKind::kNominal, 1.0}, std::nan(""), samples),
                 "nominal_margin");
  EXPECT_INVALID(plan_time_statistic({StatisticKind::kCvar, 0.5}, 1.0, {}), "samples");
}

}  // namespace
}  // namespace clearcert
