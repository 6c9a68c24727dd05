// The calibration service's data, in plain C++: what a residual record, a session selection,
// a calibration version and held-out metrics are. Shared by the client, the service and the
// store; the wire form is proto/clearcert/v1/calibration.proto.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "clearcert/session_rate.hpp"

namespace clearcert::calibration {

// One window of one session; the idempotency key is (fingerprint, statistic, session, window).
struct ResidualRecord {
  std::string fingerprint;
  std::string statistic;  // statistic_name(), e.g. "nominal", "cvar0.30"
  std::string vehicle;
  std::string session;
  std::uint32_t window = 0;
  double plan_time_margin = 0;           // m̂
  double realized_certified_margin = 0;  // h_c(τ, O*)
  double realized_distance = 0;          // d*
  double plan_time = 0;                  // seconds
  std::string site;                      // optional tag
  std::string city;                      // optional tag
};

struct SubmitResult {
  std::uint64_t stored = 0;      // new records
  std::uint64_t duplicates = 0;  // already stored, acknowledged again
};

// Which sessions: every stored one, an explicit list, a tag (key "site" or "city"), or a
// plan-time range [start, end) that all the session's windows fall in.
struct AllSessions {};
struct SessionList {
  std::vector<std::string> sessions;
};
struct TagSelection {
  std::string key;
  std::string value;
};
struct TimeRange {
  double start = 0;
  double end = 0;
};
using SessionSelection = std::variant<AllSessions, SessionList, TagSelection, TimeRange>;

struct FreezeRequest {
  std::string fingerprint;
  std::string statistic;
  std::vector<double> etas;
  SessionSelection selection = AllSessions{};
  std::string note;
};

struct Quantile {
  double eta = 0;
  std::optional<std::uint64_t> k;  // nullopt when ⌈(n+1)(1−η)⌉ > n
  double q_hat = 0;                // +inf then
};

struct VersionInfo {
  std::string fingerprint;
  std::uint64_t version = 0;
  std::string statistic;
  std::uint64_t n = 0;        // units
  std::uint64_t windows = 0;  // windows
  std::vector<Quantile> quantiles;
  std::int64_t created_at_unix_ms = 0;
  std::string note;
  std::string selection;              // description
  std::vector<std::string> sessions;  // filled only when asked for
};

// Which version GetCalibration resolves: a number, an alias, or the latest.
struct Latest {};
struct AliasName {
  std::string name;
};
using VersionRef = std::variant<std::uint64_t, AliasName, Latest>;

struct Calibration {
  std::string fingerprint;
  std::string statistic;
  std::uint64_t version = 0;
  double eta = 0;
  std::uint64_t n = 0;
  std::optional<std::uint64_t> k;
  double q_hat = 0;
  std::int64_t created_at_unix_ms = 0;
};

struct VersionList {
  std::vector<VersionInfo> versions;  // ascending
  std::vector<std::pair<std::string, std::uint64_t>> aliases;
};

struct Proportion {
  std::uint64_t successes = 0;
  std::uint64_t trials = 0;
  double value = 0;
  double lower = 0;  // the 95 % interval `interval` says
  double upper = 1;
  // Wilson's over the units for coverage and false certification; for a certificate rate, the
  // session-aware one of the core (docs/calibration-service.md, "Which interval each rate
  // carries"). From a server that predates the field: Wilson's over the trials.
  RateInterval interval;
};

struct EvaluateRequest {
  std::string fingerprint;
  std::uint64_t version = 0;
  double eta = 0;
  double rho = 0;
  SessionSelection selection;
  bool exclude_calibration_sessions = false;
};

struct HeldOutMetrics {
  double q_hat = 0;
  std::uint64_t units = 0;
  std::uint64_t windows = 0;
  Proportion coverage;
  Proportion certificate_rate;
  Proportion false_certification;
};

// GetMonitor's answer (docs/calibration-service.md, "Coverage monitor").
struct MonitorEtaReport {
  double eta = 0;
  double q_hat = 0;
  Proportion coverage;
  Proportion certificate_rate;
  Proportion false_certification;
};

struct MonitorReport {
  std::string fingerprint;
  std::string alias;
  std::uint64_t version = 0;
  std::string statistic;
  std::uint64_t calibration_units = 0;
  std::uint64_t units = 0;
  std::uint64_t windows = 0;
  double rho = 0;
  std::vector<MonitorEtaReport> etas;
  double martingale = 1;
  double max_martingale = 1;
  double delta = 0;
  bool alarm = false;
  std::uint64_t alarm_unit = 0;
  std::string alarm_session;
  std::int64_t alarm_at_unix_ms = 0;
  std::uint64_t canary_version = 0;
  std::int64_t updated_at_unix_ms = 0;
  std::uint64_t revision = 0;
};

}  // namespace clearcert::calibration
