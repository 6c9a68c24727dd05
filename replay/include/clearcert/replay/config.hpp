// Every setting of the replay study, with the defaults docs/replay.md states and justifies.
//
// ScenarioConfig holds what builds a planning query (sessions, eligibility, proposals,
// predictor); ReplayConfig adds the margin, the selector and the calibration protocol. All of
// them except the protocol (seed, η, ρ, splits) change what is selected or what m̂ is, so they
// enter the pipeline fingerprint: the scenario through planner_config() (the planner's
// identity, which the replay planner sends in every query), the margin, selector and statistic
// through evaluation_settings() (what the evaluator combines it with).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "clearcert/fingerprint.hpp"
#include "clearcert/replay/native.hpp"
#include "clearcert/replay/sessions.hpp"
#include "clearcert/risk.hpp"
#include "clearcert/selection.hpp"
#include "clearcert/trajectory.hpp"

namespace clearcert::replay {

// Eligibility of a (plan time, ego) pair; reads only the past and the ego's own route.
struct EligibilityConfig {
  double radius = 20.0;        // ≥ 1 other agent with centre within this distance at t = 0
  double min_ego_speed = 1.0;  // m/s at t = 0: a parked vehicle is no planning ego
};

// PDM-Closed-style proposals: lateral offsets × IDM speed targets (fractions of a target speed).
struct ProposalConfig {
  std::vector<double> lateral_offsets{-1.0, 0.0, 1.0};
  std::vector<double> speed_fractions{0.2, 0.4, 0.6, 0.8, 1.0};
  double min_target_speed = 5.0;     // m/s; target = max(this, ego's logged speeds on its route)
  double offset_ramp_seconds = 2.0;  // the lateral offset blends in smoothly over this time
  double idm_headway = 1.5;          // s
  double idm_min_gap = 1.0;          // m
  double idm_a_max = 1.5;            // m/s²
  double idm_b = 3.0;                // m/s² (comfortable deceleration)
  double idm_exponent = 4.0;
  double max_deceleration = 8.0;       // m/s², physical limit on the IDM command
  double leader_lateral_margin = 0.5;  // m beyond half widths: an agent in the ego's corridor
  std::size_t steps = 41;
  double step_seconds = 0.1;
};

// Limits that validate() enforces: beyond them one window's futures alone take gigabytes.
inline constexpr std::size_t kMaxSamples = 4096;
inline constexpr std::size_t kMaxPredictedAgents = 256;
// 50 times the default: past it the validity table only takes longer (a typo such as
// --splits 1e9 would run for days).
inline constexpr std::size_t kMaxRepeatedSplits = 10'000;

// The predictor: nominal constant velocity plus N joint samples from a mode mixture with
// noise on acceleration and yaw rate (docs/replay.md states the model).
struct PredictorConfig {
  std::size_t max_agents = 12;
  std::size_t samples = 64;
  // Mode weights (normalised by their sum).
  double w_constant_velocity = 0.40;  // keep speed and heading
  double w_history_trend = 0.30;      // continue the acceleration and yaw rate of the last 1 s
  double w_brake = 0.15;              // decelerate at U(brake_min, brake_max)
  double w_turn = 0.15;               // turn left or right at U(turn_min, turn_max) rad/s
  double brake_min = 1.0, brake_max = 4.0;  // m/s²: comfortable to firm braking
  double turn_min = 0.1, turn_max = 0.4;    // rad/s: a 90° turn in 4–15 s
  // Noise, derived in docs/replay.md from a 4 s spread of ≈ 1.5 m along track and ≈ 0.15 rad
  // in heading beyond the modes.
  double accel_jerk_sigma = 0.2;         // m/s³/√s: acceleration random walk
  double yaw_accel_sigma = 0.03;         // rad/s²/√s: yaw-rate random walk
  double initial_accel_sigma = 0.2;      // m/s²
  double initial_yaw_rate_sigma = 0.02;  // rad/s
  double max_speed = 25.0;               // m/s cap on sampled speeds
};

// The map-aware planner (docs/replay.md, "Maps"): kOff is the map-less pipeline (the ego's logged
// path and fastest logged speed), kOn the lanelet route to the goal at the speed limit with the
// drivable-area gate, kAuto chooses kOn when every site has a map (resolve_maps, map_pipeline.hpp).
enum class MapMode { kOff, kOn, kAuto };
struct MapConfig {
  MapMode mode = MapMode::kOff;
  std::filesystem::path dir;         // --maps DIR; empty: beside the data (map_lookup.hpp)
  double lane_change_cost = 10.0;    // m, route search
  double lane_change_length = 10.0;  // m along the target lane over which the route moves over
  double route_length = 150.0;       // m of centre line ahead of the ego (at least)
};

struct ScenarioConfig {
  SessionConfig sessions{};
  MapConfig maps{};
  EligibilityConfig eligibility{};
  ProposalConfig proposals{};
  PredictorConfig predictor{};
  NativeConfig native{};
};

struct ReplayConfig {
  ScenarioConfig scenario{};
  MarginParams margin{};      // α = 10, μ = 0
  SelectorConfig selector{};  // the paper's offline rule, gate 0
  std::vector<Statistic> statistics{
      {StatisticKind::kNominal, 1.0}, {StatisticKind::kCvar, 0.30}, {StatisticKind::kCvar, 0.10}};
  std::vector<double> etas{0.10, 0.05};
  double rho = 0.0;
  std::uint64_t seed = 1;  // the calibration/test split
  std::size_t repeated_splits = 200;
  std::vector<double> curve_etas{0.50, 0.45, 0.40, 0.35, 0.30, 0.25, 0.20, 0.15, 0.10, 0.05};
  bool skip_bad_tracks = false;
  std::size_t threads = 0;  // 0 = hardware concurrency
};

// Throws InvalidArgument naming the offending setting.
void validate(const ReplayConfig& config);

// Reads a JSON file of overrides (same names as the fields, nested by struct: {"scenario":
// {"predictor": {"samples": 32}}, "etas": [0.1]}); unknown keys are errors. Throws
// InvalidArgument ("config.<key>", reason).
ReplayConfig load_config(const std::filesystem::path& file, const ReplayConfig& base);

// The planner's part of the fingerprint: proposals, predictor, native selector, eligibility.
PlannerConfig planner_config(const ReplayConfig& config);
// The evaluator's part for one statistic: α, μ, selector.
EvaluationSettings evaluation_settings(const ReplayConfig& config, const Statistic& statistic);
// pipeline_fingerprint(planner_fingerprint(planner_config(config)), evaluation_settings(...)):
// what an evaluator computes for a query of the replay planner with the same settings.
std::string pipeline_fingerprint(const ReplayConfig& config, const Statistic& statistic);

}  // namespace clearcert::replay
