#include "clearcert/conformal.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <string_view>

#include "clearcert/error.hpp"
#include "decimal.hpp"
#include "field.hpp"

namespace clearcert {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

using detail::element;

// Throws for a pair whose difference m̂ − h_c is NaN: naming the input that is NaN, or else the
// plan-time one, for the same infinity on both sides (no predicted and no realized agent). A
// window with m̂ = +∞ is neither calibrated nor certified, so that is the side named.
[[noreturn]] void reject_residual(double plan_time_margin, double realized_certified_margin,
                                  std::string_view plan_field, std::string_view realized_field) {
  require(!std::isnan(plan_time_margin), plan_field, "must not be NaN");
  require(!std::isnan(realized_certified_margin), realized_field, "must not be NaN");
  throw InvalidArgument(std::string(plan_field), std::string("must not be the same infinity as ")
                                                     .append(realized_field)
                                                     .append(": their difference is no residual"));
}

// The arguments of a certificate besides m̂, checked once for many windows.
void validate_certificate_settings(double q_hat, double rho) {
  require(!std::isnan(q_hat), "q_hat", "must not be NaN");
  require(std::isfinite(rho) && rho >= 0, "rho", "must be finite and >= 0");
}

}  // namespace

void validate_eta(double eta) {
  require(std::isfinite(eta) && eta > 0 && eta < 1, "eta", "must be in (0, 1)");
}

std::optional<std::size_t> conformal_rank(std::size_t n, double eta) {
  validate_eta(eta);
  // k = ⌈(n+1)(1−η)⌉ = (n+1) − ⌊(n+1)·η⌋, with the product taken exactly for η as written.
  const unsigned __int128 units = static_cast<unsigned __int128>(n) + 1;
  const unsigned __int128 k = units - detail::scale_by_decimal(units, eta).whole;
  if (k > n) return std::nullopt;
  return static_cast<std::size_t>(k);
}

double conformal_quantile(std::span<const double> unit_scores, double eta) {
  validate_eta(eta);
  for (std::size_t i = 0; i < unit_scores.size(); ++i) {
    if (std::isnan(unit_scores[i])) {
      throw InvalidArgument(element("unit_scores", i), "must not be NaN");
    }
  }
  const std::optional<std::size_t> k = conformal_rank(unit_scores.size(), eta);
  if (!k) return kInf;
  std::vector<double> sorted(unit_scores.begin(), unit_scores.end());
  const auto kth = sorted.begin() + static_cast<std::ptrdiff_t>(*k - 1);
  std::nth_element(sorted.begin(), kth, sorted.end());
  return *kth;
}

double window_residual(double plan_time_margin, double realized_certified_margin) {
  const double s = plan_time_margin - realized_certified_margin;
  if (std::isnan(s)) {
    reject_residual(plan_time_margin, realized_certified_margin, "plan_time_margin",
                    "realized_certified_margin");
  }
  return s;
}

double simultaneous_window_score(std::span<const double> plan_time_margins,
                                 std::span<const double> realized_certified_margins) {
  require(!plan_time_margins.empty(), "plan_time_margins", "must not be empty");
  require(plan_time_margins.size() == realized_certified_margins.size(),
          "realized_certified_margins", "must have one entry per candidate");
  double score = -kInf;
  for (std::size_t i = 0; i < plan_time_margins.size(); ++i) {
    const double s = plan_time_margins[i] - realized_certified_margins[i];
    if (std::isnan(s)) {
      reject_residual(plan_time_margins[i], realized_certified_margins[i],
                      element("plan_time_margins", i), element("realized_certified_margins", i));
    }
    score = std::max(score, s);
  }
  return score;
}

std::vector<double> unit_scores(std::span<const UnitResidual> residuals) {
  std::map<std::size_t, double> by_unit;
  for (std::size_t i = 0; i < residuals.size(); ++i) {
    const UnitResidual& r = residuals[i];
    if (std::isnan(r.residual)) {
      throw InvalidArgument(element("residuals", i).append(".residual"), "must not be NaN");
    }
    auto [it, inserted] = by_unit.emplace(r.unit, r.residual);
    if (!inserted) it->second = std::max(it->second, r.residual);
  }
  std::vector<double> out;
  out.reserve(by_unit.size());
  for (const auto& [unit, score] : by_unit) out.push_back(score);
  return out;
}

Certificate certify(double plan_time_margin, double q_hat, double rho) {
  require(!std::isnan(plan_time_margin), "plan_time_margin", "must not be NaN");
  validate_certificate_settings(q_hat, rho);
  // No calibrated window has a non-finite m̂: m̂ = +∞ (no predicted agent) has a residual of
  // +∞, which no calibration keeps, so no q̂ covers it. Fail closed, with no bound.
  if (!std::isfinite(plan_time_margin) || q_hat == kInf) return {-kInf, false};
  return {plan_time_margin - q_hat, plan_time_margin >= q_hat + rho};
}

Proportion wilson_interval(std::size_t successes, std::size_t trials, double z) {
  require(successes <= trials, "successes", "must not exceed trials");
  require(std::isfinite(z) && z > 0, "z", "must be finite and > 0");
  Proportion p{successes, trials, 0.0, 0.0, 1.0};
  if (trials == 0) return p;
  const double n = static_cast<double>(trials);
  const double phat = static_cast<double>(successes) / n;
  const double z2 = z * z;
  const double centre = (phat + z2 / (2 * n)) / (1 + z2 / n);
  const double half = z * std::sqrt(phat * (1 - phat) / n + z2 / (4 * n * n)) / (1 + z2 / n);
  p.value = phat;
  // At 0 (all) successes the bound is 0 (1) exactly; centre - half rounds to about 1e-20.
  p.lower = successes == 0 ? 0.0 : std::max(0.0, centre - half);
  p.upper = successes == trials ? 1.0 : std::min(1.0, centre + half);
  return p;
}

std::vector<UnitCertificates> certify_units(std::span<const TestWindow> windows, double q_hat,
                                            double rho) {
  validate_certificate_settings(q_hat, rho);  // also when there is no window
  std::map<std::size_t, UnitCertificates> units;
  for (std::size_t i = 0; i < windows.size(); ++i) {
    const TestWindow& w = windows[i];
    if (std::isnan(w.plan_time_margin) || std::isnan(w.realized_distance)) {
      const std::string field = element("windows", i);
      require(!std::isnan(w.plan_time_margin), field + ".plan_time_margin", "must not be NaN");
      require(!std::isnan(w.realized_distance), field + ".realized_distance", "must not be NaN");
    }
    const Certificate c = certify(w.plan_time_margin, q_hat, rho);
    UnitCertificates& u = units[w.unit];
    u.unit = w.unit;
    ++u.windows;
    if (w.realized_distance < c.lower_bound) u.covered = false;
    if (c.certified) {
      ++u.certified;
      if (w.realized_distance < rho) u.falsely_certified = true;
    }
  }
  std::vector<UnitCertificates> out;
  out.reserve(units.size());
  for (const auto& [unit, state] : units) out.push_back(state);
  return out;
}

CertificateMetrics tally_certificates(std::span<const UnitCertificates> units) {
  std::size_t covered = 0, false_units = 0, certified = 0, windows = 0;
  for (const UnitCertificates& u : units) {
    covered += u.covered ? 1 : 0;
    false_units += u.falsely_certified ? 1 : 0;
    certified += u.certified;
    windows += u.windows;
  }
  return {wilson_interval(covered, units.size()), wilson_interval(certified, windows),
          wilson_interval(false_units, units.size())};
}

CertificateMetrics evaluate_certificates(std::span<const TestWindow> windows, double q_hat,
                                         double rho) {
  return tally_certificates(certify_units(windows, q_hat, rho));
}

}  // namespace clearcert
