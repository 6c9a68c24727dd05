#include "clearcert/replay/closed_loop.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "clearcert/error.hpp"
#include "clearcert/evaluation.hpp"
#include "clearcert/geometry.hpp"
#include "clearcert/replay/mission_route.hpp"
#include "clearcert/replay/scenario.hpp"
#include "clearcert/rng.hpp"
#include "config_reader.hpp"
#include "format.hpp"
#include "workers.hpp"

namespace clearcert::replay {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// The ego is localized within this much of its previous station behind it; ahead, within what
// it can drive in one replanning interval and a margin.
constexpr double kLocalizeBack = 5.0;
constexpr double kLocalizeAheadMargin = 10.0;
// The proposals see the route this far ahead (or farther: what the horizon covers at the larger
// of the target and current speed, with a fifth to spare).
constexpr double kMinPathAhead = 50.0;

double speed_of(const TrackState& s) { return std::hypot(s.vx, s.vy); }

std::int64_t frames_in(double seconds, const Recording& rec) {
  return static_cast<std::int64_t>(std::llround(seconds / rec.frame_seconds));
}

// The ego's speed target: as in the open-loop study, the logged vehicle's largest speed over one
// horizon of its log (the log stands in for the speed limit until issue 13 brings the map) —
// counted from the logged state where the ego now is on the route, not from the same time, so
// an ego running ahead of or behind the log still reads the speeds of the road it is on. Past
// the end of the log, its last logged speed.
class SpeedTarget {
 public:
  SpeedTarget(std::span<const TrackState> logged, std::size_t steps, double floor)
      : logged_(logged), steps_(steps), floor_(floor) {
    station_.push_back(0.0);
    for (std::size_t i = 1; i < logged.size(); ++i) {
      station_.push_back(station_.back() + std::hypot(logged[i].pose.x - logged[i - 1].pose.x,
                                                      logged[i].pose.y - logged[i - 1].pose.y));
    }
  }
  double at(double station) const {
    const auto it = std::upper_bound(station_.begin(), station_.end(), station);
    const std::size_t i =
        it == station_.begin() ? 0 : static_cast<std::size_t>(it - station_.begin()) - 1;
    double v = floor_;
    for (std::size_t k = i; k < logged_.size() && k < i + steps_; ++k) {
      v = std::max(v, speed_of(logged_[k]));
    }
    return v;
  }
  // The logged vehicle's own progress through `frame`.
  double logged_station(std::int64_t frame) const {
    double s = 0;
    for (std::size_t i = 0; i < logged_.size() && logged_[i].frame <= frame; ++i) s = station_[i];
    return s;
  }

 private:
  std::span<const TrackState> logged_;
  std::vector<double> station_;
  std::size_t steps_;
  double floor_;
};

// Another agent's centre within `radius` of the ego at `frame`: the open-loop eligibility rule
// applied to the simulated ego.
bool eligible_at(const Recording& rec, std::int64_t ego_id, std::int64_t frame, const Pose& ego,
                 double radius) {
  for (const std::uint32_t idx : rec.present(frame)) {
    if (rec.tracks[idx].id == ego_id) continue;
    const Pose& o = rec.tracks[idx].at_frame(frame)->pose;
    if (std::hypot(o.x - ego.x, o.y - ego.y) <= radius) return true;
  }
  return false;
}

enum class Policy { kNative, kIntervention };

// What one session's rollouts share.
struct RolloutPlan {
  const Recording* rec;
  const Session* session;
  const ClosedLoopConfig* config;
  const Track* ego;
  std::int64_t start = 0;   // plan frame of the first window
  std::size_t steps = 0;    // K, the horizon's poses
  std::int64_t replan = 1;  // frames between replanning steps
  std::uint32_t windows = 0;
  std::size_t frames = 0;  // executed frames: (windows − 1) · replan + steps
  std::uint64_t seed = 0;
};

Rollout drive(const RolloutPlan& plan, const MissionRoute& route, const SpeedTarget& speeds,
              Policy policy, std::vector<LoopWindow>* windows) {
  const ClosedLoopConfig& config = *plan.config;
  const ReplayConfig& rc = config.replay;
  ScenarioConfig scenario = rc.scenario;
  // The native selector reads the nominal prediction only; samples are for the margins.
  if (policy == Policy::kNative) scenario.predictor.samples = 0;
  const double dt = plan.rec->frame_seconds;
  const double horizon = rc.scenario.sessions.horizon_seconds;
  const Box& box = plan.ego->box;
  const TrackState& first = *plan.ego->at_frame(plan.start);
  VehicleState state{first.pose, speed_of(first), 0.0};
  const EvaluationSettings gate_settings{
      config.gate_statistic, rc.margin,
      SelectorConfig{SelectorKind::kIntervention, config.gate, rc.selector.progress_tolerance}};
  const auto n = static_cast<std::size_t>(plan.replan);

  Rollout out;
  out.poses.reserve(plan.frames);
  out.poses.push_back(state.pose);
  double station = 0;
  bool ended = false;
  for (std::uint32_t step = 0;; ++step) {
    const std::size_t at = out.poses.size() - 1;  // frame index of this replanning
    const std::int64_t frame = plan.start + static_cast<std::int64_t>(at);
    const auto loc = route.localize({state.pose.x, state.pose.y}, station, kLocalizeBack,
                                    state.speed * config.replan_seconds + kLocalizeAheadMargin);
    station = loc.station;
    out.stations.push_back(station);
    // The rollout proper lasts while windows are left and the mission route still covers the
    // horizon at the ego's speed (as the open-loop eligibility asks of the logged route); past
    // its end the ego would drive off the recorded area, where agents enter the log. After it,
    // the ego is driven on until the last window's horizon has been executed.
    if (!ended && step < plan.windows && station + state.speed * horizon <= route.length()) {
      out.windows = step + 1;
    } else {
      ended = true;
    }
    const std::size_t total = out.windows == 0 ? 1 : (out.windows - 1) * n + plan.steps;
    if (ended && out.poses.size() >= total) break;

    const double v_target = speeds.at(station);
    const double reach = 1.2 * horizon * std::max(v_target, state.speed);
    const ReferencePath path(route.ahead(station, std::max(kMinPathAhead, reach)),
                             route.final_heading());
    const double lateral_rate = state.speed * std::sin(state.pose.yaw - path.at(0).heading);
    const PlanState ps{
        frame, plan.ego->id, {state.pose, state.speed, box, loc.lateral, lateral_rate}};
    const QueryScenario q =
        plan_query(*plan.rec, ps, path, v_target, scenario, mix_seed(plan.seed, step));
    std::size_t selected = *q.native_index;
    if (policy == Policy::kIntervention) {
      const PlanningProblem problem = q.problem();
      const CandidateMargins margins = candidate_margins(problem, rc.margin);
      const QueryEvaluation e = select_from_margins(problem, margins, gate_settings);
      selected = e.selection.index;
      if (!ended) {
        LoopWindow w;
        w.index = step;
        w.frame = frame;
        w.plan_time = q.plan_time;
        w.eligible =
            eligible_at(*plan.rec, plan.ego->id, frame, state.pose, rc.scenario.eligibility.radius);
        w.native = *q.native_index;
        w.selected = selected;
        w.fallback = e.selection.fallback;
        for (const Statistic& st : rc.statistics) {
          w.m_hat.push_back(plan_time_margins(margins, st)[selected]);
        }
        windows->push_back(std::move(w));
      }
    }
    const auto executed = std::span<const Pose>(q.candidates).subspan(selected * q.steps, q.steps);
    for (std::size_t j = 0; j < n && (!ended || out.poses.size() < total); ++j) {
      state =
          execute_plan(state, executed.subspan(j), dt, dt, box, config.tracking, config.vehicle);
      out.poses.push_back(state.pose);
    }
  }
  return out;
}

// d* of the executed ego to its closest logged agent at every frame of the rollout proper.
void measure_clearance(const RolloutPlan& plan, Rollout& r) {
  const std::size_t n = r.windows * static_cast<std::size_t>(plan.replan) + 1;
  r.clearance.assign(n, kInf);
  r.closest.assign(n, -1);
  for (std::size_t i = 0; i < n && i < r.poses.size(); ++i) {
    const std::int64_t frame = plan.start + static_cast<std::int64_t>(i);
    for (const std::uint32_t idx : plan.rec->present(frame)) {
      const Track& t = plan.rec->tracks[idx];
      if (t.id == plan.ego->id) continue;
      const double d = signed_distance(r.poses[i], plan.ego->box, t.at_frame(frame)->pose, t.box);
      if (d < r.clearance[i]) {
        r.clearance[i] = d;
        r.closest[i] = t.id;
      }
    }
  }
}

// The first overlap among the first `frames` frames, and who is to blame for it.
void classify_collision(const RolloutPlan& plan, std::size_t frames, Rollout& r) {
  for (std::size_t i = 0; i < frames; ++i) {
    if (!(r.clearance[i] < 0)) continue;
    r.collision_frame = i;
    const std::int64_t frame = plan.start + static_cast<std::int64_t>(i);
    const Pose& agent = plan.rec->find(r.closest[i])->at_frame(frame)->pose;
    const Pose& ego = r.poses[i];
    const Pose& next = r.poses[std::min(i + 1, r.poses.size() - 1)];
    const double speed = std::hypot(next.x - ego.x, next.y - ego.y) / plan.rec->frame_seconds;
    const double ahead =
        (agent.x - ego.x) * std::cos(ego.yaw) + (agent.y - ego.y) * std::sin(ego.yaw);
    r.collision_at_fault = speed >= 0.1 && ahead >= 0;
    return;
  }
}

// The realized side of every window: the executed path over its horizon against the logged
// agents. A window with no logged agent in its horizon keeps +∞ (it is never eligible: an
// eligible window has an agent at plan time).
void realize(const RolloutPlan& plan, const Rollout& proposed, const Rollout& native,
             std::vector<LoopWindow>& windows) {
  const MarginParams& margin = plan.config->replay.margin;
  for (LoopWindow& w : windows) {
    const std::size_t at = static_cast<std::size_t>(w.frame - plan.start);
    // NaN where that rollout had already ended (its route ran out first).
    const auto at_frame = [at](const Rollout& r) {
      return at < r.clearance.size() ? r.clearance[at] : std::numeric_limits<double>::quiet_NaN();
    };
    w.clearance_native = at_frame(native);
    w.clearance_proposed = at_frame(proposed);
    w.realized_hc = w.d_star = kInf;
    const OutcomeScenario o = logged_outcome(*plan.rec, plan.ego->id, w.frame, plan.steps);
    if (o.agent_ids.empty()) continue;
    const auto path = std::span<const Pose>(proposed.poses).subspan(at, plan.steps);
    const double m_hat = w.m_hat.empty() ? 0.0 : w.m_hat.front();
    const RealizedMargins r = realized_margins(path, plan.ego->box, o.logged(), margin, m_hat);
    w.realized_hc = r.certified_margin;
    w.d_star = r.signed_distance;
  }
}

// The scene at one frame for a figure.
ClosedLoopCase snapshot(const RolloutPlan& plan, const LoopSession& s, const char* kind,
                        std::size_t at, double score) {
  ClosedLoopCase c;
  c.kind = kind;
  c.session = s.session;
  c.frame = at;
  c.score = score;
  c.ego_box = plan.ego->box;
  const auto rollout_path = [](const Rollout& r) {
    return std::vector<Pose>(r.poses.begin(),
                             r.poses.begin() + static_cast<std::ptrdiff_t>(r.clearance.size()));
  };
  c.native_path = rollout_path(s.native);
  c.proposed_path = rollout_path(s.proposed);
  c.native_clearance = s.native.clearance;
  c.proposed_clearance = s.proposed.clearance;
  c.compared_frames = s.compared_frames;
  c.closest_agent = s.proposed.closest[at] >= 0 ? s.proposed.closest[at] : s.native.closest[at];
  const std::int64_t frame = plan.start + static_cast<std::int64_t>(at);
  for (const std::uint32_t idx : plan.rec->present(frame)) {
    const Track& t = plan.rec->tracks[idx];
    if (t.id == plan.ego->id) continue;
    c.agent_ids.push_back(t.id);
    c.agent_boxes.push_back(t.box);
    c.agent_poses.push_back(t.at_frame(frame)->pose);
    if (t.id != c.closest_agent) continue;
    for (const TrackState& st : t.states) {
      if (st.frame >= frame && st.frame < frame + static_cast<std::int64_t>(plan.steps)) {
        c.closest_future.push_back(st.pose);
      }
    }
  }
  return c;
}

// This session's best candidate for each illustrated case (the study keeps the overall best):
//   intervention — the override frame with the largest clearance gain at that frame;
//   minimum      — with any override, the gain in rollout minimum, shown at the native minimum.
void case_candidates(const RolloutPlan& plan, const LoopSession& s,
                     std::vector<ClosedLoopCase>& out) {
  std::optional<std::size_t> best_at;
  double best = -kInf;
  bool override_seen = false;
  for (const LoopWindow& w : s.windows) {
    if (w.selected == w.native ||
        static_cast<std::size_t>(w.frame - plan.start) >= s.compared_frames) {
      continue;
    }
    override_seen = true;
    const double gain = w.clearance_proposed - w.clearance_native;
    if (std::isfinite(gain) && gain > best) {
      best = gain;
      best_at = static_cast<std::size_t>(w.frame - plan.start);
    }
  }
  if (best_at) out.push_back(snapshot(plan, s, "intervention", *best_at, best));
  if (override_seen && s.native_summary && s.proposed_summary) {
    const auto it = std::min_element(
        s.native.clearance.begin(),
        s.native.clearance.begin() + static_cast<std::ptrdiff_t>(s.compared_frames));
    out.push_back(snapshot(plan, s, "minimum",
                           static_cast<std::size_t>(it - s.native.clearance.begin()),
                           s.proposed_summary->minimum - s.native_summary->minimum));
  }
}

std::optional<LoopSession> roll_out(const Recording& rec, const Session& session,
                                    const ClosedLoopConfig& config,
                                    std::vector<ClosedLoopCase>* cases) {
  const ScenarioConfig& sc = config.replay.scenario;
  const auto frames = slot_frames(session, rec, sc.sessions);
  std::optional<EgoChoice> choice;
  for (std::uint32_t w = 0; w < frames.size() && !choice; ++w) {
    choice = choose_ego(rec, session, w, frames[w], sc);
  }
  if (!choice) return std::nullopt;

  RolloutPlan plan;
  plan.rec = &rec;
  plan.session = &session;
  plan.config = &config;
  plan.ego = &rec.tracks[choice->track_index];
  plan.start = choice->plan_frame;
  plan.steps = sc.proposals.steps;
  plan.replan = frames_in(config.replan_seconds, rec);
  require(
      plan.replan >= 1 && std::abs(plan.replan * rec.frame_seconds - config.replan_seconds) < 1e-9,
      "closed_loop.replan_seconds",
      "must be a multiple of the recording's frame period (" + rec.id() + ")");
  // Windows whose horizon stays inside the session, at most rollout / replan of them.
  const auto wanted =
      static_cast<std::int64_t>(std::floor(config.rollout_seconds / config.replan_seconds + 1e-9));
  const std::int64_t room =
      (session.last_frame - plan.start - static_cast<std::int64_t>(plan.steps) + 1) / plan.replan +
      1;
  const std::int64_t windows = std::min(wanted, room);
  if (windows <= 0) return std::nullopt;
  plan.windows = static_cast<std::uint32_t>(windows);
  plan.frames =
      static_cast<std::size_t>(windows - 1) * static_cast<std::size_t>(plan.replan) + plan.steps;
  plan.seed = stable_hash(session.id + "/closed-loop");

  // The mission: the logged vehicle's path from the start to the end of its track.
  const auto from = std::find_if(plan.ego->states.begin(), plan.ego->states.end(),
                                 [&](const TrackState& s) { return s.frame >= plan.start; });
  const std::span<const TrackState> logged(from, plan.ego->states.end());
  std::vector<Pose> path;
  for (const TrackState& s : logged) path.push_back(s.pose);
  const MissionRoute route(path);
  const SpeedTarget speeds(logged, plan.steps, sc.proposals.min_target_speed);

  LoopSession out;
  out.session = session.id;
  out.site = session.site;
  out.ego_id = plan.ego->id;
  out.start_frame = plan.start;
  out.native = drive(plan, route, speeds, Policy::kNative, nullptr);
  out.proposed = drive(plan, route, speeds, Policy::kIntervention, &out.windows);
  // The policies are compared over the frames both drove (each stops where its route ends).
  const std::uint32_t common = std::min(out.native.windows, out.proposed.windows);
  if (common == 0) return std::nullopt;
  out.compared_frames = common * static_cast<std::size_t>(plan.replan) + 1;
  out.logged_progress = speeds.logged_station(plan.start + common * plan.replan);
  out.native.progress = out.native.stations[common];
  out.proposed.progress = out.proposed.stations[common];
  measure_clearance(plan, out.native);
  measure_clearance(plan, out.proposed);
  realize(plan, out.proposed, out.native, out.windows);
  const auto compared = [&](const Rollout& r) {
    return std::span<const double>(r.clearance).first(out.compared_frames);
  };
  classify_collision(plan, out.compared_frames, out.native);
  classify_collision(plan, out.compared_frames, out.proposed);
  out.native_summary = summarize_clearance(compared(out.native));
  out.proposed_summary = summarize_clearance(compared(out.proposed));
  if (cases) case_candidates(plan, out, *cases);
  return out;
}

std::string vehicle_description(const ClosedLoopConfig& c) {
  std::ostringstream o;
  o << tracking_model_name(c.tracking);
  if (c.tracking == TrackingModel::kKinematicBicycle) {
    const VehicleLimits& v = c.vehicle;
    o << "[wheelbase=" << format::shortest(v.wheelbase_fraction)
      << ";a_max=" << format::shortest(v.max_acceleration)
      << ";b_max=" << format::shortest(v.max_deceleration)
      << ";steer=" << format::shortest(v.max_steering)
      << ";steer_rate=" << format::shortest(v.max_steering_rate)
      << ";lookahead=" << format::shortest(v.lookahead_seconds)
      << ";min_lookahead=" << format::shortest(v.min_lookahead) << ";substeps=" << v.substeps
      << "]";
  }
  return o.str();
}

}  // namespace

void validate(const ClosedLoopConfig& c) {
  validate(c.replay);
  require_finite(c.rollout_seconds, "closed_loop.rollout_seconds");
  require(c.rollout_seconds > 0, "closed_loop.rollout_seconds", "must be positive");
  // No session is longer than a recording, so a longer rollout changes nothing; bounded, the
  // count of windows rollout / replan cannot overflow.
  require(c.rollout_seconds <= kMaxRolloutSeconds, "closed_loop.rollout_seconds",
          "must be at most " + format::shortest(kMaxRolloutSeconds) +
              " (the longest recording the loader reads)");
  require_finite(c.replan_seconds, "closed_loop.replan_seconds");
  require(c.replan_seconds > 0, "closed_loop.replan_seconds", "must be positive");
  // Every recording the loader reads is at 10 Hz, so a period off that grid runs on none of
  // them: said here, before any data loads, rather than by the first rollout. roll_out still
  // checks each recording's own period (one built in memory may have another).
  require(std::abs(std::round(c.replan_seconds / kFrameSeconds) * kFrameSeconds -
                   c.replan_seconds) < 1e-9,
          "closed_loop.replan_seconds",
          "must be a multiple of " + format::shortest(kFrameSeconds) +
              " s (the recordings' frame period)");
  require(c.replan_seconds < c.replay.scenario.sessions.horizon_seconds,
          "closed_loop.replan_seconds", "must be shorter than the horizon");
  require(c.replan_seconds <= c.rollout_seconds, "closed_loop.replan_seconds",
          "must not exceed rollout_seconds");
  require(std::isfinite(c.gate), "closed_loop.gate", "must be finite");
  validate_at("closed_loop.gate_statistic", "statistic", [&] { validate(c.gate_statistic); });
  require(c.bootstrap_resamples >= 1000, "closed_loop.bootstrap_resamples",
          "must be at least 1000");
  require(c.bootstrap_resamples <= kMaxBootstrapResamples, "closed_loop.bootstrap_resamples",
          "must be at most " + std::to_string(kMaxBootstrapResamples));
  validate_at("closed_loop.vehicle.", "tracking.", [&] { validate(c.vehicle); });
}

namespace {

// Replay settings the closed loop never reads. Accepted, they would change nothing but the
// planner fingerprint (maps, every_second), or nothing at all, and a user would believe them
// in effect.
void reject_open_loop_only_settings(const json& j) {
  struct OpenLoopOnly {
    std::vector<const char*> path;
    const char* why;
  };
  const OpenLoopOnly settings[] = {
      {{"scenario", "maps"}, "the closed-loop ego follows its logged vehicle's path, not a map"},
      {{"scenario", "sessions", "every_second"}, "every replanning step is a window"},
      {{"selector", "kind"}, "the closed loop runs the intervention rule"},
      {{"selector", "gate"}, "the intervention's gate is closed_loop.gate"},
      {{"curve_etas"}, "the closed loop draws no coverage curve"},
  };
  for (const OpenLoopOnly& s : settings) {
    const json* at = &j;
    std::string name = "config";
    for (const char* key : s.path) {
      if (!at->is_object() || !at->contains(key)) {
        at = nullptr;
        break;
      }
      at = &(*at)[key];
      name += std::string(".") + key;
    }
    require(at == nullptr, name, std::string("has no effect in closed-loop: ") + s.why);
  }
}

}  // namespace

ClosedLoopConfig load_closed_loop_config(const std::filesystem::path& file,
                                         const ClosedLoopConfig& base) {
  const json j = read_json_file(file);
  reject_open_loop_only_settings(j);
  ClosedLoopConfig c = base;
  c.replay = read_replay_config(j, base.replay, {"closed_loop"});
  if (auto it = j.find("closed_loop"); it != j.end()) {
    Reader r(*it, "config.closed_loop");
    std::string tracking = tracking_model_name(c.tracking);
    std::string gate_statistic = statistic_name(c.gate_statistic);
    r.field("rollout_seconds", c.rollout_seconds)
        .field("replan_seconds", c.replan_seconds)
        .field("tracking", tracking)
        .field("gate_statistic", gate_statistic)
        .field("gate", c.gate)
        .field("bootstrap_resamples", c.bootstrap_resamples)
        .object("vehicle",
                [&](Reader v) {
                  v.field("wheelbase_fraction", c.vehicle.wheelbase_fraction)
                      .field("max_acceleration", c.vehicle.max_acceleration)
                      .field("max_deceleration", c.vehicle.max_deceleration)
                      .field("max_steering", c.vehicle.max_steering)
                      .field("max_steering_rate", c.vehicle.max_steering_rate)
                      .field("lookahead_seconds", c.vehicle.lookahead_seconds)
                      .field("min_lookahead", c.vehicle.min_lookahead)
                      .field("substeps", c.vehicle.substeps)
                      .done();
                })
        .done();
    const auto model = parse_tracking_model(tracking);
    require(model.has_value(), "config.closed_loop.tracking",
            "must be \"exact\" or \"kinematic_bicycle\"");
    c.tracking = *model;
    validate_at("config.closed_loop.gate_statistic", "statistic",
                [&] { c.gate_statistic = parse_statistic(gate_statistic); });
  }
  validate(c);
  return c;
}

PlannerConfig closed_loop_planner_config(const ClosedLoopConfig& c) {
  PlannerConfig p = planner_config(c.replay);
  std::ostringstream o;
  o << "intervention_rollout/v1:rollout=" << format::shortest(c.rollout_seconds)
    << ";replan=" << format::shortest(c.replan_seconds) << ";tracking=" << vehicle_description(c)
    << ";gate_statistic=" << statistic_name(c.gate_statistic)
    << ";gate=" << format::shortest(c.gate)
    << ";route=logged_path;target_speed=logged_max_over_horizon;agents=log_replay"
    << ";seed=fnv1a(session/closed-loop)+step";
  p.extra["closed_loop"] = o.str();
  return p;
}

std::string closed_loop_fingerprint(const ClosedLoopConfig& c, const Statistic& statistic) {
  const EvaluationSettings settings{
      statistic, c.replay.margin,
      SelectorConfig{SelectorKind::kIntervention, c.gate, c.replay.selector.progress_tolerance}};
  return pipeline_fingerprint(planner_fingerprint(closed_loop_planner_config(c)), settings);
}

std::optional<LoopSession> roll_out_session(const Recording& recording, const Session& session,
                                            const ClosedLoopConfig& config) {
  validate(config);
  return roll_out(recording, session, config, nullptr);
}

namespace {

ClosedLoopResult::Metric metric(const char* name, const std::vector<LoopSession>& sessions,
                                double ClearanceSummary::*field, const ClosedLoopConfig& config) {
  std::vector<double> native, proposed;
  for (const LoopSession& s : sessions) {
    if (!s.native_summary || !s.proposed_summary) continue;
    native.push_back((*s.native_summary).*field);
    proposed.push_back((*s.proposed_summary).*field);
  }
  ClosedLoopResult::Metric m{name, {}};
  if (!native.empty()) {
    m.value = paired_bootstrap(native, proposed, config.bootstrap_resamples,
                               mix_seed(config.replay.seed, stable_hash(name)));
  }
  return m;
}

// The rates over windows resample sessions as the diagnostic's differences do: as many times,
// from the same study seed.
SessionBootstrap closed_loop_bootstrap(const ClosedLoopConfig& config) {
  SessionBootstrap b = session_bootstrap(config.replay);
  b.resamples = config.bootstrap_resamples;
  return b;
}

void analyse(ClosedLoopResult& r, const ClosedLoopConfig& config,
             std::vector<ClosedLoopCase> candidates) {
  const ReplayConfig& rc = config.replay;
  r.statistics.clear();
  r.fingerprints.clear();
  for (const Statistic& st : rc.statistics) {
    r.statistics.push_back(statistic_name(st));
    r.fingerprints.push_back(closed_loop_fingerprint(config, st));
  }
  r.planner_fingerprint = planner_fingerprint(closed_loop_planner_config(config));

  // The diagnostic.
  std::vector<std::size_t> retained, windows;  // per session with windows
  r.windows = r.fallback_windows = r.sessions_without_override = 0;
  r.collisions_native = r.collisions_proposed = r.progress_sessions = r.clearance_sessions = 0;
  r.at_fault_native = r.at_fault_proposed = 0;
  double progress_native = 0, progress_proposed = 0;
  for (const LoopSession& s : r.sessions) {
    bool overridden = false;
    std::size_t kept = 0;
    for (const LoopWindow& w : s.windows) {
      ++r.windows;
      kept += w.selected == w.native;
      overridden |= w.selected != w.native;
      r.fallback_windows += w.fallback;
    }
    if (!s.windows.empty()) {
      retained.push_back(kept);
      windows.push_back(s.windows.size());
    }
    r.sessions_without_override += !overridden;
    if (s.native_summary && s.proposed_summary) {
      ++r.clearance_sessions;
      r.collisions_native += s.native_summary->minimum < 0;
      r.collisions_proposed += s.proposed_summary->minimum < 0;
      r.at_fault_native += s.native.collision_frame && s.native.collision_at_fault;
      r.at_fault_proposed += s.proposed.collision_frame && s.proposed.collision_at_fault;
    }
    if (s.logged_progress >= 1.0) {
      ++r.progress_sessions;
      progress_native += s.native.progress / s.logged_progress;
      progress_proposed += s.proposed.progress / s.logged_progress;
    }
  }
  const SessionBootstrap bootstrap = closed_loop_bootstrap(config);
  if (!windows.empty()) {
    const WindowRate rate = window_rate(retained, windows, bootstrap.resamples, bootstrap.seed);
    r.retained = rate.rate;
    r.retained_interval = rate.interval;
  }
  if (r.progress_sessions) {
    r.progress_native = progress_native / r.progress_sessions;
    r.progress_proposed = progress_proposed / r.progress_sessions;
  }
  r.diagnostic = {
      metric("minimum_clearance", r.sessions, &ClearanceSummary::minimum, config),
      metric("p5_clearance", r.sessions, &ClearanceSummary::p5, config),
      metric("overlap_exposure", r.sessions, &ClearanceSummary::overlap, config),
      metric("exposure_below_0.5m", r.sessions, &ClearanceSummary::below_half, config),
      metric("exposure_below_1m", r.sessions, &ClearanceSummary::below_one, config),
  };

  // The closed-loop certificate: eligible windows of the intervention rollouts.
  r.rows.clear();
  r.eligible_windows = 0;
  std::vector<std::string> ids;
  for (const LoopSession& s : r.sessions) {
    bool any = false;
    for (const LoopWindow& w : s.windows) {
      if (!w.eligible) continue;
      any = true;
      ++r.eligible_windows;
      for (std::size_t i = 0; i < r.statistics.size(); ++i) {
        ResidualRow row;
        row.session = s.session;
        row.site = s.site;
        row.window = w.index;
        row.plan_time = w.plan_time;
        row.statistic = r.statistics[i];
        row.fingerprint = r.fingerprints[i];
        row.selected = w.selected;
        row.native = w.native;
        row.fallback = w.fallback;
        row.m_hat = w.m_hat[i];
        row.realized_hc = w.realized_hc;
        row.d_star = w.d_star;
        row.residual = window_residual(w.m_hat[i], w.realized_hc);
        r.rows.push_back(std::move(row));
      }
    }
    if (any) ids.push_back(s.session);
  }
  require(!ids.empty(), "data", "no session has an eligible closed-loop window");
  r.split = split_sessions(ids, rc.seed);
  const std::set<std::string> cal(r.split.calibration.begin(), r.split.calibration.end());
  std::vector<ResidualRow> cal_rows, test_rows;
  for (ResidualRow& row : r.rows) {
    row.split = cal.count(row.session) ? "calibration" : "test";
    (cal.count(row.session) ? cal_rows : test_rows).push_back(row);
  }
  r.certificate = table_one(cal_rows, test_rows, r.statistics, rc.etas, rc.rho, bootstrap);
  std::sort(ids.begin(), ids.end());
  r.repeated = repeated_splits(r.rows, r.statistics, ids, rc);

  // The illustrated cases: the best candidate of each kind (the first one on ties).
  r.cases.clear();
  for (const char* kind : {"intervention", "minimum"}) {
    const ClosedLoopCase* best = nullptr;
    for (const ClosedLoopCase& c : candidates) {
      if (c.kind == kind && (!best || c.score > best->score)) best = &c;
    }
    if (best) r.cases.push_back(*best);
  }
}

}  // namespace

ClosedLoopResult run_closed_loop(const std::filesystem::path& data_dir,
                                 const ClosedLoopConfig& config, const ProgressFn& progress) {
  validate(config);
  const auto files = find_track_files(data_dir);
  const std::size_t threads = std::max<std::size_t>(
      config.replay.threads ? config.replay.threads : std::thread::hardware_concurrency(), 1);
  const LoadOptions load{config.replay.skip_bad_tracks};

  // The unit of work is a session, not a recording: rollouts differ in length by two orders of
  // magnitude, and a simulated world has a few long recordings, so whole recordings leave a
  // thread idle. A thread with nothing queued loads the next recording and queues its sessions;
  // a recording is freed with its last session. Results land in (recording, session) order, so
  // they do not depend on the thread count. Threads start as sessions are queued, at most one
  // per queued session: the number of sessions is known only as recordings load, and threads
  // beyond it would only idle (--threads 1000 would ask the system for 1000 of them).
  struct Task {
    std::shared_ptr<const Recording> rec;
    std::size_t file = 0;
    std::size_t index = 0;
    Session session;
  };
  struct PerFile {
    std::vector<std::optional<LoopSession>> sessions;
    std::vector<std::vector<ClosedLoopCase>> cases;
    std::size_t left = 0;
    std::size_t skipped_tracks = 0, skipped_rows = 0;
  };
  std::vector<PerFile> per_file(files.size());
  std::deque<Task> queue;
  std::size_t next_file = 0, files_done = 0;
  bool failed = false;
  std::exception_ptr error;
  std::mutex mutex;
  auto fail = [&] {
    std::lock_guard lock(mutex);
    if (!failed) error = std::current_exception();
    failed = true;
  };
  std::size_t live = 1;  // workers running, this thread included
  std::size_t ran = 1;   // workers started, this thread included
  std::condition_variable all_done;
  std::function<void()> worker;
  WorkerThreads pool;  // after everything the workers read: joined before it goes
  auto grow = [&] {    // under the lock, after queueing
    for (std::size_t idle = queue.size(); !failed && live < threads && idle > 0; --idle) {
      try {
        pool.start(worker);
        ++live;
        ++ran;
      } catch (...) {
        if (!failed) error = std::current_exception();
        failed = true;
      }
    }
  };
  auto work = [&] {
    for (;;) {
      Task task;
      std::size_t file = 0;
      bool have_task = false;
      {
        std::lock_guard lock(mutex);
        if (failed) return;
        if (!queue.empty()) {
          task = std::move(queue.front());
          queue.pop_front();
          have_task = true;
        } else if (next_file < files.size()) {
          file = next_file++;
        } else {
          return;
        }
      }
      if (!have_task) {
        try {
          auto rec = std::make_shared<const Recording>(load_recording(files[file], load));
          const auto sessions = split_recording(*rec, config.replay.scenario.sessions);
          std::lock_guard lock(mutex);
          PerFile& f = per_file[file];
          f.sessions.resize(sessions.size());
          f.cases.resize(sessions.size());
          f.left = sessions.size();
          f.skipped_tracks = rec->skipped_tracks;
          f.skipped_rows = rec->skipped_rows;
          for (std::size_t k = 0; k < sessions.size(); ++k) {
            queue.push_back({rec, file, k, sessions[k]});
          }
          if (sessions.empty() && progress) progress(++files_done, files.size());
          grow();
        } catch (...) {
          fail();
          return;
        }
        continue;
      }
      try {
        std::vector<ClosedLoopCase> found;
        auto one = roll_out(*task.rec, task.session, config, &found);
        task.rec.reset();
        std::lock_guard lock(mutex);
        PerFile& f = per_file[task.file];
        f.sessions[task.index] = std::move(one);
        f.cases[task.index] = std::move(found);
        if (--f.left == 0 && progress) progress(++files_done, files.size());
      } catch (...) {
        fail();
        return;
      }
    }
  };
  worker = [&] {
    work();
    std::lock_guard lock(mutex);
    --live;
    all_done.notify_all();
  };
  worker();
  {
    // Only a running worker starts another, so none starts once all have finished.
    std::unique_lock lock(mutex);
    all_done.wait(lock, [&] { return live == 0; });
  }
  pool.join();
  if (error) std::rethrow_exception(error);

  ClosedLoopResult result;
  result.threads = ran;
  std::vector<ClosedLoopCase> cases;
  for (PerFile& f : per_file) {
    result.sessions_total += f.sessions.size();
    result.skipped_tracks += f.skipped_tracks;
    result.skipped_rows += f.skipped_rows;
    for (std::size_t k = 0; k < f.sessions.size(); ++k) {
      if (f.sessions[k]) result.sessions.push_back(std::move(*f.sessions[k]));
      for (auto& c : f.cases[k]) cases.push_back(std::move(c));
    }
  }
  result.data = describe_data(data_dir);
  result.recordings = files.size();
  require(!result.sessions.empty(), "data",
          data_dir.string() + " holds no session with an eligible slot for a rollout");
  analyse(result, config, std::move(cases));
  return result;
}

}  // namespace clearcert::replay
