// What the coverage monitor keeps of one (fingerprint, alias, version) between passes and
// restarts (the `state` and `calibration` of a store's MonitorRecord), and its encodings:
// JSON for the state, one hexadecimal float per calibration score, so both round-trip bit
// for bit. A state written before the certificate rate's per-session sums were kept still
// decodes (session_sums = false). δ, J and ρ are fixed when monitoring of a version starts: Ville's
// bound holds for a threshold chosen in advance, not for one changed along the way.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "clearcert/exchangeability.hpp"
#include "clearcert/session_rate.hpp"

namespace clearcert::calibration {

// Running counts of one η of the version over the units taken so far.
struct MonitorEtaCounts {
  double eta = 0;
  double q_hat = 0;
  std::uint64_t covered_units = 0;            // every window has d* ≥ m̂ − q̂
  // Windows with m̂ ≥ q̂ + ρ (certified.successes), with the per-session sums of the
  // certificate rate's session-aware interval (linearized_window_rate): Σc_i², Σc_i n_i, Σn_i².
  // Its sessions and windows are the state's units and windows.
  SessionRateSums certified;
  std::uint64_t falsely_certified_units = 0;  // a certified window with d* < ρ
};

struct MonitorState {
  std::string statistic;
  std::int64_t frozen_at_unix_ms = 0;  // the version's; sessions begun before are not taken
  std::uint64_t calibration_units = 0;
  double delta = 0.01;
  double jump_rate = 0.01;
  double rho = 0;
  std::uint64_t units = 0;
  std::uint64_t windows = 0;
  std::vector<MonitorEtaCounts> etas;
  // false for a state persisted before the sums were kept ("certified_squared" absent): its
  // sums hold only C, S and N, and its certificate rate keeps Wilson's interval over windows.
  bool session_sums = true;
  ConformalTestMartingale::Capital capital;
  double max_log_value = 0;      // log of the largest M_n so far (M_0 = 1)
  bool alarm = false;            // M_n reached 1/δ; stays raised for this version
  std::uint64_t alarm_unit = 0;  // n at the crossing
  std::string alarm_session;
  std::int64_t alarm_at_unix_ms = 0;
  std::uint64_t canary_version = 0;  // the candidate frozen on the alarm; 0: none
};

std::string encode_monitor_state(const MonitorState& state);
// Throws StoreError naming `source` when `text` is not a state this build wrote.
MonitorState decode_monitor_state(const std::string& text, const std::string& source);

std::string encode_scores(const std::vector<double>& scores);
std::vector<double> decode_scores(const std::string& text, const std::string& source);

}  // namespace clearcert::calibration
