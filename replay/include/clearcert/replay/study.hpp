// The replay study of the paper's section V on recorded traffic (DESIGN.md, last section).
//
// Per window: one candidate_margins call shared by every statistic, then per statistic its own
// fixed pipeline (own fingerprint): select_from_margins with the offline rule, realized_margins
// of the selected trajectory against every logged agent, the residual. Then a seeded,
// session-disjoint 50/50 split; q̂ per (statistic, η) from the calibration units
// (unit_scores + conformal_quantile), metrics on the test units (evaluate_certificates).
// Everything else — the per-site table, the disagreement with the native selector, ≥ 200
// random splits, the coverage curve — is derived from the same residual rows, so a report can
// be rebuilt from residuals.csv (or from rows that came over DDS/gRPC) alone.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "clearcert/conformal.hpp"
#include "clearcert/replay/clearance_stats.hpp"
#include "clearcert/replay/config.hpp"
#include "clearcert/replay/data_source.hpp"
#include "clearcert/replay/scenario.hpp"

namespace clearcert::replay {

// One window under one statistic: a row of residuals.csv.
struct ResidualRow {
  std::string session;
  std::string site;
  std::uint32_t window = 0;
  double plan_time = 0;
  std::string statistic;    // statistic_name(): "nominal", "cvar0.30", ...
  std::string fingerprint;  // pipeline_fingerprint(config, statistic)
  std::size_t selected = 0;
  std::optional<std::size_t> native;
  bool fallback = false;   // no candidate passed the gate
  double m_hat = 0;        // m̂ of the selected trajectory
  double realized_hc = 0;  // h_c(τ, O*)
  double d_star = 0;       // d*(τ, O*)
  double residual = 0;     // m̂ − h_c(τ, O*)
  std::string split;       // "calibration" / "test" (empty before the split)
  // Diagnostics: the logged agent that realizes h_c(τ, O*), and whether the predictor saw it.
  std::int64_t closest_agent = -1;
  bool closest_predicted = false;
  bool closest_present_at_plan = false;  // logged at t = 0
};

// The rows of one window, one per statistic of the config, in config order.
std::vector<ResidualRow> evaluate_window(const Window& window, const ReplayConfig& config);

// Seeded session-disjoint split: the ids, deduplicated and sorted, shuffled by a generator
// seeded with `seed`; the first ⌊n/2⌋ calibrate, the rest test. Same ids + seed ⇒ same split.
struct Split {
  std::vector<std::string> calibration;
  std::vector<std::string> test;
};
Split split_sessions(std::vector<std::string> ids, std::uint64_t seed);

// q̂ of one statistic from calibration rows (unit = session, score = max residual over its
// windows). +∞ when the rank does not exist.
double calibrate(std::span<const ResidualRow> calibration, const std::string& statistic,
                 double eta);
// Metrics of one statistic on test rows (unit = session).
CertificateMetrics test_metrics(std::span<const ResidualRow> test, const std::string& statistic,
                                double q_hat, double rho);

// The open-loop study's session bootstrap (clearcert::SessionBootstrap, session_rate.hpp): the
// default resamples, a seed derived from the study's.
SessionBootstrap session_bootstrap(const ReplayConfig& config);

// One line of Table I.
struct TableRow {
  std::string statistic;
  double eta = 0;
  double q_hat = 0;
  std::size_t n_calibration = 0;  // units
  std::size_t n_test = 0;         // units
  std::size_t test_windows = 0;
  // Coverage and unit false certification count test units, with Wilson intervals. The
  // certificate rate counts windows; its bounds are those of cert_rate_interval (window_rate:
  // Wilson's with one window per unit, otherwise over units).
  CertificateMetrics metrics;
  RateInterval cert_rate_interval;
};
std::vector<TableRow> table_one(std::span<const ResidualRow> calibration,
                                std::span<const ResidualRow> test,
                                std::span<const std::string> statistics,
                                std::span<const double> etas, double rho,
                                const SessionBootstrap& bootstrap);
// Markdown: statistic × η, q̂, exact coverage, certificate rate, unit FC with 95 % intervals.
std::string format_table_one(std::span<const TableRow> rows);
// The same from raw rows, so a demo can print the identical table from rows it received.
std::string format_table_one(std::span<const ResidualRow> calibration,
                             std::span<const ResidualRow> test,
                             std::span<const std::string> statistics, std::span<const double> etas,
                             double rho, const SessionBootstrap& bootstrap);

struct SiteTable {
  std::string site;
  std::vector<TableRow> rows;  // each site calibrated and tested on its own sessions
};

struct Disagreement {
  std::string statistic;
  std::string site;  // empty = all sites
  Proportion rate;   // windows whose selected index differs from the native index
  RateInterval interval;  // of rate's bounds (window_rate)
};

struct RepeatedSplits {
  std::string statistic;
  double eta = 0;
  std::size_t splits = 0;
  double mean_coverage = 0;
  double sd_coverage = 0;
  double min_coverage = 0;
  double max_coverage = 0;
  double below_target = 0;  // share of splits with coverage < 1 − η
  double lower_bound = 0;   // 1 − η
  double upper_bound = 0;   // 1 − η + 1/(n + 1)
  double mean_q_hat = 0;
};

// config.repeated_splits seeded session-disjoint splits of `ids` (the units of `rows`): the
// coverage of each (statistic, η) against [1 − η, 1 − η + 1/(n + 1)].
std::vector<RepeatedSplits> repeated_splits(std::span<const ResidualRow> rows,
                                            std::span<const std::string> statistics,
                                            std::span<const std::string> ids,
                                            const ReplayConfig& config);

struct CurvePoint {
  std::string statistic;
  double eta = 0;
  double q_hat = 0;
  Proportion coverage;
};

// Who realizes the clearance in the windows whose residual exceeds q̂ (all sessions, q̂ of the
// primary calibration split): a diagnostic of what the predictor cannot absorb.
struct TailAttribution {
  std::string statistic;
  double eta = 0;
  std::size_t windows = 0;         // residual > q̂
  std::size_t unpredicted = 0;     // closest agent not among the predicted agents
  std::size_t absent_at_plan = 0;  // closest agent not logged at t = 0 (entered later)
};

struct StudyResult {
  DataSource data;                // recorded or simulated (said in every output)
  std::vector<ResidualRow> rows;  // every window × statistic, split filled in
  std::vector<std::string> statistics;
  std::vector<std::string> fingerprints;  // per statistic
  std::size_t recordings = 0;
  std::size_t threads = 0;            // worker threads that ran (--threads, at most one a file)
  std::size_t sessions_total = 0;     // complete 30 s segments, or recordings (per-recording)
  std::size_t sessions_eligible = 0;  // with ≥ 1 eligible window
  std::size_t windows = 0;
  std::size_t skipped_tracks = 0;
  std::size_t skipped_rows = 0;
  MapMode maps = MapMode::kOff;                      // the planner that ran (resolved)
  std::map<std::string, std::size_t> route_sources;  // windows per RouteSource (maps on)
  Split split;
  std::vector<TableRow> table;
  std::vector<SiteTable> sites;
  std::vector<Disagreement> disagreement;
  std::vector<RepeatedSplits> repeated;
  std::vector<CurvePoint> curve;
  std::vector<TailAttribution> tail;
};

// Everything after the residual rows: split, Table I, sites, disagreement, repeated splits,
// curve. `rows` must hold one row per (window, statistic).
void analyse(StudyResult& result, const ReplayConfig& config);

// Wall time per stage, summed over threads (for bench/replay).
struct StageTimes {
  double load = 0, scenario = 0, margins = 0, selection = 0, realized = 0;
};

// Runs the study on every track file under data_dir with config.threads workers (recordings
// in parallel; results are gathered in path order, so the output does not depend on the
// thread count). `progress(done, total)` is called after each recording. The map mode is
// resolved first (resolve_maps): pass the same resolved config to write_outputs.
using ProgressFn = std::function<void(std::size_t done, std::size_t total)>;
StudyResult run_study(const std::filesystem::path& data_dir, const ReplayConfig& config,
                      const ProgressFn& progress = {}, StageTimes* times = nullptr);

}  // namespace clearcert::replay
