// session_rate.hpp: the interval of a rate over windows when sessions have several. window_rate
// (Wilson with one window per session, the session bootstrap with several, against its exact
// distribution), the ratio draws it takes, and linearized_window_rate from running sums (its
// formula by hand, its agreement with the bootstrap, its fall-backs).
#include "clearcert/session_rate.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numeric>
#include <string_view>
#include <vector>

#include "clearcert/percentile.hpp"
#include "clearcert/rng.hpp"
#include "test_util.hpp"

namespace clearcert {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The method and the counts of a window_rate result.
void expect_rate(const WindowRate& r, std::string_view interval, std::size_t sessions,
                 std::size_t resamples, std::size_t successes, std::size_t trials) {
  EXPECT_EQ(interval_name(r.interval.kind), interval);
  EXPECT_EQ(r.interval.sessions, sessions);
  EXPECT_EQ(r.interval.resamples, resamples);
  EXPECT_EQ(r.rate.successes, successes);
  EXPECT_EQ(r.rate.trials, trials);
  EXPECT_EQ(r.rate.value, static_cast<double>(successes) / static_cast<double>(trials));
}

SessionRateSums sums_of(const std::vector<std::size_t>& successes,
                        const std::vector<std::size_t>& windows) {
  SessionRateSums s;
  for (std::size_t i = 0; i < windows.size(); ++i) s.add(successes[i], windows[i]);
  return s;
}

TEST(WindowRate, OneWindowPerSessionIsWilsonsInterval) {
  const std::vector<std::size_t> successes = {1, 0, 1, 1, 0, 1, 1, 1, 0, 1};
  const std::vector<std::size_t> windows(successes.size(), 1);
  const WindowRate r = window_rate(successes, windows, 2000, 1);
  const Proportion wilson = wilson_interval(7, 10);
  EXPECT_EQ(r.interval.kind, IntervalKind::kWilson);
  expect_rate(r, "wilson", 10, 0, 7, 10);
  EXPECT_EQ(r.rate.lower, wilson.lower);
  EXPECT_EQ(r.rate.upper, wilson.upper);
}

// 40 sessions of 20 windows whose windows all agree: 10 sessions certified throughout, 30 never.
// The 800 windows carry the information of 40 trials, so the interval must be about as wide as
// a binomial one over 40 sessions (±0.13), not Wilson's over 800 windows (±0.03).
TEST(WindowRate, AgreeingWindowsOfASessionCountAsOneTrial) {
  std::vector<std::size_t> successes, windows;
  for (int i = 0; i < 40; ++i) {
    successes.push_back(i % 4 == 0 ? 20 : 0);
    windows.push_back(20);
  }
  const WindowRate r = window_rate(successes, windows, 2000, 1);
  EXPECT_EQ(r.interval.kind, IntervalKind::kSessionBootstrap);
  expect_rate(r, "session_bootstrap", 40, 2000, 200, 800);
  const Proportion over_windows = wilson_interval(200, 800);
  const Proportion over_sessions = wilson_interval(10, 40);
  const double width = r.rate.upper - r.rate.lower;
  EXPECT_GT(width, 3 * (over_windows.upper - over_windows.lower));
  EXPECT_NEAR(width, over_sessions.upper - over_sessions.lower, 0.06);
  EXPECT_LT(r.rate.lower, 0.25);
  EXPECT_GT(r.rate.upper, 0.25);
}

// Four sessions (2 of 2, 0 of 3, 1 of 1, 3 of 4 windows): all 4^4 resamples enumerated. The
// rate of a resample is its successes over its windows, so sessions weigh by their windows. The
// 2.5 and 97.5 percentiles lie inside one atom each (2/11, of mass [0.020, 0.035], and 1, of
// [0.94, 1]), so a correct sampler's Monte-Carlo quantiles equal the exact ones.
TEST(WindowRate, BootstrapMatchesExactEnumeration) {
  const std::vector<std::size_t> successes = {2, 0, 1, 3};
  const std::vector<std::size_t> windows = {2, 3, 1, 4};
  std::vector<double> exact;
  for (std::size_t a = 0; a < 4; ++a)
    for (std::size_t b = 0; b < 4; ++b)
      for (std::size_t c = 0; c < 4; ++c)
        for (std::size_t d = 0; d < 4; ++d) {
          double top = 0, bottom = 0;
          for (std::size_t i : {a, b, c, d}) {
            top += static_cast<double>(successes[i]);
            bottom += static_cast<double>(windows[i]);
          }
          exact.push_back(top / bottom);
        }
  EXPECT_EQ(percentile(exact, 2.5), 2.0 / 11.0);
  EXPECT_EQ(percentile(exact, 97.5), 1.0);
  const WindowRate r = window_rate(successes, windows, 200000, 12345);
  EXPECT_EQ(r.rate.value, 0.6);
  EXPECT_NEAR(r.rate.lower, 2.0 / 11.0, 1e-9);
  EXPECT_NEAR(r.rate.upper, 1.0, 1e-9);
}

// No window of 8 sessions certified: every resample has rate 0, and the percentile interval
// was [0, 0], as if 386 windows had settled it. It is Wilson's for 0 of 8 sessions.
TEST(WindowRate, NoSuccessOrOnlySuccessesIsWilsonOverSessions) {
  const std::vector<std::size_t> windows = {40, 55, 12, 60, 48, 51, 70, 50};
  const std::vector<std::size_t> none(windows.size(), 0);
  const WindowRate zero = window_rate(none, windows, 2000, 1);
  EXPECT_EQ(zero.interval.kind, IntervalKind::kWilsonOverSessions);
  expect_rate(zero, "wilson_over_sessions", 8, 0, 0, 386);
  EXPECT_EQ(zero.rate.lower, 0.0);
  EXPECT_EQ(zero.rate.upper, wilson_interval(0, 8).upper);
  const WindowRate all = window_rate(windows, windows, 2000, 1);
  expect_rate(all, "wilson_over_sessions", 8, 0, 386, 386);
  EXPECT_EQ(all.rate.lower, wilson_interval(8, 8).lower);
  EXPECT_EQ(all.rate.upper, 1.0);
}

TEST(WindowRate, SeedDeterminesTheInterval) {
  std::vector<std::size_t> successes, windows;
  Rng data(7);
  for (int i = 0; i < 60; ++i) {
    windows.push_back(1 + data.below(30));
    successes.push_back(data.below(windows.back() + 1));
  }
  const WindowRate a = window_rate(successes, windows, 1000, 1);
  const WindowRate b = window_rate(successes, windows, 1000, 1);
  const WindowRate c = window_rate(successes, windows, 1000, 2);
  EXPECT_EQ(a.rate.lower, b.rate.lower);
  EXPECT_EQ(a.rate.upper, b.rate.upper);
  EXPECT_TRUE(a.rate.lower != c.rate.lower || a.rate.upper != c.rate.upper);
  EXPECT_EQ(a.rate.value, c.rate.value);
}

// The bootstrap interval is the percentile interval of the ratio draws with the same seed.
TEST(WindowRate, IsThePercentileIntervalOfTheRatioDraws) {
  const std::vector<std::size_t> successes = {3, 0, 5, 1, 7, 2};
  const std::vector<std::size_t> windows = {4, 6, 5, 9, 8, 2};
  const std::vector<double> top(successes.begin(), successes.end());
  const std::vector<double> bottom(windows.begin(), windows.end());
  const PercentileInterval expected =
      percentile_interval(session_ratio_draws(top, bottom, 500, 9), 0.95);
  const WindowRate r = window_rate(successes, windows, 500, 9);
  EXPECT_EQ(r.rate.lower, expected.lower);
  EXPECT_EQ(r.rate.upper, expected.upper);
}

TEST(WindowRate, RejectsBadInput) {
  const std::vector<std::size_t> two = {1, 2};
  const std::vector<std::size_t> three = {1, 2, 3};
  const std::vector<std::size_t> none;
  const std::vector<std::size_t> with_zero = {1, 0, 3};
  const std::vector<std::size_t> too_many = {1, 3, 3};
  EXPECT_INVALID(window_rate(two, three, 10, 1), "successes");
  EXPECT_INVALID(window_rate(none, none, 10, 1), "windows");
  const std::vector<std::size_t> zeros = {0, 0, 0};
  EXPECT_INVALID(window_rate(zeros, with_zero, 10, 1), "windows[1]");
  EXPECT_INVALID(window_rate(too_many, three, 10, 1), "successes[1]");
  EXPECT_INVALID(window_rate(three, three, 0, 1), "resamples");
}

TEST(SessionRatioDraws, DrawsAreResampledRatios) {
  const std::vector<double> top = {1, 2, 3};
  const std::vector<double> bottom = {1, 1, 1};
  const std::vector<double> draws = session_ratio_draws(top, bottom, 1000, 4);
  ASSERT_EQ(draws.size(), 1000u);
  for (double d : draws) {
    EXPECT_GE(d, 1.0);
    EXPECT_LE(d, 3.0);
    // A mean of three of {1, 2, 3}: a multiple of 1/3.
    EXPECT_NEAR(std::round(3 * d), 3 * d, 1e-12);
  }
  EXPECT_EQ(draws, session_ratio_draws(top, bottom, 1000, 4));
}

TEST(SessionRatioDraws, RejectsBadInput) {
  const std::vector<double> three = {1, 2, 3};
  const std::vector<double> two = {1, 2};
  const std::vector<double> none;
  EXPECT_INVALID(session_ratio_draws(three, two, 10, 1), "denominator");
  EXPECT_INVALID(session_ratio_draws(none, none, 10, 1), "numerator");
  EXPECT_INVALID(session_ratio_draws(std::vector<double>{1, kInf}, two, 10, 1), "numerator[1]");
  EXPECT_INVALID(session_ratio_draws(two, std::vector<double>{1, 0}, 10, 1), "denominator[1]");
  EXPECT_INVALID(session_ratio_draws(three, three, 0, 1), "resamples");
}

// The case of AgreeingWindowsOfASessionCountAsOneTrial, by hand: p̂ = 1/4, c_i − p̂ n_i is 15
// for the 10 certified sessions and −5 for the 30 others, Σ(c_i − p̂ n_i)² = 3000, N = 800,
// V = 40/39 · 3000 / 800², and the interval p̂ ± 1.96 √V ≈ [0.114, 0.386], as wide as the
// bootstrap's (and a binomial over the 40 sessions), not Wilson's over windows.
TEST(LinearizedWindowRate, CountsTheSessionAsTheTrial) {
  std::vector<std::size_t> successes, windows;
  for (int i = 0; i < 40; ++i) {
    successes.push_back(i % 4 == 0 ? 20 : 0);
    windows.push_back(20);
  }
  const SessionRateSums s = sums_of(successes, windows);
  EXPECT_EQ(s.sessions, 40u);
  EXPECT_EQ(s.windows, 800u);
  EXPECT_EQ(s.successes, 200u);
  EXPECT_EQ(s.successes_squared, 4000u);
  EXPECT_EQ(s.successes_windows, 4000u);
  EXPECT_EQ(s.windows_squared, 16000u);
  const WindowRate r = linearized_window_rate(s);
  expect_rate(r, "session_linearized", 40, 0, 200, 800);
  const double half = 1.959963984540054 * std::sqrt(40.0 / 39.0 * 3000.0 / (800.0 * 800.0));
  EXPECT_NEAR(r.rate.lower, 0.25 - half, 1e-15);
  EXPECT_NEAR(r.rate.upper, 0.25 + half, 1e-15);
  const WindowRate bootstrap = window_rate(successes, windows, 2000, 1);
  EXPECT_NEAR(r.rate.upper - r.rate.lower, bootstrap.rate.upper - bootstrap.rate.lower, 0.03);
  const Proportion over_windows = wilson_interval(200, 800);
  EXPECT_GT(r.rate.upper - r.rate.lower, 3 * (over_windows.upper - over_windows.lower));
}

// 400 sessions of 1..30 windows, each with its own rate: the normal interval of the linearized
// variance and the bootstrap's percentile interval estimate the same spread.
TEST(LinearizedWindowRate, AgreesWithTheSessionBootstrapOnManySessions) {
  std::vector<std::size_t> successes, windows;
  Rng data(31);
  for (int i = 0; i < 400; ++i) {
    windows.push_back(1 + data.below(30));
    const double p = data.uniform(0.2, 0.9);
    std::size_t c = 0;
    for (std::size_t w = 0; w < windows.back(); ++w) c += data.uniform() < p ? 1 : 0;
    successes.push_back(c);
  }
  const WindowRate linearized = linearized_window_rate(sums_of(successes, windows));
  const WindowRate bootstrap = window_rate(successes, windows, 20000, 3);
  EXPECT_EQ(linearized.rate.value, bootstrap.rate.value);
  EXPECT_NEAR(linearized.rate.lower, bootstrap.rate.lower, 0.004);
  EXPECT_NEAR(linearized.rate.upper, bootstrap.rate.upper, 0.004);
}

TEST(LinearizedWindowRate, FallsBackAsWindowRateDoes) {
  // One window per session: Wilson's interval over them.
  const WindowRate ones = linearized_window_rate(sums_of({1, 0, 1, 1}, {1, 1, 1, 1}));
  expect_rate(ones, "wilson", 4, 0, 3, 4);
  EXPECT_EQ(ones.rate.lower, wilson_interval(3, 4).lower);
  EXPECT_EQ(ones.rate.upper, wilson_interval(3, 4).upper);
  // None or all: Wilson's over the sessions, as window_rate.
  const std::vector<std::size_t> windows = {40, 55, 12, 60, 48, 51, 70, 50};
  const std::vector<std::size_t> none(windows.size(), 0);
  for (const auto* successes : {&none, &windows}) {
    const WindowRate l = linearized_window_rate(sums_of(*successes, windows));
    const WindowRate b = window_rate(*successes, windows, 10, 1);
    EXPECT_EQ(l.interval.kind, IntervalKind::kWilsonOverSessions);
    EXPECT_EQ(l.rate.lower, b.rate.lower);
    EXPECT_EQ(l.rate.upper, b.rate.upper);
  }
  // One session of several windows: no variation between sessions to estimate.
  const WindowRate one = linearized_window_rate(sums_of({3}, {7}));
  expect_rate(one, "session_linearized", 1, 0, 3, 7);
  EXPECT_EQ(one.rate.lower, 0.0);
  EXPECT_EQ(one.rate.upper, 1.0);
  // No session at all.
  const WindowRate empty = linearized_window_rate({});
  EXPECT_EQ(empty.interval.kind, IntervalKind::kWilson);
  EXPECT_EQ(empty.rate.trials, 0u);
  EXPECT_EQ(empty.rate.lower, 0.0);
  EXPECT_EQ(empty.rate.upper, 1.0);
}

TEST(LinearizedWindowRate, RejectsSumsNoSessionsGive) {
  const SessionRateSums good = sums_of({2, 0, 3}, {4, 2, 3});
  auto with = [&](auto change) {
    SessionRateSums s = good;
    change(s);
    return s;
  };
  EXPECT_INVALID(linearized_window_rate(with([](auto& s) { s.successes = 10; })), "successes");
  EXPECT_INVALID(linearized_window_rate(with([](auto& s) { s.sessions = 10; })), "windows");
  EXPECT_INVALID(linearized_window_rate(with([](auto& s) { s.sessions = 0; })), "windows");
  EXPECT_INVALID(linearized_window_rate(with([](auto& s) { s.windows_squared = 8; })),
                 "windows_squared");
  EXPECT_INVALID(linearized_window_rate(with([](auto& s) { s.successes_squared = 4; })),
                 "successes_squared");
  EXPECT_INVALID(linearized_window_rate(with([](auto& s) { s.successes_windows = 30; })),
                 "successes_windows");
  SessionRateSums s;
  EXPECT_INVALID(s.add(1, 0), "windows");
  EXPECT_INVALID(s.add(3, 2), "successes");
  EXPECT_EQ(s.sessions, 0u);
}

}  // namespace
}  // namespace clearcert
