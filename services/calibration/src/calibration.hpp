// The service's use of the conformal core, as pure functions over stored windows: what a
// version is (unit scores, k and q̂ per η, the session set) and what a version achieves on
// held-out windows. No formula lives here — each calls clearcert::core.
#pragma once

#include <span>
#include <vector>

#include "clearcert/calibration/store.hpp"
#include "clearcert/calibration/types.hpp"

namespace clearcert::calibration {

// n, window count, quantiles (in the order of `etas`) and the session set (taken from `set`);
// residual s = window_residual(m̂, h_c), unit score = max over the unit's windows.
VersionInfo compute_version(WindowSet set, std::span<const double> etas);

// The same version from the sessions' summaries (their unit scores and window counts): equal,
// bit for bit, to compute_version over the windows the summaries were kept from.
VersionInfo compute_version(SessionSummaries summaries, std::span<const double> etas);

// successes / trials with its Wilson 95 % interval.
Proportion wilson_proportion(std::uint64_t successes, std::uint64_t trials);

// Coverage, certificate rate and unit false certification with Wilson intervals.
HeldOutMetrics evaluate_held_out(std::span<const StoredWindow> windows, double q_hat, double rho);

}  // namespace clearcert::calibration
