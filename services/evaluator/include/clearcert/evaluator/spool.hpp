// The durable local spool of residuals (one SQLite file, WAL, synchronous = FULL).
//
// A residual is appended here before anything else happens with it, so it survives a killed
// evaluator; the shipper reads unshipped rows in append order, submits them, and marks them
// shipped only after the calibration service acknowledged them. The key (fingerprint,
// statistic, session, window) is unique here and idempotent at the service, so a record
// written twice (a re-delivered Outcome) or shipped twice (a crash between the service's
// acknowledgement and mark_shipped) is stored once. Thread safe (one connection, one mutex).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

struct sqlite3;

namespace clearcert::evaluator {

struct ResidualRow {
  std::int64_t id = 0;  // spool row id, set by the spool
  std::string fingerprint;
  std::string statistic;
  std::string vehicle;
  std::string planner;  // planner_fingerprint of the query
  std::string session;
  std::uint32_t window = 0;
  std::string site;
  std::uint32_t selected = 0;
  double plan_time = 0;
  double plan_time_margin = 0;           // m̂
  double realized_certified_margin = 0;  // h_c(τ, O*)
  double realized_distance = 0;          // d*(τ, O*)
  double residual = 0;                   // m̂ − h_c
};

class ResidualSpool {
 public:
  // Opens or creates the file; throws std::runtime_error when it cannot.
  explicit ResidualSpool(const std::filesystem::path& path);
  ~ResidualSpool();
  ResidualSpool(const ResidualSpool&) = delete;
  ResidualSpool& operator=(const ResidualSpool&) = delete;

  // Appends in one durable transaction; rows whose key is already spooled are skipped.
  // Returns how many were new.
  std::size_t append(std::span<const ResidualRow> rows);
  // Up to `limit` unshipped rows, oldest first.
  std::vector<ResidualRow> unshipped(std::size_t limit);
  void mark_shipped(std::span<const std::int64_t> ids);
  // Rows the calibration service refused as invalid (it never will accept them): kept for
  // inspection, never shipped again.
  void mark_rejected(std::span<const std::int64_t> ids);
  // Deletes the oldest shipped rows beyond the newest `keep`.
  void prune_shipped(std::size_t keep);

  std::size_t unshipped_count();
  // When the oldest unshipped row was spooled (Unix ms, the system clock); nullopt when none
  // is waiting or it was spooled by a version that did not record it.
  std::optional<std::int64_t> oldest_unshipped_spooled_at();
  std::size_t shipped_count();
  std::size_t rejected_count();

 private:
  void exec(const char* sql);
  bool has_column(const char* table, const char* column);
  void mark(std::span<const std::int64_t> ids, int state);
  std::size_t count(const char* sql);

  std::mutex mutex_;
  sqlite3* db_ = nullptr;
};

}  // namespace clearcert::evaluator
