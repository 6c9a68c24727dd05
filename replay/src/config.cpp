#include "clearcert/replay/config.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "clearcert/conformal.hpp"
#include "clearcert/error.hpp"
#include "clearcert/geometry.hpp"
#include "clearcert/replay/map_pipeline.hpp"
#include "config_reader.hpp"
#include "format.hpp"

namespace clearcert::replay {
namespace {

std::string list(const std::vector<double>& values) {
  std::string out;
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i) out += ',';
    out += format::shortest(values[i]);
  }
  return out;
}

std::string indexed(const char* name, std::size_t i) {
  return std::string(name) + "[" + std::to_string(i) + "]";
}

}  // namespace

void validate(const ReplayConfig& c) {
  const auto& s = c.scenario;
  require(s.sessions.session_seconds > 0, "scenario.sessions.session_seconds", "must be positive");
  require(s.sessions.history_seconds >= 0, "scenario.sessions.history_seconds",
          "must be non-negative");
  require(s.sessions.slot_seconds > 0, "scenario.sessions.slot_seconds", "must be positive");
  require(s.sessions.horizon_seconds > 0, "scenario.sessions.horizon_seconds", "must be positive");
  // A per-recording session has no set length: a short one merely has no slot.
  if (s.sessions.mode == SessionMode::kFixedLength) {
    require(s.sessions.history_seconds + s.sessions.horizon_seconds < s.sessions.session_seconds,
            "scenario.sessions.session_seconds", "must exceed history + horizon");
  }
  require(s.eligibility.radius > 0, "scenario.eligibility.radius", "must be positive");
  require(s.maps.lane_change_cost >= 0 && std::isfinite(s.maps.lane_change_cost),
          "scenario.maps.lane_change_cost", "must be finite and non-negative");
  require(s.maps.lane_change_length >= 0 && std::isfinite(s.maps.lane_change_length),
          "scenario.maps.lane_change_length", "must be finite and non-negative");
  require(s.maps.route_length > 0 && std::isfinite(s.maps.route_length),
          "scenario.maps.route_length", "must be positive and finite");
  require(s.eligibility.min_ego_speed >= 0, "scenario.eligibility.min_ego_speed",
          "must be non-negative");
  const auto& p = s.proposals;
  require(!p.lateral_offsets.empty(), "scenario.proposals.lateral_offsets", "must not be empty");
  require(!p.speed_fractions.empty(), "scenario.proposals.speed_fractions", "must not be empty");
  for (double f : p.speed_fractions) {
    require(f > 0 && std::isfinite(f), "scenario.proposals.speed_fractions", "must be positive");
  }
  for (double o : p.lateral_offsets) {
    require(std::isfinite(o), "scenario.proposals.lateral_offsets", "must be finite");
  }
  require(p.step_seconds == 0.1, "scenario.proposals.step_seconds",
          "must equal the recordings' frame period, 0.1 s");
  require(std::abs((p.steps - 1) * p.step_seconds - s.sessions.horizon_seconds) < 1e-9,
          "scenario.proposals.steps", "must equal horizon_seconds / step_seconds + 1");
  require(p.min_target_speed > 0, "scenario.proposals.min_target_speed", "must be positive");
  require(p.offset_ramp_seconds > 0, "scenario.proposals.offset_ramp_seconds", "must be positive");
  require(p.idm_headway >= 0 && p.idm_min_gap >= 0, "scenario.proposals.idm_headway",
          "headway and minimum gap must be non-negative");
  require(p.idm_a_max > 0 && p.idm_b > 0 && p.max_deceleration > 0, "scenario.proposals.idm_a_max",
          "a_max, b and max_deceleration must be positive");
  const auto& pr = s.predictor;
  // Upper limits: a window holds (1 + samples) × max_agents × steps poses, so a typo such as
  // --samples 100000000 must be an error naming the setting, not an allocation failure.
  require(pr.max_agents >= 1, "scenario.predictor.max_agents", "must be at least 1");
  require(pr.max_agents <= kMaxPredictedAgents, "scenario.predictor.max_agents",
          "must be at most " + std::to_string(kMaxPredictedAgents));
  require(pr.samples >= 1, "scenario.predictor.samples", "must be at least 1");
  require(pr.samples <= kMaxSamples, "scenario.predictor.samples",
          "must be at most " + std::to_string(kMaxSamples));
  require(pr.w_constant_velocity >= 0 && pr.w_history_trend >= 0 && pr.w_brake >= 0 &&
              pr.w_turn >= 0 &&
              pr.w_constant_velocity + pr.w_history_trend + pr.w_brake + pr.w_turn > 0,
          "scenario.predictor.w_*", "mode weights must be non-negative with a positive sum");
  require(pr.brake_min <= pr.brake_max && pr.turn_min <= pr.turn_max,
          "scenario.predictor.brake_min", "ranges must have min ≤ max");
  validate_at("margin.padding_", "padding.", [&] { validate_padding(c.margin.padding); });
  validate_at("margin.alpha", "alpha", [&] { validate_alpha(c.margin.alpha); });
  validate(c.selector);
  require(!c.statistics.empty(), "statistics", "must not be empty");
  for (std::size_t i = 0; i < c.statistics.size(); ++i) {
    validate_at(indexed("statistics", i), "statistic", [&] { validate(c.statistics[i]); });
  }
  require(!c.etas.empty(), "etas", "must not be empty");
  for (std::size_t i = 0; i < c.etas.size(); ++i) {
    validate_at(indexed("etas", i), "eta", [&] { validate_eta(c.etas[i]); });
  }
  for (std::size_t i = 0; i < c.curve_etas.size(); ++i) {
    validate_at(indexed("curve_etas", i), "eta", [&] { validate_eta(c.curve_etas[i]); });
  }
  require(c.rho >= 0 && std::isfinite(c.rho), "rho", "must be finite and non-negative");
  require(c.repeated_splits <= kMaxRepeatedSplits, "repeated_splits",
          "must be at most " + std::to_string(kMaxRepeatedSplits));
}

nlohmann::json read_json_file(const std::filesystem::path& file) {
  std::ifstream in(file);
  require(in.good(), "config", std::string("cannot open ") + file.string());
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw InvalidArgument("config", file.string() + " is not valid JSON: " + e.what());
  }
}

ReplayConfig load_config(const std::filesystem::path& file, const ReplayConfig& base) {
  return read_replay_config(read_json_file(file), base, {});
}

ReplayConfig read_replay_config(const nlohmann::json& j, const ReplayConfig& base,
                                std::initializer_list<const char*> other_keys) {
  ReplayConfig c = base;
  auto& s = c.scenario;
  Reader root(j, "");
  for (const char* k : other_keys) root.known(k);
  root.object("scenario",
              [&](Reader r) {
                r.object("sessions",
                         [&](Reader x) {
                           std::string mode = session_mode_name(s.sessions.mode);
                           x.field("mode", mode)
                               .field("session_seconds", s.sessions.session_seconds)
                               .field("history_seconds", s.sessions.history_seconds)
                               .field("horizon_seconds", s.sessions.horizon_seconds)
                               .field("slot_seconds", s.sessions.slot_seconds)
                               .field("every_second", s.sessions.every_second)
                               .done();
                           const auto parsed = parse_session_mode(mode);
                           require(parsed.has_value(), x.key("mode"),
                                   "must be \"fixed\" or \"per-recording\", got \"" + mode + "\"");
                           s.sessions.mode = *parsed;
                         })
                    .object("eligibility",
                            [&](Reader x) {
                              x.field("radius", s.eligibility.radius)
                                  .field("min_ego_speed", s.eligibility.min_ego_speed)
                                  .done();
                            })
                    .object("proposals",
                            [&](Reader x) {
                              auto& p = s.proposals;
                              x.field("lateral_offsets", p.lateral_offsets)
                                  .field("speed_fractions", p.speed_fractions)
                                  .field("min_target_speed", p.min_target_speed)
                                  .field("offset_ramp_seconds", p.offset_ramp_seconds)
                                  .field("idm_headway", p.idm_headway)
                                  .field("idm_min_gap", p.idm_min_gap)
                                  .field("idm_a_max", p.idm_a_max)
                                  .field("idm_b", p.idm_b)
                                  .field("idm_exponent", p.idm_exponent)
                                  .field("max_deceleration", p.max_deceleration)
                                  .field("leader_lateral_margin", p.leader_lateral_margin)
                                  .field("steps", p.steps)
                                  .field("step_seconds", p.step_seconds)
                                  .done();
                            })
                    .object("maps",
                            [&](Reader x) {
                              std::string mode = map_mode_name(s.maps.mode);
                              x.field("mode", mode)
                                  .field("lane_change_cost", s.maps.lane_change_cost)
                                  .field("lane_change_length", s.maps.lane_change_length)
                                  .field("route_length", s.maps.route_length)
                                  .done();
                              const auto parsed = parse_map_mode(mode);
                              require(parsed.has_value(), x.key("mode"),
                                      "must be \"on\", \"off\" or \"auto\", got \"" + mode + "\"");
                              s.maps.mode = *parsed;
                            })
                    .object("predictor",
                            [&](Reader x) {
                              auto& p = s.predictor;
                              x.field("max_agents", p.max_agents)
                                  .field("samples", p.samples)
                                  .field("w_constant_velocity", p.w_constant_velocity)
                                  .field("w_history_trend", p.w_history_trend)
                                  .field("w_brake", p.w_brake)
                                  .field("w_turn", p.w_turn)
                                  .field("brake_min", p.brake_min)
                                  .field("brake_max", p.brake_max)
                                  .field("turn_min", p.turn_min)
                                  .field("turn_max", p.turn_max)
                                  .field("accel_jerk_sigma", p.accel_jerk_sigma)
                                  .field("yaw_accel_sigma", p.yaw_accel_sigma)
                                  .field("initial_accel_sigma", p.initial_accel_sigma)
                                  .field("initial_yaw_rate_sigma", p.initial_yaw_rate_sigma)
                                  .field("max_speed", p.max_speed)
                                  .done();
                            })
                    .done();
              })
      .object("margin",
              [&](Reader x) {
                x.field("alpha", c.margin.alpha)
                    .field("padding_longitudinal", c.margin.padding.longitudinal)
                    .field("padding_lateral", c.margin.padding.lateral)
                    .done();
              })
      .object("selector",
              [&](Reader x) {
                std::string kind = selector_name(c.selector.kind);
                x.field("kind", kind)
                    .field("gate", c.selector.gate)
                    .field("progress_tolerance", c.selector.progress_tolerance)
                    .done();
                c.selector.kind = parse_selector(kind);
              })
      .field("etas", c.etas)
      .field("rho", c.rho)
      .field("seed", c.seed)
      .field("repeated_splits", c.repeated_splits)
      .field("curve_etas", c.curve_etas)
      .field("skip_bad_tracks", c.skip_bad_tracks)
      .field("threads", c.threads);
  // Statistics are names ("nominal", "cvar0.30"), parsed by the core.
  if (j.contains("statistics")) read_statistics(j["statistics"], c.statistics, "config.statistics");
  root.known("statistics");
  root.done();
  validate(c);
  return c;
}

PlannerConfig planner_config(const ReplayConfig& c) {
  const auto& s = c.scenario;
  const auto& p = s.proposals;
  const auto& pr = s.predictor;
  PlannerConfig out;
  std::ostringstream gen;
  gen << "pdm_closed_idm/v1:offsets=" << list(p.lateral_offsets)
      << ";speeds=" << list(p.speed_fractions)
      << ";min_target=" << format::shortest(p.min_target_speed)
      << ";ramp=" << format::shortest(p.offset_ramp_seconds)
      << ";headway=" << format::shortest(p.idm_headway)
      << ";min_gap=" << format::shortest(p.idm_min_gap)
      << ";a_max=" << format::shortest(p.idm_a_max) << ";b=" << format::shortest(p.idm_b)
      << ";delta=" << format::shortest(p.idm_exponent)
      << ";max_decel=" << format::shortest(p.max_deceleration)
      << ";leader_margin=" << format::shortest(p.leader_lateral_margin);
  if (s.maps.mode == MapMode::kOn) {
    gen << ";route=lanelet_goal/v1:lane_change_cost=" << format::shortest(s.maps.lane_change_cost)
        << ",lane_change_length=" << format::shortest(s.maps.lane_change_length)
        << ",length=" << format::shortest(s.maps.route_length) << ";target=speed_limit";
  }
  out.proposal_generator = gen.str();
  std::ostringstream pred;
  pred << "constant_velocity+maneuver_modes/v2:cv=" << format::shortest(pr.w_constant_velocity)
       << ";trend=" << format::shortest(pr.w_history_trend)
       << ";brake=" << format::shortest(pr.w_brake) << "[" << format::shortest(pr.brake_min) << ","
       << format::shortest(pr.brake_max) << "];turn=" << format::shortest(pr.w_turn) << "["
       << format::shortest(pr.turn_min) << "," << format::shortest(pr.turn_max)
       << "];jerk=" << format::shortest(pr.accel_jerk_sigma)
       << ";yaw_accel=" << format::shortest(pr.yaw_accel_sigma)
       << ";a0=" << format::shortest(pr.initial_accel_sigma)
       << ";w0=" << format::shortest(pr.initial_yaw_rate_sigma)
       << ";v_max=" << format::shortest(pr.max_speed)
       << ";history=" << format::shortest(s.sessions.history_seconds)
       << ";seed=fnv1a(session)+slot";
  if (s.maps.mode == MapMode::kOn) pred << ";turn=lane_following/v1:settle=2";
  out.predictor = pred.str();
  out.sample_count = pr.samples;
  // The closed loop's rules are written only when on, so the open-loop fingerprints stay those
  // computed before it existed.
  out.native_selector = "pdm_style/v1";
  if (s.native.at_fault_only) out.native_selector += "+at_fault_collisions";
  if (s.native.progress_along_route) out.native_selector += "+route_progress";
  require(s.maps.mode != MapMode::kAuto, "scenario.maps.mode",
          "must be resolved to on or off (resolve_maps) before the fingerprint");
  if (s.maps.mode == MapMode::kOn) out.native_selector += "+drivable_area";
  std::ostringstream elig;
  elig << "logged_vehicle_ego/v1:radius=" << format::shortest(s.eligibility.radius)
       << ";min_ego_speed=" << format::shortest(s.eligibility.min_ego_speed);
  // The mode decides which windows exist. It is written only when not the default, so every
  // fixed-length fingerprint is the one computed before the mode existed; a per-recording
  // session has no length, so session_seconds (ignored there) is left out.
  const bool per_recording = s.sessions.mode == SessionMode::kPerRecording;
  if (!per_recording) elig << ";session=" << format::shortest(s.sessions.session_seconds);
  elig << ";slot=" << format::shortest(s.sessions.slot_seconds)
       << ";windows=" << (s.sessions.every_second ? "every_slot" : "first_slot");
  if (per_recording) elig << ";sessions=per_recording";
  out.eligibility = elig.str();
  out.horizon_steps = p.steps;
  out.step_seconds = p.step_seconds;
  out.extra["max_agents"] = std::to_string(pr.max_agents);
  return out;
}

EvaluationSettings evaluation_settings(const ReplayConfig& config, const Statistic& statistic) {
  return EvaluationSettings{statistic, config.margin, config.selector};
}

std::string pipeline_fingerprint(const ReplayConfig& config, const Statistic& statistic) {
  return clearcert::pipeline_fingerprint(planner_fingerprint(planner_config(config)),
                                         evaluation_settings(config, statistic));
}

}  // namespace clearcert::replay
