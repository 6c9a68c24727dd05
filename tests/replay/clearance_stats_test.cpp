// The clearance diagnostic's statistics: a hand-computed trace summary, and the paired bootstrap
// against its exact distribution (all 4^4 resamples of a 4-session case enumerated), its
// determinism, pairing and errors. The percentiles and the interval of a rate over windows are
// the core's (tests/common/percentile_test.cpp, session_rate_test.cpp).
#include "clearcert/replay/clearance_stats.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "clearcert/error.hpp"
#include "clearcert/rng.hpp"

namespace clearcert::replay {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double mean_of(const std::vector<double>& v) {
  return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

std::string field_of(auto&& call) {
  try {
    call();
  } catch (const InvalidArgument& e) {
    return e.field();
  }
  return "(no throw)";
}

TEST(ClearanceStats, SummaryOfHandMadeTrace) {
  // Frames with an agent, sorted: -0.3 0.4 0.5 0.9 1.5 2.0 3.0 (n = 7).
  // p5: h = 6 * 0.05 = 0.3, so -0.3 + 0.3 * (0.4 - (-0.3)) = -0.09.
  // 0.5 itself is not below 0.5: the thresholds are strict.
  const std::vector<double> trace = {kInf, 2.0, -0.3, kInf, 0.4, 1.5, 0.9, kInf, 3.0, 0.5};
  const auto s = summarize_clearance(trace);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->frames, 7u);
  EXPECT_EQ(s->minimum, -0.3);
  EXPECT_NEAR(s->p5, -0.09, 1e-12);
  EXPECT_DOUBLE_EQ(s->overlap, 1.0 / 7.0);
  EXPECT_DOUBLE_EQ(s->below_half, 2.0 / 7.0);
  EXPECT_DOUBLE_EQ(s->below_one, 4.0 / 7.0);
}

TEST(ClearanceStats, TouchingIsNotOverlap) {
  const std::vector<double> trace = {0.0, 0.0, 2.0, -0.0};
  const auto s = summarize_clearance(trace);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->overlap, 0.0);
  EXPECT_EQ(s->below_half, 0.75);
}

TEST(ClearanceStats, NoAgentGivesNullopt) {
  EXPECT_FALSE(summarize_clearance(std::vector<double>{kInf, kInf, kInf}).has_value());
  EXPECT_FALSE(summarize_clearance(std::vector<double>{}).has_value());
}

TEST(ClearanceStats, InvalidTraceEntriesThrow) {
  EXPECT_EQ(field_of([] { summarize_clearance(std::vector<double>{1.0, kNaN}); }), "trace[1]");
  EXPECT_EQ(field_of([] { summarize_clearance(std::vector<double>{-kInf, 1.0}); }), "trace[0]");
}

// Per-session differences {0.5, -1, 2, 2.5}: dyadic, so every resample mean is exact. The exact
// bootstrap distribution puts mass [0.0195, 0.0586] of its CDF on -0.25 and [0.957, 0.980] on
// 2.25, so the 2.5 and 97.5 percentiles sit well inside one atom each and a correct sampler's
// Monte-Carlo quantiles equal the exact ones; a biased index draw moves them.
TEST(ClearanceStats, BootstrapMatchesExactEnumeration) {
  const std::vector<double> native = {1.0, 4.0, 2.0, 8.0};
  const std::vector<double> proposed = {1.5, 3.0, 4.0, 10.5};
  const std::size_t n = native.size();

  std::vector<double> exact;
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = 0; b < n; ++b)
      for (std::size_t c = 0; c < n; ++c)
        for (std::size_t d = 0; d < n; ++d) {
          double sum = 0;
          for (std::size_t i : {a, b, c, d}) sum += proposed[i] - native[i];
          exact.push_back(sum / static_cast<double>(n));
        }
  ASSERT_EQ(exact.size(), 256u);
  const double exact_lower = percentile(exact, 2.5);
  const double exact_upper = percentile(exact, 97.5);
  EXPECT_EQ(exact_lower, -0.25);
  EXPECT_EQ(exact_upper, 2.25);

  constexpr std::size_t kResamples = 200000;
  const auto r = paired_bootstrap(native, proposed, kResamples, 12345);
  EXPECT_NEAR(r.lower, exact_lower, 1e-9);
  EXPECT_NEAR(r.upper, exact_upper, 1e-9);
  EXPECT_EQ(r.sessions, n);
  EXPECT_EQ(r.resamples, kResamples);

  // The draws' mean against the exact mean (= the mean difference, 1.0). The exact variance of
  // one draw is var(d) / n; allow five standard errors.
  const auto draws = paired_bootstrap_differences(native, proposed, kResamples, 12345);
  ASSERT_EQ(draws.size(), kResamples);
  const double exact_mean = mean_of(exact);
  EXPECT_EQ(exact_mean, 1.0);
  double exact_var = 0;
  for (double x : exact) exact_var += (x - exact_mean) * (x - exact_mean);
  exact_var /= static_cast<double>(exact.size());
  EXPECT_NEAR(mean_of(draws), exact_mean, 5 * std::sqrt(exact_var / kResamples));
  // Every draw is an atom of the exact distribution.
  for (double x : {draws[0], draws[1], draws[kResamples - 1]}) {
    EXPECT_NE(std::find(exact.begin(), exact.end(), x), exact.end()) << x;
  }
}

TEST(ClearanceStats, DifferenceIsDifferenceOfMeans) {
  const std::vector<double> native = {0.31, 1.7, 2.9, 0.05, 4.4};
  const std::vector<double> proposed = {0.52, 1.1, 3.3, 0.45, 4.1};
  const auto r = paired_bootstrap(native, proposed, 1000, 7);
  EXPECT_EQ(r.native_mean, mean_of(native));
  EXPECT_EQ(r.proposed_mean, mean_of(proposed));
  EXPECT_EQ(r.difference, mean_of(proposed) - mean_of(native));
  EXPECT_LE(r.lower, r.upper);
}

TEST(ClearanceStats, IdenticalArmsGiveZeroInterval) {
  const std::vector<double> values = {0.3, 2.2, 1.1, 5.0, 0.7};
  const auto r = paired_bootstrap(values, values, 2000, 99);
  EXPECT_EQ(r.difference, 0.0);
  EXPECT_EQ(r.lower, 0.0);
  EXPECT_EQ(r.upper, 0.0);
}

TEST(ClearanceStats, SeedDeterminesResult) {
  std::vector<double> native, proposed;
  Rng data(2024);
  for (int i = 0; i < 50; ++i) {
    native.push_back(data.uniform(0, 3));
    proposed.push_back(data.uniform(0, 3));
  }
  const auto a = paired_bootstrap(native, proposed, 1000, 1);
  const auto b = paired_bootstrap(native, proposed, 1000, 1);
  const auto c = paired_bootstrap(native, proposed, 1000, 2);
  EXPECT_EQ(a.lower, b.lower);
  EXPECT_EQ(a.upper, b.upper);
  EXPECT_TRUE(a.lower != c.lower || a.upper != c.upper);
  EXPECT_EQ(a.difference, c.difference);
}

TEST(ClearanceStats, PairingCancelsSharedSessionVariation) {
  // Sessions differ a lot (0.1 .. 20 m) but the proposed arm is the native one shifted by c.
  constexpr double c = 0.25;
  std::vector<double> native, proposed;
  Rng data(5);
  for (int i = 0; i < 40; ++i) {
    native.push_back(data.uniform(0.1, 20.0));
    proposed.push_back(native.back() + c);
  }
  const auto r = paired_bootstrap(native, proposed, 5000, 3);
  EXPECT_NEAR(r.lower, c, 1e-12);
  EXPECT_NEAR(r.upper, c, 1e-12);

  // An unpaired bootstrap (arms resampled independently) sees the session spread instead.
  Rng rng(3);
  std::vector<double> unpaired;
  const std::size_t n = native.size();
  for (int k = 0; k < 5000; ++k) {
    double sn = 0, sp = 0;
    for (std::size_t i = 0; i < n; ++i) sn += native[rng.below(n)];
    for (std::size_t i = 0; i < n; ++i) sp += proposed[rng.below(n)];
    unpaired.push_back((sp - sn) / static_cast<double>(n));
  }
  EXPECT_GT(percentile(unpaired, 97.5) - percentile(unpaired, 2.5), 1.0);
}

TEST(ClearanceStats, LevelWidensInterval) {
  std::vector<double> native, proposed;
  Rng data(11);
  for (int i = 0; i < 30; ++i) {
    native.push_back(data.uniform(0, 2));
    proposed.push_back(data.uniform(0, 2));
  }
  const auto narrow = paired_bootstrap(native, proposed, 4000, 8, 0.5);
  const auto wide = paired_bootstrap(native, proposed, 4000, 8, 0.99);
  EXPECT_LT(wide.lower, narrow.lower);
  EXPECT_GT(wide.upper, narrow.upper);
}

TEST(ClearanceStats, BootstrapRejectsBadInput) {
  const std::vector<double> three = {1, 2, 3};
  const std::vector<double> four = {1, 2, 3, 4};
  const std::vector<double> none;
  const std::vector<double> with_nan = {1, kNaN, 3};
  EXPECT_EQ(field_of([&] { paired_bootstrap(three, four, 10, 1); }), "proposed");
  EXPECT_EQ(field_of([&] { paired_bootstrap(none, none, 10, 1); }), "native");
  EXPECT_EQ(field_of([&] { paired_bootstrap(with_nan, three, 10, 1); }), "native[1]");
  EXPECT_EQ(field_of([&] { paired_bootstrap(three, with_nan, 10, 1); }), "proposed[1]");
  EXPECT_EQ(field_of([&] { paired_bootstrap(three, three, 0, 1); }), "resamples");
  EXPECT_EQ(field_of([&] { paired_bootstrap(three, three, 10, 1, 1.0); }), "level");
  EXPECT_EQ(field_of([&] { paired_bootstrap(three, three, 10, 1, 0.0); }), "level");
  EXPECT_EQ(field_of([&] { paired_bootstrap(three, three, 10, 1, kNaN); }), "level");
  EXPECT_EQ(field_of([&] { paired_bootstrap_differences(three, four, 10, 1); }), "proposed");
  EXPECT_EQ(field_of([&] { paired_bootstrap_differences(three, three, 0, 1); }), "resamples");
  try {
    paired_bootstrap(three, four, 10, 1);
    ADD_FAILURE() << "paired_bootstrap of 3 against 4 values did not throw";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("length differs"), std::string::npos) << e.what();
  }
}

// Its speed is bench_replay's BM_PairedBootstrap; here, that the interval of many resamples
// brackets the difference of the means.
TEST(ClearanceStats, TenThousandResamplesOfAThousandSessionsBracketTheDifference) {
  std::vector<double> native, proposed;
  Rng data(17);
  for (int i = 0; i < 1000; ++i) {
    native.push_back(data.uniform(0, 5));
    proposed.push_back(data.uniform(0, 5));
  }
  const auto r = paired_bootstrap(native, proposed, 10000, 4);
  EXPECT_EQ(r.resamples, 10000u);
  EXPECT_EQ(r.sessions, 1000u);
  EXPECT_LT(r.lower, r.difference);
  EXPECT_GT(r.upper, r.difference);
}

}  // namespace
}  // namespace clearcert::replay
