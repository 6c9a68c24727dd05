// The service's use of the conformal core, as pure functions over stored windows: what a
// version is (unit scores, k and q̂ per η, the session set) and what a version achieves on
// held-out windows. No formula lives here — each calls clearcert::core.
#pragma once

#include <span>
#include <vector>

#include "clearcert/calibration/store.hpp"
#include "clearcert/calibration/types.hpp"
#include "clearcert/conformal.hpp"
#include "clearcert/rng.hpp"
#include "clearcert/session_rate.hpp"

namespace clearcert::calibration {

// n, window count, quantiles (in the order of `etas`) and the session set (taken from `set`);
// residual s = window_residual(m̂, h_c), unit score = max over the unit's windows.
VersionInfo compute_version(WindowSet set, std::span<const double> etas);

// The same version from the sessions' summaries (their unit scores and window counts): equal,
// bit for bit, to compute_version over the windows the summaries were kept from.
VersionInfo compute_version(SessionSummaries summaries, std::span<const double> etas);

// How EvaluateVersion resamples sessions for the certificate rate's interval when a session has
// several windows: the core's default resample count and a fixed seed, so the same held-out
// windows always give the same interval (docs/calibration-service.md, "Which interval each
// rate carries"). The sessions are resampled in name order (units ascending).
inline constexpr SessionBootstrap kEvaluateBootstrap{kDefaultBootstrapResamples,
                                                     stable_hash("clearcert.v1.EvaluateVersion")};

// successes / trials over units (sessions) with its Wilson 95 % interval.
Proportion wilson_proportion(std::uint64_t successes, std::uint64_t trials);

// A rate over windows with the interval the core gave it (window_rate, linearized_window_rate).
Proportion window_proportion(const WindowRate& rate);

// Coverage and unit false certification with Wilson intervals over the units; the certificate
// rate with the session-aware interval of evaluate_held_out_certificates (kEvaluateBootstrap).
HeldOutMetrics evaluate_held_out(std::span<const StoredWindow> windows, double q_hat, double rho);

// Each unit's certificates (certify_units), in increasing unit order: what the coverage
// monitor adds to its running counts.
std::vector<UnitCertificates> certify_stored_units(std::span<const StoredWindow> windows,
                                                   double q_hat, double rho);

}  // namespace clearcert::calibration
