// held_out.hpp: the held-out metrics with the certificate rate's session-aware interval.
#include "clearcert/held_out.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "test_util.hpp"

namespace clearcert {
namespace {

void expect_same(const Proportion& a, const Proportion& b) {
  EXPECT_EQ(a.successes, b.successes);
  EXPECT_EQ(a.trials, b.trials);
  EXPECT_EQ(a.value, b.value);
  EXPECT_EQ(a.lower, b.lower);
  EXPECT_EQ(a.upper, b.upper);
}

// Units 7, 3, 12, 5, ... (in no order, not dense), 12 windows each, whose windows agree within
// the unit: m̂ = 3 in every window of every third unit, 0.5 elsewhere, so with q̂ = 1 the
// certified windows come in whole units. The rate's interval is window_rate over the units in
// increasing unit order, the session bootstrap, much wider than Wilson's over the windows;
// coverage and false certification are evaluate_certificates' with Wilson over the units.
TEST(HeldOutCertificates, ManyCorrelatedWindowsGetTheSessionBootstrap) {
  std::vector<TestWindow> windows;
  std::vector<std::size_t> ids;
  for (std::size_t i = 0; i < 30; ++i) ids.push_back((i * 7 + 3) % 31);
  for (std::size_t w = 0; w < 12; ++w) {
    for (std::size_t id : ids) windows.push_back({id, id % 3 == 0 ? 3.0 : 0.5, 2.5});
  }
  const SessionBootstrap bootstrap{2000, 17};
  const HeldOutCertificates h = evaluate_held_out_certificates(windows, 1.0, 0.0, bootstrap);
  std::vector<std::size_t> certified, counts;
  std::vector<std::size_t> sorted = ids;
  std::sort(sorted.begin(), sorted.end());
  for (std::size_t id : sorted) {
    certified.push_back(id % 3 == 0 ? 12 : 0);
    counts.push_back(12);
  }
  const WindowRate expected = window_rate(certified, counts, 2000, 17);
  EXPECT_EQ(h.certificate_rate.interval.kind, IntervalKind::kSessionBootstrap);
  EXPECT_EQ(h.certificate_rate.interval.sessions, 30u);
  EXPECT_EQ(h.certificate_rate.interval.resamples, 2000u);
  expect_same(h.certificate_rate.rate, expected.rate);
  const CertificateMetrics m = evaluate_certificates(windows, 1.0, 0.0);
  EXPECT_EQ(h.certificate_rate.rate.successes, m.certificate_rate.successes);
  EXPECT_EQ(h.certificate_rate.rate.trials, 360u);
  EXPECT_GT(h.certificate_rate.rate.upper - h.certificate_rate.rate.lower,
            2.5 * (m.certificate_rate.upper - m.certificate_rate.lower));
  expect_same(h.coverage, m.coverage);
  expect_same(h.false_certification, m.false_certification);
}

TEST(HeldOutCertificates, OneWindowPerUnitIsWilsons) {
  const std::vector<TestWindow> w = {{1, 3.0, 2.5}, {2, 2.0, 1.2}, {4, 0.5, 9.0}, {9, 4.0, 0.1}};
  const HeldOutCertificates h = evaluate_held_out_certificates(w, 1.0, 0.5, {});
  const CertificateMetrics m = evaluate_certificates(w, 1.0, 0.5);
  EXPECT_EQ(h.certificate_rate.interval.kind, IntervalKind::kWilson);
  EXPECT_EQ(h.certificate_rate.interval.sessions, 4u);
  expect_same(h.certificate_rate.rate, m.certificate_rate);
  expect_same(h.coverage, m.coverage);
  expect_same(h.false_certification, m.false_certification);
}

TEST(HeldOutCertificates, NoWindowIsNothingOfNothing) {
  const HeldOutCertificates h = evaluate_held_out_certificates({}, 1.0, 0.0, {});
  EXPECT_EQ(h.certificate_rate.interval.kind, IntervalKind::kWilson);
  EXPECT_EQ(h.certificate_rate.interval.sessions, 0u);
  expect_same(h.certificate_rate.rate, wilson_interval(0, 0));
  expect_same(h.coverage, wilson_interval(0, 0));
}

TEST(HeldOutCertificates, RejectsBadInputFirst) {
  const std::vector<TestWindow> w = {{1, 3.0, 2.5}, {1, 2.0, std::nan("")}};
  EXPECT_INVALID(evaluate_held_out_certificates({}, 1.0, 0.0, {0, 1}), "bootstrap.resamples");
  EXPECT_INVALID(evaluate_held_out_certificates({}, std::nan(""), 0.0, {}), "q_hat");
  EXPECT_INVALID(evaluate_held_out_certificates({}, 1.0, -1.0, {}), "rho");
  EXPECT_INVALID(evaluate_held_out_certificates(w, 1.0, 0.0, {}), "windows[1].realized_distance");
}

}  // namespace
}  // namespace clearcert
