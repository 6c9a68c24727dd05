// percentile.hpp: numpy type-7 percentiles and the percentile interval of bootstrap draws.
#include "clearcert/percentile.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <vector>

#include "test_util.hpp"

namespace clearcert {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(Percentile, MatchesNumpyType7) {
  // numpy.percentile([1, 2, 3, 4], q): h = 3 q / 100, interpolated between order statistics.
  const std::vector<double> v = {4, 1, 3, 2};
  EXPECT_NEAR(percentile(v, 5), 1.15, 1e-12);
  EXPECT_DOUBLE_EQ(percentile(v, 50), 2.5);
  EXPECT_NEAR(percentile(v, 95), 3.85, 1e-12);
  EXPECT_DOUBLE_EQ(percentile(v, 25), 1.75);
  EXPECT_EQ(percentile(v, 0), 1.0);
  EXPECT_EQ(percentile(v, 100), 4.0);
  EXPECT_EQ(percentile({7.0}, 37), 7.0);
  // h = 4 * 0.1 = 0.4 into {10, 20, 30, 40, 50}.
  EXPECT_NEAR(percentile({50, 10, 40, 20, 30}, 10), 14.0, 1e-12);
}

TEST(Percentile, RejectsBadInput) {
  EXPECT_INVALID(percentile({}, 50), "values");
  EXPECT_INVALID(percentile({1.0, kNaN}, 50), "values[1]");
  EXPECT_INVALID(percentile({1.0}, -0.1), "p");
  EXPECT_INVALID(percentile({1.0}, 100.1), "p");
  EXPECT_INVALID(percentile({1.0}, kNaN), "p");
}

// The interval is the 2.5 and 97.5 percentiles at level 0.95, of the draws in any order.
TEST(PercentileInterval, IsThePercentilesAtHalfTheLevelEachSide) {
  std::vector<double> draws;
  for (int i = 200; i >= 0; --i) draws.push_back(i);  // 0..200, descending
  const PercentileInterval i = percentile_interval(draws, 0.95);
  EXPECT_EQ(i.lower, percentile(draws, 2.5));
  EXPECT_EQ(i.upper, percentile(draws, 97.5));
  EXPECT_EQ(i.lower, 5.0);
  EXPECT_EQ(i.upper, 195.0);
  const PercentileInterval half = percentile_interval(draws, 0.5);
  EXPECT_EQ(half.lower, 50.0);
  EXPECT_EQ(half.upper, 150.0);
}

TEST(PercentileInterval, RejectsBadInput) {
  EXPECT_INVALID(percentile_interval({}, 0.95), "draws");
  EXPECT_INVALID(percentile_interval({1.0, kInf}, 0.95), "draws[1]");
  EXPECT_INVALID(percentile_interval({1.0}, 0.0), "level");
  EXPECT_INVALID(percentile_interval({1.0}, 1.0), "level");
  EXPECT_INVALID(percentile_interval({1.0}, kNaN), "level");
}

}  // namespace
}  // namespace clearcert
