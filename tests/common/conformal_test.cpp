// conformal.hpp: the finite-sample rank, q̂, unit scores, certificates and the metrics.
#include "clearcert/conformal.hpp"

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
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

TEST(ConformalRank, DecimalEtaBehavesExactly) {
  // (n+1)(1−η) = 9 and 19 exactly: float rounding of 10·0.9 must not push k to 10 or 20.
  EXPECT_EQ(conformal_rank(9, 0.1), 9u);
  EXPECT_EQ(conformal_rank(19, 0.05), 19u);
  EXPECT_EQ(conformal_rank(99, 0.01), 99u);
  EXPECT_EQ(conformal_rank(4, 0.2), 4u);
  EXPECT_EQ(conformal_rank(1, 0.5), 1u);
  // Not enough units for the level: q̂ = +∞.
  EXPECT_EQ(conformal_rank(8, 0.1), std::nullopt);
  EXPECT_EQ(conformal_rank(0, 0.5), std::nullopt);
  EXPECT_EQ(conformal_rank(18, 0.05), std::nullopt);
  EXPECT_EQ(conformal_rank(10, 0.1), 10u);  // ⌈9.9⌉
}

TEST(ConformalRank, MatchesExactRationalArithmetic) {
  // η = p/q exactly; k = ⌈(n+1)(q−p)/q⌉ in integers.
  const struct {
    double eta;
    std::uint64_t p, q;
  } levels[] = {{0.01, 1, 100}, {0.05, 1, 20}, {0.1, 1, 10}, {0.2, 1, 5}, {0.5, 1, 2}};
  for (const auto& level : levels) {
    for (std::uint64_t n = 1; n <= 500; ++n) {
      const std::uint64_t top = (n + 1) * (level.q - level.p);
      const std::uint64_t k = (top + level.q - 1) / level.q;
      const std::optional<std::size_t> got = conformal_rank(n, level.eta);
      if (k > n) {
        EXPECT_EQ(got, std::nullopt) << "n=" << n << " eta=" << level.eta;
      } else {
        EXPECT_EQ(got, k) << "n=" << n << " eta=" << level.eta;
      }
    }
  }
}

TEST(ConformalRank, ExtremeInputs) {
  EXPECT_EQ(conformal_rank(1000, 1e-300), std::nullopt);  // k = n + 1
  EXPECT_EQ(conformal_rank(1000, 0.999), 2u);             // ⌈1001 · 0.001⌉ = ⌈1.001⌉
  const std::size_t huge = std::numeric_limits<std::size_t>::max();
  EXPECT_EQ(conformal_rank(huge, 0.5), huge / 2 + 1);  // ⌈(2^64)/2⌉ = 2^63
  EXPECT_INVALID(conformal_rank(10, 0.0), "eta");
  EXPECT_INVALID(conformal_rank(10, 1.0), "eta");
  EXPECT_INVALID(conformal_rank(10, -0.1), "eta");
  EXPECT_INVALID(conformal_rank(10, std::nan("")), "eta");
}

TEST(ConformalQuantile, IsTheKthSmallestScore) {
  std::vector<double> scores = {0.9, 0.1, 0.5, 0.3, 0.7, 0.2, 0.8, 0.4, 0.6};  // n = 9
  EXPECT_EQ(conformal_quantile(scores, 0.1), 0.9);                             // k = 9
  EXPECT_EQ(conformal_quantile(scores, 0.2), 0.8);                             // k = ⌈8⌉ = 8
  EXPECT_EQ(conformal_quantile(scores, 0.5), 0.5);                             // k = 5
  EXPECT_EQ(conformal_quantile(scores, 0.05), kInf);                           // k = 10 > 9
  EXPECT_EQ(conformal_quantile({}, 0.5), kInf);
  scores.push_back(-kInf);
  EXPECT_EQ(conformal_quantile(scores, 0.2), 0.8);  // n = 10, k = ⌈8.8⌉ = 9
  EXPECT_INVALID(conformal_quantile(std::vector<double>{1, std::nan("")}, 0.1),
                 "unit_scores[1]");  // audit3 D8: the index is named
  EXPECT_INVALID(conformal_quantile(scores, 1.2), "eta");
}

// Split conformal coverage: random splits of one pool of exchangeable scores into n
// calibration units and the rest as test units. The mean share of test units with S ≤ q̂
// must lie in [1−η, 1−η+1/(n+1)] up to the simulation's own sampling error.
TEST(ConformalQuantile, CoverageOverRandomSplitsIsWithinTheFiniteSampleBounds) {
  std::mt19937_64 rng(17);
  std::lognormal_distribution<double> score(0.0, 1.0);
  std::vector<double> pool(300);
  for (double& s : pool) s = score(rng);
  for (const auto& [n, eta] : {std::pair{100u, 0.1}, {100u, 0.05}, {39u, 0.1}, {19u, 0.2}}) {
    const int splits = 2000;
    std::vector<double> coverage;
    for (int split = 0; split < splits; ++split) {
      std::shuffle(pool.begin(), pool.end(), rng);
      const std::span<const double> calibration(pool.data(), n);
      const double q = conformal_quantile(calibration, eta);
      std::size_t covered = 0;
      for (std::size_t i = n; i < pool.size(); ++i) covered += pool[i] <= q;
      coverage.push_back(static_cast<double>(covered) / static_cast<double>(pool.size() - n));
    }
    const double mean = std::accumulate(coverage.begin(), coverage.end(), 0.0) / splits;
    double var = 0;
    for (double c : coverage) var += (c - mean) * (c - mean);
    const double se = std::sqrt(var / (splits - 1) / splits);
    const double lo = 1 - eta, hi = 1 - eta + 1.0 / (n + 1);
    EXPECT_GE(mean, lo - 4 * se) << "n=" << n << " eta=" << eta;
    EXPECT_LE(mean, hi + 4 * se) << "n=" << n << " eta=" << eta;
    // Sharper: for distinct scores the exact expectation is k/(n+1).
    const double exact = static_cast<double>(*conformal_rank(n, eta)) / (n + 1);
    EXPECT_NEAR(mean, exact, 4 * se) << "n=" << n << " eta=" << eta;
  }
}

TEST(UnitScores, AreTheMaxOverEachUnitsWindowsInUnitOrder) {
  const std::vector<UnitResidual> r = {{7, 0.5}, {2, -1.0}, {7, 1.5}, {2, -0.5}, {4, 0.0}};
  EXPECT_EQ(unit_scores(r), (std::vector<double>{-0.5, 0.0, 1.5}));
  EXPECT_TRUE(unit_scores({}).empty());
  EXPECT_INVALID(unit_scores(std::vector<UnitResidual>{{1, 0.5}, {1, std::nan("")}}),
                 "residuals[1].residual");  // audit3 D8: the index is named
}

TEST(WindowResidual, IsPlanTimeMinusRealized) {
  EXPECT_EQ(window_residual(3.0, 1.25), 1.75);
  EXPECT_EQ(window_residual(1.0, kInf), -kInf);
  EXPECT_INVALID(window_residual(std::nan(""), 1), "plan_time_margin");
  EXPECT_INVALID(window_residual(1, std::nan("")), "realized_certified_margin");
}

// Audit3 D7: with no predicted and no realized agent, m̂ = h_c = +∞ and the residual was
// +∞ − ∞ = NaN, returned without an error (a later call then blamed `residuals`). The same
// infinity on both sides is no residual; one infinity is a legitimate one.
TEST(WindowResidual, TheSameInfinityOnBothSidesIsNoResidual) {
  EXPECT_INVALID(window_residual(kInf, kInf), "plan_time_margin");
  EXPECT_INVALID(window_residual(-kInf, -kInf), "plan_time_margin");
  EXPECT_EQ(window_residual(kInf, 1.0), kInf);
  EXPECT_EQ(window_residual(-kInf, kInf), -kInf);
  EXPECT_INVALID(
      simultaneous_window_score(std::vector<double>{1, kInf}, std::vector<double>{0, kInf}),
      "plan_time_margins[1]");
}

TEST(SimultaneousWindowScore, IsTheLargestResidualOverCandidates) {
  EXPECT_EQ(
      simultaneous_window_score(std::vector<double>{3, 2, 5}, std::vector<double>{2.5, 0.5, 4.0}),
      1.5);
  EXPECT_INVALID(simultaneous_window_score({}, {}), "plan_time_margins");
  EXPECT_INVALID(simultaneous_window_score(std::vector<double>{1, 2}, std::vector<double>{1}),
                 "realized_certified_margins");
  // Audit3 D8: an element is named by its index.
  EXPECT_INVALID(simultaneous_window_score(std::vector<double>{1, 2, std::nan("")},
                                           std::vector<double>{0, 0, 0}),
                 "plan_time_margins[2]");
  EXPECT_INVALID(
      simultaneous_window_score(std::vector<double>{1, 2}, std::vector<double>{0, -kNaN}),
      "realized_certified_margins[1]");
}

TEST(Certify, LowerBoundAndAcceptanceRule) {
  const Certificate c = certify(3.0, 1.0, 0.5);
  EXPECT_EQ(c.lower_bound, 2.0);
  EXPECT_TRUE(c.certified);                       // 3 ≥ 1 + 0.5
  EXPECT_TRUE(certify(1.5, 1.0, 0.5).certified);  // equality certifies
  EXPECT_FALSE(certify(1.4, 1.0, 0.5).certified);
  const Certificate none = certify(3.0, kInf);
  EXPECT_EQ(none.lower_bound, -kInf);
  EXPECT_FALSE(none.certified);
  EXPECT_INVALID(certify(1, 1, -0.1), "rho");
  EXPECT_INVALID(certify(std::nan(""), 1), "plan_time_margin");
  EXPECT_INVALID(certify(1, std::nan("")), "q_hat");
}

// Audit3 D1: a query with no predicted agent has m̂ = +∞, and certify gave it ĉ = +∞, certified:
// a sure coverage failure (d* ≥ +∞ is false), and a false certification whenever d* < ρ. No
// calibration window has m̂ = +∞ (their residuals are dropped), so no q̂ covers one: a
// non-finite m̂ is never certified, and has no bound.
TEST(Certify, NeverCertifiesANonFinitePlanTimeMargin) {
  for (const double m : {kInf, -kInf}) {
    for (const double q : {-kInf, -1.0, 0.0, 2.5, kInf}) {
      const Certificate c = certify(m, q, 0.5);
      EXPECT_EQ(c.lower_bound, -kInf) << "m=" << m << " q=" << q;
      EXPECT_FALSE(c.certified) << "m=" << m << " q=" << q;
    }
  }
}

// Audit3 D7: certify(−∞, −∞) gave a NaN bound, certified. q̂ = −∞ only when at least k unit
// scores are −∞, i.e. no realized agent in those units; Theorem 1 then says the next unit has
// none either, with probability ≥ 1 − η: a finite m̂ is certified with a bound of +∞. A
// non-finite m̂ is not (NeverCertifiesANonFinitePlanTimeMargin above).
TEST(Certify, AQHatOfMinusInfinityGivesADefinedBound) {
  const Certificate c = certify(-3.0, -kInf, 0.5);
  EXPECT_EQ(c.lower_bound, kInf);
  EXPECT_TRUE(c.certified);
  const Certificate none = certify(-kInf, -kInf);
  EXPECT_EQ(none.lower_bound, -kInf);
  EXPECT_FALSE(none.certified);
}

TEST(WilsonInterval, KnownValues) {
  // 8 of 10 at 95 %: centre (0.8 + z²/20)/(1 + z²/10), the textbook [0.4902, 0.9433].
  const Proportion p = wilson_interval(8, 10);
  EXPECT_DOUBLE_EQ(p.value, 0.8);
  EXPECT_NEAR(p.lower, 0.4901625, 1e-6);
  EXPECT_NEAR(p.upper, 0.9433178, 1e-6);
  const Proportion all = wilson_interval(20, 20);
  EXPECT_EQ(all.upper, 1.0);
  EXPECT_NEAR(all.lower, 0.8388748, 1e-6);
  // No success: the lower bound is 0 exactly (it printed as 2.71051e-20 for 0 of 15 000).
  for (std::size_t n : {1u, 7u, 15'000u, 1'000'000u}) {
    EXPECT_EQ(wilson_interval(0, n).lower, 0.0) << n;
    EXPECT_EQ(wilson_interval(n, n).upper, 1.0) << n;
    EXPECT_GT(wilson_interval(0, n).upper, 0.0) << n;
  }
  const Proportion none = wilson_interval(0, 0);
  EXPECT_EQ(none.value, 0.0);
  EXPECT_EQ(none.lower, 0.0);
  EXPECT_EQ(none.upper, 1.0);
  EXPECT_INVALID(wilson_interval(3, 2), "successes");
  EXPECT_INVALID(wilson_interval(1, 2, 0.0), "z");
}

TEST(EvaluateCertificates, CoverageRateAndFalseCertificationPerUnit) {
  const double q = 1.0, rho = 0.5;
  const std::vector<TestWindow> w = {
      {1, 3.0, 2.5},  // ĉ = 2 ≤ 2.5 covered; certified (3 ≥ 1.5), d* ≥ ρ
      {1, 2.0, 1.2},  // ĉ = 1 ≤ 1.2 covered; certified
      {2, 4.0, 2.0},  // ĉ = 3 > 2: unit 2 not covered; certified, d* ≥ ρ
      {3, 1.2, 0.1},  // ĉ = 0.2 > 0.1: not covered; not certified (1.2 < 1.5)
      {4, 2.0, 0.3},  // ĉ = 1 > 0.3: not covered; certified with d* < ρ: false certification
      {4, 0.5, 9.0},  // covered, not certified
  };
  const CertificateMetrics m = evaluate_certificates(w, q, rho);
  EXPECT_EQ(m.coverage.successes, 1u);
  EXPECT_EQ(m.coverage.trials, 4u);
  EXPECT_EQ(m.certificate_rate.successes, 4u);
  EXPECT_EQ(m.certificate_rate.trials, 6u);
  EXPECT_EQ(m.false_certification.successes, 1u);
  EXPECT_EQ(m.false_certification.trials, 4u);
  const CertificateMetrics infinite = evaluate_certificates(w, kInf, rho);
  EXPECT_EQ(infinite.coverage.successes, 4u);  // ĉ = −∞ covers everything
  EXPECT_EQ(infinite.certificate_rate.successes, 0u);
  EXPECT_INVALID(evaluate_certificates(std::vector<TestWindow>{{1, 1.0, std::nan("")}}, q, rho),
                 "windows[0].realized_distance");
}

// Audit3 D8: q̂ and ρ were checked only inside the loop over the windows, so an empty set of
// windows accepted any; and a bad window was named without its index.
TEST(EvaluateCertificates, ValidatesQHatAndRhoFirstAndNamesTheWindow) {
  EXPECT_INVALID(evaluate_certificates({}, std::nan(""), 0.0), "q_hat");
  EXPECT_INVALID(evaluate_certificates({}, 1.0, -1.0), "rho");
  EXPECT_INVALID(evaluate_certificates({}, 1.0, kInf), "rho");
  const std::vector<TestWindow> w = {{1, 3.0, 2.5}, {1, 2.0, std::nan("")}, {2, std::nan(""), 1}};
  EXPECT_INVALID(evaluate_certificates(w, 1.0, 0.0), "windows[1].realized_distance");
  EXPECT_INVALID(evaluate_certificates(std::span(w).subspan(2), 1.0, 0.0),
                 "windows[0].plan_time_margin");
}

// Audit3 D1, as the metrics count it: a window without a predicted agent (m̂ = +∞) is not
// certified, and its bound of −∞ is no coverage failure, whatever its d*.
TEST(EvaluateCertificates, AWindowWithoutAPredictedAgentIsNotCertified) {
  const std::vector<TestWindow> w = {{1, 3.0, 2.5}, {2, kInf, 0.1}, {2, 2.0, 1.5}};
  const CertificateMetrics m = evaluate_certificates(w, 1.0, 0.5);
  EXPECT_EQ(m.certificate_rate.successes, 2u);  // windows 0 and 2
  EXPECT_EQ(m.coverage.successes, 2u);          // d* ≥ ĉ in both units
  EXPECT_EQ(m.false_certification.successes, 0u);
}

}  // namespace
}  // namespace clearcert
