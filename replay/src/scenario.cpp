#include "clearcert/replay/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "clearcert/error.hpp"
#include "clearcert/replay/map_lookup.hpp"
#include "clearcert/replay/native.hpp"
#include "clearcert/replay/predictor.hpp"
#include "clearcert/replay/proposals.hpp"
#include "clearcert/replay/route.hpp"
#include "clearcert/rng.hpp"

namespace clearcert::replay {
namespace {

// The ego's own logged path beyond the horizon (at most this many frames) shapes the route a
// faster candidate follows before the straight continuation takes over.
constexpr std::int64_t kRouteLookaheadFrames = 100;

std::int64_t history_frames(const Recording& r, const ScenarioConfig& c) {
  return static_cast<std::int64_t>(std::llround(c.sessions.history_seconds / r.frame_seconds));
}
std::int64_t horizon_frames(const ScenarioConfig& c) {
  return static_cast<std::int64_t>(c.proposals.steps) - 1;
}

bool is_vehicle(const std::string& type) {
  return type != "pedestrian" && type != "bicycle" && type != "pedestrian/bicycle";
}

double speed_of(const TrackState& s) { return std::hypot(s.vx, s.vy); }

// Index of the first state at or after `frame`.
std::size_t first_at_or_after(const Track& t, std::int64_t frame) {
  return static_cast<std::size_t>(
      std::lower_bound(t.states.begin(), t.states.end(), frame,
                       [](const TrackState& s, std::int64_t f) { return s.frame < f; }) -
      t.states.begin());
}

// True when the track has a state at every frame of [from, to].
bool tracked_through(const Track& t, std::int64_t from, std::int64_t to) {
  const std::size_t i = first_at_or_after(t, from);
  const std::size_t j = i + static_cast<std::size_t>(to - from);
  return i < t.states.size() && t.states[i].frame == from && j < t.states.size() &&
         t.states[j].frame == to;
}

std::uint64_t slot_seed(const Session& session, std::uint32_t slot) {
  return mix_seed(stable_hash(session.id), slot);
}

double distance(const Pose& a, const Pose& b) { return std::hypot(a.x - b.x, a.y - b.y); }

}  // namespace

QueryScenario plan_query(const Recording& rec, const PlanState& state, const ReferencePath& path,
                         double target_speed, const ScenarioConfig& config, std::uint64_t seed,
                         const LaneMap* map) {
  const ProposalConfig& pc = config.proposals;
  const std::int64_t p = state.frame;
  const std::int64_t H = history_frames(rec, config);
  const std::size_t K = pc.steps;

  QueryScenario q;
  q.plan_frame = p;
  q.plan_time = static_cast<double>(p - rec.first_frame) * rec.frame_seconds;
  q.ego_id = state.ego_id;
  q.ego_pose = state.ego.pose;
  q.ego_speed = state.ego.speed;
  q.ego_box = state.ego.box;
  q.step_seconds = pc.step_seconds;
  q.steps = K;

  // The predicted agents: the nearest present at t = 0, history only.
  struct Near {
    double d;
    std::int64_t id;
    std::uint32_t index;
  };
  std::vector<Near> near;
  for (const std::uint32_t idx : rec.present(p)) {
    if (rec.tracks[idx].id == state.ego_id) continue;
    const TrackState* s = rec.tracks[idx].at_frame(p);
    near.push_back({distance(s->pose, state.ego.pose), rec.tracks[idx].id, idx});
  }
  std::sort(near.begin(), near.end(),
            [](const Near& a, const Near& b) { return a.d < b.d || (a.d == b.d && a.id < b.id); });
  if (near.size() > config.predictor.max_agents) near.resize(config.predictor.max_agents);
  std::vector<AgentHistory> history;
  for (const Near& n : near) {
    const Track& t = rec.tracks[n.index];
    const std::size_t from = first_at_or_after(t, p - H);
    const std::size_t to = first_at_or_after(t, p);  // the state at p exists
    history.push_back(
        {t.id, t.box, std::span<const TrackState>(t.states).subspan(from, to - from + 1)});
    q.agent_ids.push_back(t.id);
    q.agent_boxes.push_back(t.box);
  }
  q.futures = 1 + config.predictor.samples;
  q.predicted = predict(history, config.predictor, K, pc.step_seconds, seed, map);
  q.predicted_valid.assign(history.size() * K, 1);

  const std::size_t J = history.size();
  const AgentFutures nominal{1,
                             J,
                             K,
                             std::span<const Pose>(q.predicted).subspan(0, J * K),
                             q.agent_boxes,
                             q.predicted_valid};
  q.candidates = generate_proposals(path, state.ego, target_speed, nominal, pc);
  q.candidate_count = q.candidates.size() / K;
  const EgoCandidates cands{q.candidate_count, K, q.candidates, q.ego_box};
  NativeSelection native =
      native_select(cands, nominal, pc.step_seconds, config.native, &path, map);
  q.native_index = native.index;
  q.native_scores = std::move(native.scores);
  return q;
}

OutcomeScenario logged_outcome(const Recording& rec, std::int64_t ego_id, std::int64_t frame,
                               std::size_t steps) {
  OutcomeScenario o;
  o.steps = steps;
  const std::int64_t p = frame;
  const std::int64_t end = p + static_cast<std::int64_t>(steps) - 1;
  for (const Track& t : rec.tracks) {
    if (t.id == ego_id || t.states.front().frame > end || t.states.back().frame < p) continue;
    std::size_t i = first_at_or_after(t, p);
    if (i >= t.states.size() || t.states[i].frame > end) continue;
    o.agent_ids.push_back(t.id);
    o.agent_boxes.push_back(t.box);
    const std::size_t base = o.poses.size();
    o.poses.resize(base + steps, t.states[i].pose);
    o.valid.resize(base + steps, 0);
    for (; i < t.states.size() && t.states[i].frame <= end; ++i) {
      const std::size_t k = static_cast<std::size_t>(t.states[i].frame - p);
      o.poses[base + k] = t.states[i].pose;
      o.valid[base + k] = 1;
    }
  }
  return o;
}

namespace {

// The map-aware query: the lanelet route to the goal (the ego track's last row) at the speed
// limit; of the ego's future only that row is read.
QueryScenario map_query(const Recording& rec, const Track& ego, const TrackState& now,
                        const LaneMap& map, const ScenarioConfig& config, std::uint64_t seed) {
  const LaneRoute route = lane_route(map, now.pose, ego.states.back().pose, config.maps);
  const ReferencePath path(route.centre, route.final_heading);
  const PlanState state{now.frame, ego.id, {now.pose, speed_of(now), ego.box, route.lateral, 0.0}};
  const double target = std::max(config.proposals.min_target_speed, route.speed_limit);
  QueryScenario q = plan_query(rec, state, path, target, config, seed, &map);
  q.route_source = route.source;
  return q;
}

Window build_window(const Recording& rec, const Session& session, std::uint32_t slot,
                    const EgoChoice& choice, const ScenarioConfig& config, const LaneMap* map) {
  const std::int64_t p = choice.plan_frame;
  const Track& ego = rec.tracks[choice.track_index];
  const std::size_t i0 = first_at_or_after(ego, p);
  const TrackState& now = ego.states[i0];
  if (config.maps.mode == MapMode::kOn) {
    require(map != nullptr, "maps", "no map for site " + rec.site);
    Window w;
    w.query = map_query(rec, ego, now, *map, config, slot_seed(session, slot));
    w.query.session = session.id;
    w.query.site = session.site;
    w.query.window = slot;
    w.outcome = logged_outcome(rec, ego.id, p, config.proposals.steps);
    w.outcome.session = session.id;
    w.outcome.window = slot;
    return w;
  }

  // The reference route: the ego's own logged path (its future is its route, not a leak).
  std::vector<Pose> route;
  double target_speed = config.proposals.min_target_speed;
  for (std::size_t i = i0;
       i < ego.states.size() && ego.states[i].frame <= p + kRouteLookaheadFrames; ++i) {
    route.push_back(ego.states[i].pose);
    if (ego.states[i].frame <= p + horizon_frames(config)) {
      target_speed = std::max(target_speed, speed_of(ego.states[i]));
    }
  }
  const ReferencePath path(route, route.back().yaw);

  Window w;
  const PlanState state{p, ego.id, {now.pose, speed_of(now), ego.box, 0.0}};
  w.query = plan_query(rec, state, path, target_speed, config, slot_seed(session, slot));
  w.query.session = session.id;
  w.query.site = session.site;
  w.query.window = slot;
  w.outcome = logged_outcome(rec, ego.id, p, config.proposals.steps);
  w.outcome.session = session.id;
  w.outcome.window = slot;
  return w;
}

}  // namespace

PlanningProblem QueryScenario::problem() const {
  PlanningProblem out;
  out.candidates = {candidate_count, steps, candidates, ego_box};
  out.predicted = {futures, agent_ids.size(), steps, predicted, agent_boxes, predicted_valid};
  out.step_seconds = step_seconds;
  out.native_index = native_index;
  out.native_scores = native_scores;
  return out;
}

AgentFutures OutcomeScenario::logged() const {
  return {1, agent_ids.size(), steps, poses, agent_boxes, valid};
}

namespace {

// Plan-time ego rules of one vehicle: a vehicle with its full history, moving at t = 0, with
// another agent within the radius at t = 0. Reads nothing after t = 0.
bool plan_time_candidate(const Recording& rec, std::uint32_t idx, std::int64_t plan_frame,
                         const ScenarioConfig& config) {
  const Track& t = rec.tracks[idx];
  if (!is_vehicle(t.agent_type) ||
      !tracked_through(t, plan_frame - history_frames(rec, config), plan_frame)) {
    return false;
  }
  const TrackState* s = t.at_frame(plan_frame);
  if (speed_of(*s) < config.eligibility.min_ego_speed) return false;
  const double r2 = config.eligibility.radius * config.eligibility.radius;
  for (const std::uint32_t other : rec.present(plan_frame)) {
    if (other == idx) continue;
    const Pose& o = rec.tracks[other].at_frame(plan_frame)->pose;
    const double dx = o.x - s->pose.x, dy = o.y - s->pose.y;
    if (dx * dx + dy * dy <= r2) return true;
  }
  return false;
}

// The ego's own route must cover the horizon: its future, nobody else's.
bool route_covers_horizon(const Recording& rec, std::uint32_t idx, std::int64_t plan_frame,
                          const ScenarioConfig& config) {
  return tracked_through(rec.tracks[idx], plan_frame, plan_frame + horizon_frames(config));
}

}  // namespace

std::optional<EgoChoice> choose_ego(const Recording& rec, const Session& session,
                                    std::uint32_t slot, std::int64_t plan_frame,
                                    const ScenarioConfig& config) {
  // The draw sees plan-time information only; other vehicles' futures (even whether they are
  // still logged in 4 s) cannot change which vehicle is drawn.
  const std::uint64_t seed = slot_seed(session, slot);
  std::optional<EgoChoice> best;
  std::uint64_t best_hash = std::numeric_limits<std::uint64_t>::max();
  for (const std::uint32_t idx : rec.present(plan_frame)) {
    if (!plan_time_candidate(rec, idx, plan_frame, config)) continue;
    const std::uint64_t h = mix_seed(seed, static_cast<std::uint64_t>(rec.tracks[idx].id));
    if (h < best_hash) {
      best_hash = h;
      best = EgoChoice{plan_frame, idx};
    }
  }
  if (best && !route_covers_horizon(rec, best->track_index, plan_frame, config)) return {};
  return best;
}

std::vector<Window> build_session_windows(const Recording& recording, const Session& session,
                                          const ScenarioConfig& config, const LaneMap* map) {
  std::vector<Window> out;
  const auto frames = slot_frames(session, recording, config.sessions);
  // With a window every second the session follows one ego for as long as it stays eligible
  // (a session is then one vehicle's drive), and only then picks the next.
  std::optional<std::uint32_t> ego;
  for (std::uint32_t w = 0; w < frames.size(); ++w) {
    std::optional<EgoChoice> choice;
    if (ego && plan_time_candidate(recording, *ego, frames[w], config) &&
        route_covers_horizon(recording, *ego, frames[w], config)) {
      choice = EgoChoice{frames[w], *ego};
    } else {
      choice = choose_ego(recording, session, w, frames[w], config);
    }
    if (!choice) continue;
    ego = choice->track_index;
    out.push_back(build_window(recording, session, w, *choice, config, map));
    if (!config.sessions.every_second) break;
  }
  return out;
}

void for_each_window(const std::filesystem::path& data_dir, const ScenarioConfig& config,
                     const LoadOptions& load, const RecordingVisitor& visit) {
  SiteMaps maps(config.maps.dir);
  for (const auto& file : find_track_files(data_dir)) {
    const Recording rec = load_recording(file, load);
    const auto map = config.maps.mode == MapMode::kOn ? maps.get(file, rec.site) : nullptr;
    std::vector<Window> windows;
    for (const Session& s : split_recording(rec, config.sessions)) {
      auto ws = build_session_windows(rec, s, config, map.get());
      for (auto& w : ws) windows.push_back(std::move(w));
    }
    visit(rec, windows);
  }
}

}  // namespace clearcert::replay
