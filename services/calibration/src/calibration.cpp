#include "calibration.hpp"

#include "clearcert/conformal.hpp"
#include "clearcert/held_out.hpp"

namespace clearcert::calibration {
namespace {

// A proportion over units: Wilson's interval over them.
Proportion to_proportion(const clearcert::Proportion& p) {
  return {p.successes, p.trials, p.value, p.lower, p.upper, {IntervalKind::kWilson, p.trials, 0}};
}

std::vector<TestWindow> test_windows(std::span<const StoredWindow> windows) {
  std::vector<TestWindow> test;
  test.reserve(windows.size());
  for (const StoredWindow& w : windows) {
    test.push_back({w.unit, w.plan_time_margin, w.realized_distance});
  }
  return test;
}

// n, k and q̂ per η from the unit scores.
VersionInfo version_of(std::span<const double> scores, std::span<const double> etas) {
  VersionInfo v;
  v.n = scores.size();
  for (double eta : etas) {
    const std::optional<std::size_t> k = conformal_rank(scores.size(), eta);
    v.quantiles.push_back({eta, k ? std::optional<std::uint64_t>(*k) : std::nullopt,
                           conformal_quantile(scores, eta)});
  }
  return v;
}

}  // namespace

VersionInfo compute_version(WindowSet set, std::span<const double> etas) {
  std::vector<UnitResidual> residuals;
  residuals.reserve(set.windows.size());
  for (const StoredWindow& w : set.windows) {
    residuals.push_back({w.unit, window_residual(w.plan_time_margin, w.realized_certified_margin)});
  }
  VersionInfo v = version_of(unit_scores(residuals), etas);
  v.windows = set.windows.size();
  v.sessions = std::move(set.sessions);
  return v;
}

VersionInfo compute_version(SessionSummaries summaries, std::span<const double> etas) {
  std::vector<double> scores;
  scores.reserve(summaries.summaries.size());
  std::uint64_t windows = 0;
  for (const SessionSummary& s : summaries.summaries) {
    scores.push_back(s.unit_score);
    windows += s.windows;
  }
  VersionInfo v = version_of(scores, etas);
  v.windows = windows;
  v.sessions = std::move(summaries.sessions);
  return v;
}

Proportion wilson_proportion(std::uint64_t successes, std::uint64_t trials) {
  return to_proportion(wilson_interval(successes, trials));
}

Proportion window_proportion(const WindowRate& r) {
  const clearcert::Proportion& p = r.rate;
  return {p.successes, p.trials, p.value, p.lower, p.upper, r.interval};
}

HeldOutMetrics evaluate_held_out(std::span<const StoredWindow> windows, double q_hat, double rho) {
  const HeldOutCertificates m =
      evaluate_held_out_certificates(test_windows(windows), q_hat, rho, kEvaluateBootstrap);
  HeldOutMetrics out;
  out.q_hat = q_hat;
  out.units = m.coverage.trials;
  out.windows = windows.size();
  out.coverage = to_proportion(m.coverage);
  out.certificate_rate = window_proportion(m.certificate_rate);
  out.false_certification = to_proportion(m.false_certification);
  return out;
}

std::vector<UnitCertificates> certify_stored_units(std::span<const StoredWindow> windows,
                                                   double q_hat, double rho) {
  return certify_units(test_windows(windows), q_hat, rho);
}

}  // namespace clearcert::calibration
