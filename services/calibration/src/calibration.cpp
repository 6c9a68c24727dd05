#include "calibration.hpp"

#include "clearcert/conformal.hpp"

namespace clearcert::calibration {
namespace {

// Windows arrive ordered by session (the store's contract); a unit index per distinct session.
template <typename F>
void for_each_unit(std::span<const StoredWindow> windows, F&& f) {
  std::size_t unit = 0;
  for (std::size_t i = 0; i < windows.size(); ++i) {
    if (i > 0 && windows[i].session != windows[i - 1].session) ++unit;
    f(unit, windows[i]);
  }
}

Proportion to_proportion(const clearcert::Proportion& p) {
  return {p.successes, p.trials, p.value, p.lower, p.upper};
}

}  // namespace

VersionInfo compute_version(std::span<const StoredWindow> windows, std::span<const double> etas) {
  std::vector<UnitResidual> residuals;
  residuals.reserve(windows.size());
  VersionInfo v;
  for_each_unit(windows, [&](std::size_t unit, const StoredWindow& w) {
    residuals.push_back({unit, window_residual(w.plan_time_margin, w.realized_certified_margin)});
    if (v.sessions.empty() || v.sessions.back() != w.session) v.sessions.push_back(w.session);
  });
  const std::vector<double> scores = unit_scores(residuals);
  v.n = scores.size();
  v.windows = windows.size();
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
  for_each_unit(windows, [&](std::size_t unit, const StoredWindow& w) {
    test.push_back({unit, w.plan_time_margin, w.realized_distance});
  });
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
