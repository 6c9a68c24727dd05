// The evaluator service: a DDS participant that certifies PlanningQuery messages and closes
// the residual loop (docs/evaluator.md).
//
//   query     → validate (INVALID_QUERY on any bad field, keep serving) → the pipelines of
//               its planner identity (watched from the first query on) → certify_query for
//               every requested pipeline → one Certificate each → remember the selections
//   outcome   → match its (vehicle, session, window) → realized_margins of each selection
//               → durable spool → shipper → SubmitResiduals → ResidualReport on DDS
//   q̂        ← CalibrationWatcher ← WatchCalibration on the configured alias
//
// Queries are certified on the DDS listener thread (lowest latency); outcomes go through a
// queue to a worker, because the spool's fsync must not delay certificates.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "clearcert/evaluator/config.hpp"
#include "clearcert/evaluator/pipeline.hpp"

namespace clearcert::evaluator {

struct ServiceStats {
  std::uint64_t queries = 0;
  std::uint64_t invalid_queries = 0;
  std::uint64_t certificates = 0;
  std::uint64_t certified = 0;
  std::uint64_t outcomes = 0;
  std::uint64_t unmatched_outcomes = 0;  // no pending window (expired, evicted or unknown)
  std::uint64_t invalid_outcomes = 0;
  std::uint64_t residuals_spooled = 0;
  std::uint64_t unscorable = 0;  // non-finite m̂ or residual (no agent on one side): not shipped
  std::uint64_t residuals_shipped = 0;
  std::uint64_t ship_failures = 0;
  std::uint64_t pending_expired = 0;
  std::uint64_t pending_evicted = 0;
};

class EvaluatorService {
 public:
  // Starts everything; throws std::runtime_error / InvalidArgument when it cannot.
  explicit EvaluatorService(const EvaluatorConfig& config);
  ~EvaluatorService();
  EvaluatorService(const EvaluatorService&) = delete;
  EvaluatorService& operator=(const EvaluatorService&) = delete;

  // The pipelines of a planner identity (served from now on, as on its first query); throws
  // InvalidArgument("planner_fingerprint", …) for one this evaluator does not serve.
  std::vector<Pipeline> pipelines_of(const std::string& planner);
  // The first half of a shutdown: stops reading queries and outcomes, and returns once every
  // outcome received is in the spool. What is left (the destructor) is shipping. Idempotent.
  void stop_intake();
  ServiceStats stats() const;
  // The bound port of config.metrics_listen (the ephemeral one for port 0); 0 when off.
  int metrics_port() const;
  // Up, with its DDS entities, and a usable calibration for every pipeline served (at least
  // one): what clearcert_evaluator_ready exports.
  bool ready() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace clearcert::evaluator
