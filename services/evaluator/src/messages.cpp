#include "clearcert/evaluator/messages.hpp"

#include <cmath>
#include <cstddef>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>

#include "clearcert/fingerprint.hpp"
#include "clearcert/geometry.hpp"

namespace clearcert::evaluator {
namespace {

// The wire's flat pose arrays are read as the core's Pose in place: three doubles x, y, yaw,
// nothing between them. The arrays are only ever read through this view.
static_assert(std::is_standard_layout_v<Pose> && std::is_trivially_copyable_v<Pose>);
static_assert(sizeof(Pose) == 3 * sizeof(double) && alignof(Pose) == alignof(double));
static_assert(offsetof(Pose, x) == 0 && offsetof(Pose, y) == sizeof(double) &&
              offsetof(Pose, yaw) == 2 * sizeof(double));

std::span<const Pose> as_poses(const std::vector<double>& flat) {
  return {reinterpret_cast<const Pose*>(flat.data()), flat.size() / 3};
}

std::vector<double> flat_values(std::span<const Pose> poses) {
  std::vector<double> out(3 * poses.size());
  if (!poses.empty()) std::memcpy(out.data(), poses.data(), poses.size_bytes());
  return out;
}

std::string at(const std::string& field, std::size_t i) {
  return field + "[" + std::to_string(i) + "]";
}

std::string count_text(std::size_t n) { return std::to_string(n); }

void require_limit(std::size_t value, std::size_t limit, const char* field, const char* what) {
  require(value <= limit, field,
          "is " + count_text(value) + " " + what + ", more than the limit " + count_text(limit));
}

void require_length(std::size_t actual, std::size_t expected, const char* field,
                    const std::string& formula) {
  require(actual == expected, field,
          "holds " + count_text(actual) + " values, expected " + formula + " = " +
              count_text(expected));
}

std::vector<std::uint8_t> mask(const std::vector<bool>& valid) {
  std::vector<std::uint8_t> out(valid.size());
  for (std::size_t i = 0; i < valid.size(); ++i) out[i] = valid[i] ? 1 : 0;
  return out;
}

std::vector<bool> wire_mask(const std::vector<std::uint8_t>& valid) {
  std::vector<bool> out(valid.size());
  for (std::size_t i = 0; i < valid.size(); ++i) out[i] = valid[i] != 0;
  return out;
}

// The first component of `p` that is_valid (geometry.hpp) refuses: 0, 1, 2 for x, y, yaw;
// 3 for none.
std::size_t first_invalid(const Pose& p) {
  if (is_valid(p)) return 3;
  return !is_valid({p.x, 0, 0}) ? 0 : !is_valid({0, p.y, 0}) ? 1 : 2;
}

const char* component_name(std::size_t c) { return c == 0 ? "x" : c == 1 ? "y" : "yaw"; }

// What a component must be, for its error.
std::string_view requirement(std::size_t c) {
  return c == 2 ? "must be finite" : kCoordinateRequirement;
}

}  // namespace

v2::BoxSize to_wire(const Box& b) {
  v2::BoxSize out;
  out.length(b.length);
  out.width(b.width);
  return out;
}

PlanningProblem QueryView::problem() const {
  PlanningProblem p;
  p.candidates = EgoCandidates{candidate_count, steps, candidates, ego_box};
  p.predicted = AgentFutures{futures, agent_count, steps, predicted, agent_boxes, valid};
  p.step_seconds = step_seconds;
  p.native_index = native_index;
  p.native_scores = native_scores;
  return p;
}

QueryView view_query(const v2::PlanningQuery& m, const QueryLimits& limits) {
  QueryView q;
  require(!m.vehicle_id().empty(), "vehicle_id", "must not be empty");
  validate_fingerprint(m.planner_fingerprint(), "planner_fingerprint");
  require(!m.session_id().empty(), "session_id", "must not be empty");
  require(std::isfinite(m.plan_time()), "plan_time", "must be finite");
  require(std::isfinite(m.step_seconds()) && m.step_seconds() > 0, "step_seconds",
          "must be finite and positive");
  validate_box(to_core(m.ego_box()), "ego_box");
  q.vehicle = m.vehicle_id();
  q.planner = m.planner_fingerprint();
  q.session = m.session_id();
  q.window = m.window_id();
  q.site = m.site();
  q.plan_time = m.plan_time();
  q.statistic = m.statistic();
  q.step_seconds = m.step_seconds();
  q.ego_box = to_core(m.ego_box());

  q.candidate_count = m.candidate_count();
  q.steps = m.steps();
  require(q.candidate_count > 0, "candidate_count", "must be at least 1");
  require_limit(q.candidate_count, limits.max_candidates, "candidate_count", "candidates");
  require(q.steps > 0, "steps", "must be at least 1");
  require_limit(q.steps, limits.max_steps, "steps", "steps");
  require_length(m.candidates().size(), 3 * q.candidate_count * q.steps, "candidates",
                 "3 × candidate_count × steps");
  q.candidates = as_poses(m.candidates());

  if (m.has_native_index()) {
    require(m.native_index() < q.candidate_count, "native_index",
            "must be smaller than candidate_count");
    q.native_index = m.native_index();
  }
  const auto& scores = m.native_scores();
  require(scores.empty() || scores.size() == q.candidate_count, "native_scores",
          "must be empty or hold one score per candidate");
  for (std::size_t c = 0; c < scores.size(); ++c) {
    require(std::isfinite(scores[c]), at("native_scores", c), "must be finite");
  }
  q.native_scores = scores;

  const auto& agents = m.agents();
  q.agent_count = agents.size();
  require_limit(q.agent_count, limits.max_agents, "agents", "agents");
  require_limit(m.sample_count(), limits.max_samples, "sample_count", "samples");
  q.futures = 1 + static_cast<std::size_t>(m.sample_count());
  q.agent_boxes.reserve(q.agent_count);
  for (std::size_t j = 0; j < q.agent_count; ++j) {
    validate_box(to_core(agents[j].box()), at("agents", j) + ".box");
    q.agent_boxes.push_back(to_core(agents[j].box()));
  }
  require_length(m.valid().size(), q.agent_count * q.steps, "valid", "agents × steps");
  q.valid = mask(m.valid());
  require_length(m.futures().size(), 3 * q.futures * q.agent_count * q.steps, "futures",
                 "3 × (1 + sample_count) × agents × steps");
  q.predicted = as_poses(m.futures());
  return q;
}

std::optional<InvalidArgument> invalid_pose_error(const QueryView& q) {
  for (std::size_t i = 0; i < q.candidates.size(); ++i) {
    const std::size_t c = first_invalid(q.candidates[i]);
    if (c == 3) continue;
    return InvalidArgument(at("candidates", 3 * i + c),
                           std::string(requirement(c)) + " (candidate " + count_text(i / q.steps) +
                               ", step " + count_text(i % q.steps) + ", " + component_name(c) +
                               ")");
  }
  const std::size_t per_future = q.agent_count * q.steps;
  for (std::size_t i = 0; i < q.predicted.size(); ++i) {
    const std::size_t jk = i % per_future;
    if (q.valid[jk] == 0) continue;  // absent poses are never read
    const std::size_t c = first_invalid(q.predicted[i]);
    if (c == 3) continue;
    return InvalidArgument(at("futures", 3 * i + c),
                           std::string(requirement(c)) + " (future " + count_text(i / per_future) +
                               ", agent " + count_text(jk / q.steps) + ", step " +
                               count_text(jk % q.steps) + ", " + component_name(c) + ")");
  }
  return std::nullopt;
}

AgentFutures LoggedData::futures() const {
  return AgentFutures{1, agent_count, steps, poses, boxes, valid};
}

LoggedData outcome_from_message(const v2::Outcome& m, std::size_t steps,
                                const QueryLimits& limits) {
  LoggedData out;
  require(m.steps() == steps, "steps",
          "is " + count_text(m.steps()) + ", but the query had " + count_text(steps));
  out.steps = steps;
  out.agent_count = m.agents().size();
  // The outcome holds every logged agent, not only the predicted ones: allow more of them.
  const std::size_t max_agents = 16 * limits.max_agents;
  require_limit(out.agent_count, max_agents, "agents", "agents");
  for (std::size_t j = 0; j < out.agent_count; ++j) {
    validate_box(to_core(m.agents()[j].box()), at("agents", j) + ".box");
    out.boxes.push_back(to_core(m.agents()[j].box()));
  }
  require_length(m.valid().size(), out.agent_count * steps, "valid", "agents × steps");
  out.valid = mask(m.valid());
  require_length(m.poses().size(), 3 * out.agent_count * steps, "poses", "3 × agents × steps");
  const auto poses = as_poses(m.poses());
  out.poses.assign(poses.begin(), poses.end());
  for (std::size_t i = 0; i < out.poses.size(); ++i) {
    if (out.valid[i] == 0) continue;
    const std::size_t c = first_invalid(out.poses[i]);
    if (c == 3) continue;
    throw InvalidArgument(at("poses", 3 * i + c),
                          std::string(requirement(c)) + " (agent " + count_text(i / steps) +
                              ", step " + count_text(i % steps) + ", " + component_name(c) + ")");
  }
  return out;
}

v2::PlanningQuery to_message(const QueryData& q) {
  v2::PlanningQuery m;
  m.vehicle_id(q.vehicle);
  m.planner_fingerprint(q.planner);
  m.session_id(q.session);
  m.window_id(q.window);
  m.site(q.site);
  m.plan_time(q.plan_time);
  m.step_seconds(q.step_seconds);
  m.statistic(q.statistic);
  m.ego_box(to_wire(q.ego_box));
  m.candidate_count(static_cast<std::uint32_t>(q.candidate_count));
  m.steps(static_cast<std::uint32_t>(q.steps));
  m.candidates(flat_values(q.candidates));
  m.has_native_index(q.native_index.has_value());
  m.native_index(static_cast<std::uint32_t>(q.native_index.value_or(0)));
  m.native_scores(q.native_scores);
  m.sample_count(static_cast<std::uint32_t>(q.futures == 0 ? 0 : q.futures - 1));
  for (std::size_t j = 0; j < q.agent_count; ++j) {
    v2::PredictedAgent a;
    a.id(std::to_string(j));
    a.box(to_wire(q.agent_boxes[j]));
    m.agents().push_back(std::move(a));
  }
  m.valid(wire_mask(q.valid));
  m.futures(flat_values(q.predicted));
  return m;
}

v2::Outcome to_message(const std::string& vehicle, const std::string& session, std::uint32_t window,
                       const LoggedData& logged) {
  v2::Outcome m;
  m.vehicle_id(vehicle);
  m.session_id(session);
  m.window_id(window);
  m.steps(static_cast<std::uint32_t>(logged.steps));
  for (std::size_t j = 0; j < logged.agent_count; ++j) {
    v2::LoggedAgent a;
    a.id(std::to_string(j));
    a.box(to_wire(logged.boxes[j]));
    m.agents().push_back(std::move(a));
  }
  m.valid(wire_mask(logged.valid));
  m.poses(flat_values(logged.poses));
  return m;
}

}  // namespace clearcert::evaluator
