// The evaluator's configuration (deploy/evaluator.yaml), loaded once at start-up.
//
// `pipeline` holds the evaluator's part of every pipeline (statistics, α, μ, selector); the
// planner's part arrives in each query as its planner_fingerprint. The evaluator runs one
// pipeline per statistic and planner identity and publishes one Certificate per pipeline and
// query; `planners`, when not empty, is the only identities it serves. Relative paths are
// resolved against the config file's directory. Unknown keys and bad values throw
// InvalidArgument("config.<key>", reason).
#pragma once

#include <chrono>
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "clearcert/evaluation.hpp"

namespace clearcert::evaluator {

// DDS Security (PKI-DH authentication, access control, AES-GCM-GMAC). Files are PEM (certs,
// key) and S/MIME-signed XML (governance, permissions), as deploy/dds-security/make-pki.sh
// writes them.
struct SecuritySettings {
  bool enabled = false;
  std::filesystem::path identity_ca;
  std::filesystem::path identity_certificate;
  std::filesystem::path private_key;
  std::filesystem::path permissions_ca;
  std::filesystem::path governance;
  std::filesystem::path permissions;
};

struct DdsSettings {
  int domain_id = 0;
  // Fast DDS XML profiles (deploy/qos/clearcert.xml); every endpoint needs them. A loaded
  // configuration defaults to qos/clearcert.xml beside it.
  std::filesystem::path qos_file;
  std::string participant_profile = "clearcert_participant";
  SecuritySettings security{};
};

// Bounds on what one PlanningQuery may hold (bigger ⇒ INVALID_QUERY).
struct QueryLimits {
  std::size_t max_candidates = 64;
  std::size_t max_steps = 101;
  std::size_t max_agents = 32;
  std::size_t max_samples = 128;
  std::size_t max_planners = 8;  // planner identities served at once (each is watched)
  // An identity outside `planners` that has not queried for this long frees its slot, and its
  // pipelines' calibration state and watch streams are released.
  double planner_idle_seconds = 300.0;
};

// The evaluator's settings of its pipelines: one pipeline per statistic, all sharing α, μ
// and the selector (so one kernel call serves them all).
struct PipelineSettings {
  std::vector<Statistic> statistics{
      {StatisticKind::kNominal, 1.0}, {StatisticKind::kCvar, 0.30}, {StatisticKind::kCvar, 0.10}};
  MarginParams margin{};      // α = 10, μ = 0
  SelectorConfig selector{};  // the paper's offline rule, gate 0
};

struct CalibrationSettings {
  bool enabled = true;  // false: never certify (NO_CALIBRATION), spool only
  std::string address = "127.0.0.1:50051";
  bool insecure = false;                   // plaintext gRPC, loopback development only
  std::filesystem::path root_certificate;  // PEM of the CA that signed the server's cert
  std::string token;                       // bearer token of role `vehicle`
  std::string alias = "production";
  double eta = 0.10;                  // which of the version's q̂ to apply
  double rho = 0.0;                   // certify when m̂ ≥ q̂ + ρ
  double stale_after_seconds = 60.0;  // stream lost for longer ⇒ STALE_CALIBRATION
  double reconnect_seconds = 1.0;
};

struct SpoolSettings {
  std::filesystem::path path = "evaluator-spool.sqlite";  // loaded: beside the configuration
  std::size_t batch_size = 500;  // records per SubmitResiduals
  // A shipment waits for batch_size rows at most this long after its first row (0: at once):
  // fewer, fuller batches for the fleet's store (shipper.hpp).
  double linger_seconds = 10.0;
  double retry_seconds = 1.0;         // after a failed shipment
  std::size_t keep_shipped = 100000;  // shipped rows kept for audit, oldest pruned
};

// Windows waiting for their Outcome.
struct PendingSettings {
  std::size_t capacity = 10000;
  double ttl_seconds = 60.0;  // ≥ horizon + the planner's outcome delay
};

struct EvaluatorConfig {
  PipelineSettings pipeline{};
  // Planner fingerprints served (and watched from the start); empty serves any identity, up
  // to limits.max_planners, each watched from its first query.
  std::vector<std::string> planners;
  DdsSettings dds{};
  QueryLimits limits{};
  CalibrationSettings calibration{};
  SpoolSettings spool{};
  PendingSettings pending{};
  std::string log_level = "info";
  // HOST:PORT of the Prometheus /metrics endpoint (port 0: ephemeral); empty: no endpoint.
  std::string metrics_listen;
};

// Whether validation checks the files a running evaluator opens (the QoS profiles and the
// participant profile in them, the DDS Security files, the calibration service's root
// certificate): not for what only reads the pipeline settings, such as --print-fingerprints on
// a copy of the configuration.
enum class Files { kChecked, kUnchecked };

EvaluatorConfig load_config(const std::filesystem::path& file, Files files = Files::kChecked);

// Throws InvalidArgument naming the offending setting.
void validate(const EvaluatorConfig& config, Files files = Files::kChecked);

// A validated setting in seconds (finite, within its key's range) as a std::chrono duration,
// rounded up: a positive setting never becomes 0, and the range keeps the cast from
// overflowing.
template <typename Duration>
Duration to_duration(double seconds) {
  return std::chrono::ceil<Duration>(std::chrono::duration<double>(seconds));
}

}  // namespace clearcert::evaluator
