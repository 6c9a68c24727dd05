// The drift alarm's martingale (clearcert/exchangeability.hpp): its p-values, its validity by
// Ville's inequality on exchangeable streams, and its delay after the scores double.
#include "clearcert/exchangeability.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "clearcert/error.hpp"
#include "test_util.hpp"

namespace clearcert {
namespace {

// Two models of unit scores (a session's largest window residual). kTied: 30 % of the units
// score exactly 0 and the rest are exponential, the tie-heavy case. kSessionMax: the max over
// 20 windows, each 0 with probability 0.8 and exponential otherwise, as sessions are. `scale`
// multiplies every residual (the drift).
enum class Model { kTied, kSessionMax };

class ScoreSource {
 public:
  ScoreSource(Model model, std::uint64_t seed) : model_(model), rng_(seed) {}
  double score(double scale = 1) {
    if (model_ == Model::kTied) return residual(0.3, scale);
    double max = 0;
    for (int w = 0; w < 20; ++w) max = std::max(max, residual(0.8, scale));
    return max;
  }
  double theta() {
    double u = 0;
    while (u == 0) u = std::uniform_real_distribution<double>(0, 1)(rng_);
    return u;
  }
  std::vector<double> scores(std::size_t n) {
    std::vector<double> out(n);
    for (double& s : out) s = score();
    return out;
  }

 private:
  double residual(double zero_share, double scale) {
    if (std::bernoulli_distribution(zero_share)(rng_)) return 0;
    return scale * std::exponential_distribution<double>(4.0)(rng_);
  }

  Model model_;
  std::mt19937_64 rng_;
};

constexpr double kJumpRate = 0.01;
constexpr double kDelta = 0.01;
constexpr std::size_t kCalibrationUnits = 200;

TEST(ConformalPValue, CountsGreaterAndATiedShare) {
  EXPECT_DOUBLE_EQ(conformal_p_value(3, 1, 10, 0.5), 0.35);
  EXPECT_DOUBLE_EQ(conformal_p_value(0, 4, 4, 0.25), 0.25);
  EXPECT_THROW(conformal_p_value(0, 0, 4, 0.5), InvalidArgument);
  EXPECT_THROW(conformal_p_value(3, 2, 4, 0.5), InvalidArgument);
  EXPECT_THROW(conformal_p_value(0, 1, 4, 0.0), InvalidArgument);
  EXPECT_THROW(conformal_p_value(0, 1, 4, 1.0), InvalidArgument);
}

// greater + equal wrapped around for counts near SIZE_MAX, so a p-value far above 1 passed.
TEST(ConformalPValue, CountsWhoseSumOverflowsAreRejected) {
  EXPECT_INVALID(conformal_p_value(SIZE_MAX, 2, 5, 0.5), "size");
  EXPECT_INVALID(conformal_p_value(2, SIZE_MAX, 5, 0.5), "size");
  EXPECT_DOUBLE_EQ(conformal_p_value(SIZE_MAX - 1, 1, SIZE_MAX, 0.5), 1.0);
}

// A NaN score is named with its index, as the rest of the core names an element.
TEST(ConformalTestMartingale, NamesTheNaNScoreByItsIndex) {
  const std::vector<double> calibration = {0.5, 1.0, std::nan(""), 2.0};
  EXPECT_INVALID(ConformalTestMartingale(calibration, kJumpRate), "calibration_scores[2]");
  const std::vector<double> two = {0.5, 1.0};
  ConformalTestMartingale m(two, kJumpRate);
  const std::vector<double> added = {0.25, 0.75, 1.5, std::nan("")};
  EXPECT_INVALID(m.restore(added, m.capital()), "added_scores[3]");
}

// update inserted the score before checking θ, and restore inserted the scores before the NaN:
// a rejected call changed the bag. Both now leave the martingale as it was.
TEST(ConformalTestMartingale, ARejectedCallLeavesTheStateAsItWas) {
  const std::vector<double> two = {0.5, 1.0};
  ConformalTestMartingale m(two, kJumpRate);
  EXPECT_INVALID(m.update(1.0, 1.5), "theta");
  EXPECT_INVALID(m.update(1.0, std::nan("")), "theta");
  EXPECT_EQ(m.bag_size(), 2u);
  EXPECT_EQ(m.added(), 0u);
  const std::vector<double> added = {0.25, std::nan("")};
  EXPECT_INVALID(m.restore(added, m.capital()), "added_scores[1]");
  EXPECT_EQ(m.bag_size(), 2u);
  EXPECT_EQ(m.added(), 0u);
}

// A restored capital is checked like the scores: a NaN or all-zero state would make every later
// log M_n NaN.
TEST(ConformalTestMartingale, RestoreRejectsACapitalNoUpdateCanProduce) {
  const std::vector<double> two = {0.5, 1.0};
  ConformalTestMartingale m(two, 0.0);
  const std::vector<double> added = {0.25};
  ConformalTestMartingale::Capital nan_log = m.capital();
  nan_log.log_value = std::nan("");
  EXPECT_INVALID(m.restore(added, nan_log), "capital.log_value");
  ConformalTestMartingale::Capital bad_share = m.capital();
  bad_share.shares[1] = -0.5;
  EXPECT_INVALID(m.restore(added, bad_share), "capital.shares[1]");
  bad_share.shares[1] = std::numeric_limits<double>::infinity();
  EXPECT_INVALID(m.restore(added, bad_share), "capital.shares[1]");
  ConformalTestMartingale::Capital zero = m.capital();
  zero.shares.fill(0);
  EXPECT_INVALID(m.restore(added, zero), "capital.shares");
  EXPECT_EQ(m.bag_size(), 2u);
  m.restore(added, m.capital());
  EXPECT_EQ(m.bag_size(), 3u);
  EXPECT_TRUE(std::isfinite(m.log_value()));
}

TEST(ConformalTestMartingale, RejectsBadInput) {
  const std::vector<double> nan = {0.0, std::nan("")};
  EXPECT_THROW(ConformalTestMartingale(nan, kJumpRate), InvalidArgument);
  EXPECT_THROW(ConformalTestMartingale({}, 1.5), InvalidArgument);
  ConformalTestMartingale m({}, kJumpRate);
  EXPECT_THROW(m.update(std::nan(""), 0.5), InvalidArgument);
  EXPECT_THROW(alarm_threshold(0), InvalidArgument);
  EXPECT_THROW(alarm_threshold(1), InvalidArgument);
  EXPECT_DOUBLE_EQ(alarm_threshold(0.01), 100);
}

// With ties (30 % of the scores are 0) the randomised p-values are still uniform: their mean
// and the share below 0.1 match U(0, 1) within five standard errors.
TEST(ConformalTestMartingale, PValuesAreUniformUnderExchangeability) {
  ScoreSource source(Model::kTied, 1);
  constexpr int kStreams = 200, kLength = 100;
  double sum = 0;
  int below = 0;
  for (int s = 0; s < kStreams; ++s) {
    ConformalTestMartingale m(source.scores(kCalibrationUnits), kJumpRate);
    for (int i = 0; i < kLength; ++i) {
      const double p = m.update(source.score(), source.theta());
      ASSERT_GT(p, 0);
      ASSERT_LE(p, 1);
      sum += p;
      below += p < 0.1;
    }
  }
  const double n = kStreams * kLength;
  EXPECT_NEAR(sum / n, 0.5, 5 * std::sqrt(1.0 / 12 / n));
  EXPECT_NEAR(below / n, 0.1, 5 * std::sqrt(0.09 / n));
}

// Ville: P(the martingale ever reaches 1/δ) ≤ δ. Over 1 000 exchangeable streams of 500 new
// units each, the alarms stay within three binomial standard errors of δ, for both models.
int alarmed_streams(Model model, int streams, int length) {
  ScoreSource source(model, 2);
  int alarms = 0;
  for (int s = 0; s < streams; ++s) {
    ConformalTestMartingale m(source.scores(kCalibrationUnits), kJumpRate);
    bool alarmed = false;
    for (int i = 0; i < length && !alarmed; ++i) {
      m.update(source.score(), source.theta());
      alarmed = m.value() >= alarm_threshold(kDelta);
    }
    alarms += alarmed;
  }
  return alarms;
}

TEST(ConformalTestMartingale, AlarmsAtMostDeltaOfExchangeableStreams) {
  constexpr int kStreams = 1000, kLength = 500;
  const double bound = kDelta * kStreams + 3 * std::sqrt(kStreams * kDelta * (1 - kDelta));
  for (Model model : {Model::kTied, Model::kSessionMax}) {
    const int alarms = alarmed_streams(model, kStreams, kLength);
    std::printf("exchangeable streams (%s): %d of %d alarmed, delta %.2f\n",
                model == Model::kTied ? "tied" : "session max", alarms, kStreams, kDelta);
    EXPECT_LE(alarms, bound);
  }
}

// The residuals double after 100 exchangeable units. Delay = units after the change until the
// alarm; its median and 90th percentile are what docs/math.md reports, asserted here with room
// for the sampling error of 1 000 (400) streams.
struct Delays {
  int median = 0, p90 = 0, early = 0, missed = 0;
};

Delays delays_after_doubling(Model model, int streams, int after) {
  ScoreSource source(model, 3);
  constexpr int kBefore = 100;
  Delays out;
  std::vector<int> delays;
  for (int s = 0; s < streams; ++s) {
    ConformalTestMartingale m(source.scores(kCalibrationUnits), kJumpRate);
    int alarm_at = -1;
    for (int i = 0; i < kBefore + after && alarm_at < 0; ++i) {
      m.update(source.score(i < kBefore ? 1 : 2), source.theta());
      if (m.value() >= alarm_threshold(kDelta)) alarm_at = i;
    }
    if (alarm_at < 0) {
      ++out.missed;
    } else if (alarm_at < kBefore) {
      ++out.early;
    } else {
      delays.push_back(alarm_at - kBefore + 1);
    }
  }
  std::sort(delays.begin(), delays.end());
  if (!delays.empty()) {
    out.median = delays[delays.size() / 2];
    out.p90 = delays[delays.size() * 9 / 10];
  }
  std::printf(
      "%s, x2 after 100 units: delay median %d, p90 %d units; %d early, %d missed "
      "(of %d, within %d)\n",
      model == Model::kTied ? "tied" : "session max", out.median, out.p90, out.early, out.missed,
      streams, after);
  return out;
}

TEST(ConformalTestMartingale, AlarmsSoonAfterTheResidualsDouble) {
  const Delays sessions = delays_after_doubling(Model::kSessionMax, 1000, 300);
  EXPECT_EQ(sessions.missed, 0);
  EXPECT_LE(sessions.median, 25);
  EXPECT_LE(sessions.p90, 45);
  // Units scoring 0 carry no evidence and each costs the bet a little: slower, still found.
  const Delays tied = delays_after_doubling(Model::kTied, 400, 1000);
  EXPECT_LE(tied.missed, 400 / 20);
  EXPECT_LE(tied.median, 120);
}

// A restored martingale (scores added so far + capital) continues exactly as the original.
TEST(ConformalTestMartingale, RestoreContinuesBitIdentically) {
  ScoreSource source(Model::kSessionMax, 4);
  const std::vector<double> calibration = source.scores(50);
  ConformalTestMartingale original(calibration, kJumpRate);
  std::vector<double> added;
  for (int i = 0; i < 30; ++i) {
    added.push_back(source.score(2));
    original.update(added.back(), source.theta());
  }
  ConformalTestMartingale restored(calibration, kJumpRate);
  restored.restore(added, original.capital());
  EXPECT_EQ(restored.bag_size(), original.bag_size());
  for (int i = 0; i < 30; ++i) {
    const double score = source.score(2), theta = source.theta();
    EXPECT_EQ(original.update(score, theta), restored.update(score, theta));
    EXPECT_EQ(original.log_value(), restored.log_value());
  }
}

}  // namespace
}  // namespace clearcert
