// Post-selection split-conformal calibration of section IV-C (Theorem 1, Corollary 1).
//
// A window's residual is s = m̂(τ, I) − h_c(τ, O*): how much the plan-time statistic of the
// selected trajectory overestimated its realized certified margin. A unit (session) scores
// the max over its windows. With n calibration units, k = ⌈(n+1)(1−η)⌉ and q̂ = S_(k), the
// k-th smallest unit score, or +∞ when k > n. The certificate is ĉ = m̂ − q̂; a window is
// certified when m̂ ≥ q̂ + ρ.
#pragma once

#include <cstddef>
#include <optional>
#include <span>
#include <vector>

namespace clearcert {

// Throws InvalidArgument unless η ∈ (0, 1).
void validate_eta(double eta);

// k = ⌈(n+1)(1−η)⌉ computed exactly for η as written in decimal (η is read back through
// its shortest round-trip decimal form, so n = 9, η = 0.1 gives 9); nullopt when k > n.
std::optional<std::size_t> conformal_rank(std::size_t n, double eta);

// q̂ = S_(k) over the unit scores, +∞ when the rank does not exist (also for no scores).
// Throws InvalidArgument for a NaN score or η outside (0, 1).
double conformal_quantile(std::span<const double> unit_scores, double eta);

// s = m̂ − h_c(τ, O*); +∞ for m̂ = +∞ (no predicted agent), −∞ for h_c = +∞ (no realized
// agent). Throws InvalidArgument for a NaN input, and for the same infinity on both sides
// (naming plan_time_margin), whose difference is no residual.
double window_residual(double plan_time_margin, double realized_certified_margin);

// The simultaneous-all-candidates variant: the window score is the largest residual over every
// candidate of the window, so q̂ certifies all of them at once. Spans have one entry per
// candidate and must be of equal, non-zero length.
double simultaneous_window_score(std::span<const double> plan_time_margins,
                                 std::span<const double> realized_certified_margins);

// Window residuals tagged with their unit; unit_scores returns one max per distinct unit,
// in increasing unit order.
struct UnitResidual {
  std::size_t unit;
  double residual;
};
std::vector<double> unit_scores(std::span<const UnitResidual> residuals);

struct Certificate {
  double lower_bound;  // ĉ = m̂ − q̂ (−∞, no bound, when q̂ = +∞ or m̂ is not finite)
  bool certified;      // m̂ ≥ q̂ + ρ, for a finite m̂ and q̂ < +∞
};
// A non-finite m̂ (+∞: no predicted agent) is never certified: no calibration window has one.
// q̂ = −∞ (at least k unit scores of −∞: units with no realized agent) certifies a finite m̂
// with ĉ = +∞. Throws InvalidArgument for ρ < 0 or NaN inputs.
Certificate certify(double plan_time_margin, double q_hat, double rho = 0.0);

// Binomial proportion with its Wilson score interval (default 95 %).
struct Proportion {
  std::size_t successes = 0;
  std::size_t trials = 0;
  double value = 0;  // successes / trials, 0 when trials = 0
  double lower = 0;
  double upper = 1;
};
Proportion wilson_interval(std::size_t successes, std::size_t trials, double z = 1.959963984540054);

// One held-out window: its unit, the plan-time statistic of the selected trajectory and the
// realized exact clearance d*(τ, O*).
struct TestWindow {
  std::size_t unit;
  double plan_time_margin;
  double realized_distance;
};

// One held-out unit's certificates.
struct UnitCertificates {
  std::size_t unit = 0;
  std::size_t windows = 0;
  std::size_t certified = 0;       // windows with m̂ ≥ q̂ + ρ
  bool covered = true;             // every window has d* ≥ m̂ − q̂
  bool falsely_certified = false;  // a certified window with d* < ρ
};
// One entry per distinct unit of `windows`, in increasing unit order. Throws InvalidArgument
// for a NaN q̂ or a ρ that is not finite and ≥ 0 (with or without windows), and for a NaN in a
// window (`windows[i].plan_time_margin`, `.realized_distance`).
std::vector<UnitCertificates> certify_units(std::span<const TestWindow> windows, double q_hat,
                                            double rho = 0.0);

struct CertificateMetrics {
  Proportion coverage;           // units whose every window has d* ≥ m̂ − q̂
  Proportion certificate_rate;   // windows with m̂ ≥ q̂ + ρ
  Proportion false_certification;  // units with a certified window whose d* < ρ
};
// The metrics of certify_units' units, each with Wilson's interval over its trials. For the
// certificate rate, whose trials are windows, that interval is right only when every unit has
// one window: with several it is too narrow (they are not independent), and
// evaluate_held_out_certificates (held_out.hpp) gives the session-aware one.
CertificateMetrics tally_certificates(std::span<const UnitCertificates> units);
// tally_certificates(certify_units(windows, q_hat, rho)); throws as certify_units does.
CertificateMetrics evaluate_certificates(std::span<const TestWindow> windows, double q_hat,
                                         double rho = 0.0);

}  // namespace clearcert
