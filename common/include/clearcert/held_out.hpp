// The held-out metrics of a calibration, each rate with the interval its trials call for
// (docs/math.md, "Intervals of the held-out rates"): coverage and unit false certification
// count units (sessions), the exchangeable trials, and carry Wilson's interval; the
// certificate rate counts windows, and a session's windows are not independent trials, so it
// carries window_rate's session-aware interval (session_rate.hpp). Pure computation.
#pragma once

#include <span>

#include "clearcert/conformal.hpp"
#include "clearcert/session_rate.hpp"

namespace clearcert {

struct HeldOutCertificates {
  Proportion coverage;             // units whose every window has d* ≥ m̂ − q̂ (Wilson)
  WindowRate certificate_rate;     // windows with m̂ ≥ q̂ + ρ (window_rate over the units)
  Proportion false_certification;  // units with a certified window whose d* < ρ (Wilson)
};

// evaluate_certificates' counts, with the certificate rate's interval from window_rate over
// the units (in increasing unit order) with `bootstrap`'s resamples and seed: Wilson's when
// every unit has one window, the session bootstrap otherwise (Wilson's over the units when no
// window, or every one, is certified). No window: every proportion 0 of 0 with [0, 1].
// Deterministic in the inputs and the bootstrap. Throws InvalidArgument as
// evaluate_certificates does, and naming "bootstrap.resamples" when it is zero.
HeldOutCertificates evaluate_held_out_certificates(std::span<const TestWindow> windows,
                                                   double q_hat, double rho,
                                                   const SessionBootstrap& bootstrap);

}  // namespace clearcert
