// One planning window of the replay: the query the planner sees and the outcome logged after.
//
// Plan-time side (QueryScenario): the ego is a logged vehicle tracked through the history and
// the horizon; its logged path is the reference route, extended along its last heading. The
// query is eligible when another agent's centre is within `eligibility.radius` of the ego at
// t = 0. Ego choice, eligibility, proposals and prediction read only frames ≤ t = 0 of other
// agents and the ego's own route — never another agent's future (tests/replay proves it).
// Proposals: PDM-Closed style lateral offsets × IDM speed targets, `steps` poses at
// `step_seconds` starting at t = 0. Prediction: at most `max_agents` nearest agents present at
// t = 0; future 0 is the nominal (constant velocity), futures 1..N samples (predictor.hpp).
//
// Realized side (OutcomeScenario): every other logged agent present at any horizon step, with
// its logged poses and a per-step validity mask — including agents the predictor did not see.
//
// Both are owning structs; problem() / logged() return core views into them (valid while the
// struct lives and is not modified).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "clearcert/evaluation.hpp"
#include "clearcert/geometry.hpp"
#include "clearcert/replay/config.hpp"
#include "clearcert/replay/lane_map.hpp"
#include "clearcert/replay/lane_route.hpp"
#include "clearcert/replay/proposals.hpp"
#include "clearcert/replay/route.hpp"
#include "clearcert/replay/sessions.hpp"
#include "clearcert/replay/tracks.hpp"
#include "clearcert/trajectory.hpp"

namespace clearcert::replay {

struct QueryScenario {
  std::string session;  // "SITE/FILE#i"
  std::string site;
  std::uint32_t window = 0;  // slot index inside the session (sessions.hpp)
  double plan_time = 0;      // seconds since the recording's first frame
  std::int64_t plan_frame = 0;
  std::int64_t ego_id = 0;  // track id of the logged vehicle playing the ego
  Pose ego_pose{};          // at t = 0
  double ego_speed = 0;     // m/s at t = 0
  Box ego_box{};
  double step_seconds = 0.1;
  std::size_t candidate_count = 0;
  std::size_t steps = 0;
  std::vector<Pose> candidates;  // [c][k], candidate c = offset index · speeds + speed index
  // Predicted agents (≤ max_agents, nearest first).
  std::vector<std::int64_t> agent_ids;
  std::vector<Box> agent_boxes;
  std::size_t futures = 0;                    // 1 + N: 0 nominal, 1..N samples
  std::vector<Pose> predicted;                // [f][j][k]
  std::vector<std::uint8_t> predicted_valid;  // [j][k]
  std::optional<std::size_t> native_index;    // the PDM-style native selector (native.hpp)
  std::vector<double> native_scores;          // one per candidate
  RouteSource route_source = RouteSource::kLoggedPath;  // map-aware: how the route was found

  PlanningProblem problem() const;
};

struct OutcomeScenario {
  std::string session;
  std::uint32_t window = 0;
  std::size_t steps = 0;
  std::vector<std::int64_t> agent_ids;  // every other logged agent in the horizon
  std::vector<Box> agent_boxes;
  std::vector<Pose> poses;          // [j][k] (held pose where invalid)
  std::vector<std::uint8_t> valid;  // [j][k]

  AgentFutures logged() const;  // F = 1
};

struct Window {
  QueryScenario query;
  OutcomeScenario outcome;
};

// The plan-time side of a query for an ego in any state — the logged vehicle of the open-loop
// study, or the simulated ego of the closed loop (closed_loop.hpp): the nearest
// `predictor.max_agents` other agents present at `frame` (the track `ego_id` excluded) predicted
// from their history, the proposals along `path`, the native selection. Reads no agent's state
// after `frame`. The session, site and window fields are left for the caller.
struct PlanState {
  std::int64_t frame = 0;
  std::int64_t ego_id = 0;  // the logged track the ego replaces (never an agent of its own query)
  EgoStart ego{};
};
// With a `map` the native selector also applies the drivable-area gate.
QueryScenario plan_query(const Recording& recording, const PlanState& state,
                         const ReferencePath& path, double target_speed,
                         const ScenarioConfig& config, std::uint64_t seed,
                         const LaneMap* map = nullptr);

// Every logged agent but `ego_id` present at some frame of [frame, frame + steps), with its
// poses and validity: what realized clearance is measured against.
OutcomeScenario logged_outcome(const Recording& recording, std::int64_t ego_id, std::int64_t frame,
                               std::size_t steps);

// The eligible (plan frame, ego) of one slot, or nullopt. Deterministic and plan-time: among the
// vehicles logged through the 1 s history, moving at t = 0 and with another agent within the
// radius at t = 0, the one with the smallest hash of (session id, slot, track id) is drawn; the
// slot is eligible when that vehicle's own route is logged through the horizon.
struct EgoChoice {
  std::int64_t plan_frame;
  std::uint32_t track_index;  // into recording.tracks
};
std::optional<EgoChoice> choose_ego(const Recording& recording, const Session& session,
                                    std::uint32_t slot, std::int64_t plan_frame,
                                    const ScenarioConfig& config);

// The windows of one session (one, or every eligible slot with `every_second`), fully built:
// proposals, prediction, native selection and outcome. With `every_second` the ego of the
// previous window is kept while it stays eligible; choose_ego picks the next one otherwise.
// With config.maps.mode kOn the route is lane_route() on `map` (required then) to the goal,
// the ego track's last row, and the target speed is the speed limit; the ego's rows between
// t = 0 and its last row are never read, beyond whether they exist (eligibility).
std::vector<Window> build_session_windows(const Recording& recording, const Session& session,
                                          const ScenarioConfig& config,
                                          const LaneMap* map = nullptr);

// Every window of a data directory, recording by recording in path order, session by session.
// `visit` is called once per recording with the recording (skipped_tracks included) and its
// windows, so memory stays bounded. Single-threaded; the study parallelises over recordings.
using RecordingVisitor =
    std::function<void(const Recording& recording, std::vector<Window>& windows)>;
void for_each_window(const std::filesystem::path& data_dir, const ScenarioConfig& config,
                     const LoadOptions& load, const RecordingVisitor& visit);

}  // namespace clearcert::replay
