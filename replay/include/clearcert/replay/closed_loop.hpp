// The closed-loop study (paper section VI-D and its extension; docs/closed-loop.md).
//
// Per session, the ego starts from the logged state of the vehicle the open-loop study draws at
// the session's first eligible slot and is then driven by a frozen policy: every
// `replan_seconds` a planning query is built from the simulated ego state and what is logged up
// to now (plan_query: proposals from the ego's state along its mission route, predictions from
// the agents' history), one candidate is selected, and the ego executes it until the next
// replanning through the tracking model (vehicle_model.hpp). Other agents replay their logs
// (non-reactive). Two policies run on every session, paired:
//   native       — the PDM-style native selector's choice;
//   intervention — the paper's rule on the gate statistic's m̂: keep the native choice when
//                  m̂ ≥ gate, else the best native score among m̂ ≥ gate, else keep native and
//                  record the violation (SelectorKind::kIntervention).
// The rollout's windows are its first ⌊rollout / replan⌋ replanning steps whose 4 s horizon
// stays inside the session; the ego keeps being driven for one more horizon so that every
// window has its executed future. The closed-loop certificate (docs/math.md, "Closed-loop
// certificate") scores window w of the intervention rollout by s_w = m̂_w − h_c(executed path
// over [t_w, t_w + horizon], logged agents), a session by the maximum over its eligible windows,
// and calibrates q̂ over sessions exactly as the open-loop study.
//
// Deterministic: sessions run in parallel over recordings and are gathered in path order;
// every random draw is seeded by (session id, replanning step).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "clearcert/replay/clearance_stats.hpp"
#include "clearcert/replay/closed_loop_case.hpp"
#include "clearcert/replay/config.hpp"
#include "clearcert/replay/data_source.hpp"
#include "clearcert/replay/study.hpp"
#include "clearcert/replay/vehicle_model.hpp"

namespace clearcert::replay {

// The replay's settings with the native selector's closed-loop rules on (native.hpp): a
// follower must not make the ego brake in front of it (at-fault collisions), and progress is
// measured along the route so that the ego does not weave between offsets.
inline ReplayConfig closed_loop_replay_defaults() {
  ReplayConfig c;
  c.scenario.native.at_fault_only = true;
  c.scenario.native.progress_along_route = true;
  return c;
}

// Limits that validate() enforces. A rollout lasts at most one session, and no recording the
// loader reads is longer (frame ids up to 99 999 at 10 Hz). A bootstrap of 10⁵ resamples puts
// its 95 % bounds within ≈ 0.1 % of their limit; past it a typo (1e11) only exhausts memory
// after the whole rollout.
inline constexpr double kMaxRolloutSeconds = 10'000;
inline constexpr std::size_t kMaxBootstrapResamples = 100'000;

struct ClosedLoopConfig {
  // Scenario, margin, certificate statistics, η, ρ, seed, threads.
  ReplayConfig replay = closed_loop_replay_defaults();
  double rollout_seconds = 15.0;  // a nuPlan scenario's length
  double replan_seconds = 0.1;    // a multiple of the recording's frame period
  TrackingModel tracking = TrackingModel::kKinematicBicycle;
  VehicleLimits vehicle{};
  Statistic gate_statistic{StatisticKind::kNominal, 1.0};  // the m̂ the intervention gates on
  double gate = 0.0;
  // Of every bootstrap over sessions (the diagnostic's paired differences, the rates over
  // windows), 1 000 to 100 000.
  std::size_t bootstrap_resamples = kDefaultBootstrapResamples;
};

// Throws InvalidArgument naming the setting ("closed_loop.<key>", or the replay's names).
void validate(const ClosedLoopConfig& config);

// The replay's JSON overrides (config.hpp) plus an object "closed_loop" with rollout_seconds,
// replan_seconds, tracking ("exact" / "kinematic_bicycle"), vehicle {...}, gate_statistic,
// gate, bootstrap_resamples. Unknown keys are errors.
ClosedLoopConfig load_closed_loop_config(const std::filesystem::path& file,
                                         const ClosedLoopConfig& base);

// The frozen rollout policy's identity: the replay planner's settings plus the rollout (length,
// replanning, tracking model and limits, gate statistic and gate, route and target-speed
// rules). The pipeline fingerprint of a certificate statistic combines it with the evaluator's
// settings (the statistic, α, μ and the intervention selector).
PlannerConfig closed_loop_planner_config(const ClosedLoopConfig& config);
std::string closed_loop_fingerprint(const ClosedLoopConfig& config, const Statistic& statistic);

// One replanning window of the intervention rollout.
struct LoopWindow {
  std::uint32_t index = 0;  // replanning step within the rollout
  std::int64_t frame = 0;
  double plan_time = 0;   // seconds since the recording's first frame
  bool eligible = false;  // another agent within eligibility.radius at plan time
  std::size_t native = 0;
  std::size_t selected = 0;
  bool fallback = false;      // no candidate passed the gate: native kept, violation recorded
  std::vector<double> m_hat;  // of the selected candidate, per certificate statistic
  double realized_hc = 0;     // h_c(executed path over the horizon, logged agents)
  double d_star = 0;          // d*(executed path over the horizon, logged agents)
  // d* to the closest agent at this frame in each rollout (+∞: no agent; NaN: that rollout had
  // ended, its route run out).
  double clearance_native = 0;
  double clearance_proposed = 0;
};

// The ego's executed motion under one policy.
struct Rollout {
  std::uint32_t windows = 0;      // replanning steps of the rollout proper
  std::vector<Pose> poses;        // every frame from the start, through the last window's horizon
  std::vector<double> stations;   // route station at every replanning step
  std::vector<double> clearance;  // d* to the closest agent per frame of the rollout, +∞ if none
  std::vector<std::int64_t> closest;  // that agent's id, −1 if none
  double progress = 0;  // route station at the end of the frames both policies drove, metres
  // The first overlap within those frames, if any, and whether the ego is to blame for it
  // (nuPlan's rule: the ego moves and the agent is not behind it). Agents replay their logs, so
  // an agent running into a slower ego from behind is a collision the log could not avoid.
  std::optional<std::size_t> collision_frame;
  bool collision_at_fault = false;
};

struct LoopSession {
  std::string session;
  std::string site;
  std::int64_t ego_id = 0;
  std::int64_t start_frame = 0;
  std::size_t compared_frames = 0;  // frames both policies drove: the diagnostic's
  double logged_progress = 0;       // the logged vehicle's own progress over those frames
  Rollout native, proposed;         // poses dropped after the analysis to bound memory
  std::vector<LoopWindow> windows;
  std::optional<ClearanceSummary> native_summary, proposed_summary;
};

struct ClosedLoopResult {
  DataSource data;
  std::vector<std::string> statistics;    // certificate statistics
  std::vector<std::string> fingerprints;  // closed_loop_fingerprint per statistic
  std::string planner_fingerprint;
  std::size_t recordings = 0;
  std::size_t threads = 0;  // worker threads that ran (--threads, at most one a queued session)
  std::size_t sessions_total = 0;
  std::size_t skipped_tracks = 0;  // dropped as malformed (skip_bad_tracks), and their rows
  std::size_t skipped_rows = 0;
  std::vector<LoopSession> sessions;  // rolled out, in path order
  // The diagnostic (the paper's Table "Safety clearance diagnostic").
  std::size_t windows = 0;
  Proportion retained;  // windows whose intervention choice is the native one
  RateInterval retained_interval;  // of retained's bounds: the session bootstrap (window_rate)
  std::size_t sessions_without_override = 0;
  std::size_t fallback_windows = 0;
  std::size_t collisions_native = 0, collisions_proposed = 0;  // sessions with d* < 0
  std::size_t at_fault_native = 0, at_fault_proposed = 0;      // of which the ego's fault
  double progress_native = 0, progress_proposed = 0;           // mean ratio to the logged progress
  std::size_t progress_sessions = 0;
  std::size_t clearance_sessions = 0;  // sessions with an agent at some frame
  struct Metric {
    std::string name;
    PairedDifference value;
  };
  std::vector<Metric> diagnostic;
  // The closed-loop certificate.
  std::vector<ResidualRow> rows;  // eligible window × statistic
  std::size_t eligible_windows = 0;
  Split split;
  std::vector<TableRow> certificate;
  std::vector<RepeatedSplits> repeated;
  std::vector<ClosedLoopCase> cases;
};

// Runs both policies on every session under data_dir; progress(done, total) after each
// recording. Throws InvalidArgument for an invalid config, TrackFileError for bad data.
ClosedLoopResult run_closed_loop(const std::filesystem::path& data_dir,
                                 const ClosedLoopConfig& config, const ProgressFn& progress = {});

// The rollouts of one session (both policies), or nullopt when it has no eligible slot or no
// window fits. Exposed for tests and the benchmark.
std::optional<LoopSession> roll_out_session(const Recording& recording, const Session& session,
                                            const ClosedLoopConfig& config);

}  // namespace clearcert::replay
