#include "calibration.hpp"

#include "clearcert/conformal.hpp"

namespace clearcert::calibration {
namespace {

Proportion to_proportion(const clearcert::Proportion& p) {
  return {p.successes, p.trials, p.value, p.lower, p.upper};
}

}  // namespace

VersionInfo compute_version(WindowSet set, std::span<const double> etas) {
  std::vector<UnitResidual> residuals;
  residuals.reserve(set.windows.size());
  for (const StoredWindow& w : set.windows) {
    residuals.push_back({w.unit, window_residual(w.plan_time_margin, w.realized_certified_margin)});
  }
  const std::vector<double> scores = unit_scores(residuals);
  VersionInfo v;
  v.n = scores.size();
  v.windows = set.windows.size();
  v.sessions = std::move(set.sessions);
  for (double eta : etas) {
    const std::optional<std::size_t> k = conformal_rank(scores.size(), eta);
    v.quantiles.push_back({eta, k ? std::optional<std::uint64_t>(*k) : std::nullopt,
                           conformal_quantile(scores, eta)});
  }
  return v;
}

HeldOutMetrics evaluate_held_out(std::span<const StoredWindow> windows, double q_hat, double rho) {
  std::vector<TestWindow> test;
  test.reserve(windows.size());
  for (const StoredWindow& w : windows) {
    test.push_back({w.unit, w.plan_time_margin, w.realized_distance});
  }
  const CertificateMetrics m = evaluate_certificates(test, q_hat, rho);
  HeldOutMetrics out;
  out.q_hat = q_hat;
  out.units = m.coverage.trials;
  out.windows = windows.size();
  out.coverage = to_proportion(m.coverage);
  out.certificate_rate = to_proportion(m.certificate_rate);
  out.false_certification = to_proportion(m.false_certification);
  return out;
}

}  // namespace clearcert::calibration
