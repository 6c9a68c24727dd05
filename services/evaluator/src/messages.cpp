#include "clearcert/evaluator/messages.hpp"

#include <cmath>
#include <string>

#include "clearcert/error.hpp"
#include "clearcert/geometry.hpp"

namespace clearcert::evaluator {
namespace {

std::string at(const std::string& field, std::size_t i) {
  return field + "[" + std::to_string(i) + "]";
}

// The field name is built only on failure: this runs for every pose of every future.
template <typename Field>
void require_finite_pose(const v1::Pose2D& p, const Field& field, std::size_t k) {
  if (std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.yaw())) [[likely]] {
    return;
  }
  const char* part = !std::isfinite(p.x()) ? ".x" : !std::isfinite(p.y()) ? ".y" : ".yaw";
  throw InvalidArgument(at(field(), k) + part, "must be finite");
}

void require_box(const v1::BoxSize& b, const std::string& field) {
  require(std::isfinite(b.length()) && b.length() > 0, field + ".length",
          "must be finite and positive");
  require(std::isfinite(b.width()) && b.width() > 0, field + ".width",
          "must be finite and positive");
}

// Appends K validated poses, checking the count first (the "mismatched K" case).
template <typename Field>
void append_poses(const std::vector<v1::Pose2D>& poses, std::size_t steps, const Field& field,
                  std::vector<Pose>& out) {
  if (poses.size() != steps) [[unlikely]] {
    throw InvalidArgument(field(), "has " + std::to_string(poses.size()) + " poses, expected " +
                                       std::to_string(steps));
  }
  for (std::size_t k = 0; k < steps; ++k) {
    require_finite_pose(poses[k], field, k);
    out.push_back(to_core(poses[k]));
  }
}

void append_valid(const std::vector<bool>& valid, std::size_t steps, const std::string& field,
                  std::vector<std::uint8_t>& out) {
  require(valid.size() == steps, field,
          "has " + std::to_string(valid.size()) + " entries, expected " + std::to_string(steps));
  for (bool v : valid) out.push_back(v ? 1 : 0);
}

}  // namespace

v1::Pose2D to_wire(const Pose& p) {
  v1::Pose2D out;
  out.x(p.x);
  out.y(p.y);
  out.yaw(p.yaw);
  return out;
}

v1::BoxSize to_wire(const Box& b) {
  v1::BoxSize out;
  out.length(b.length);
  out.width(b.width);
  return out;
}

PlanningProblem QueryData::problem() const {
  PlanningProblem p;
  p.candidates = EgoCandidates{candidate_count, steps, candidates, ego_box};
  p.predicted = AgentFutures{futures, agent_count, steps, predicted, agent_boxes, valid};
  p.step_seconds = step_seconds;
  p.native_index = native_index;
  p.native_scores = native_scores;
  return p;
}

QueryData query_from_message(const v1::PlanningQuery& m, const QueryLimits& limits) {
  QueryData q;
  require(!m.vehicle_id().empty(), "vehicle_id", "must not be empty");
  require(!m.session_id().empty(), "session_id", "must not be empty");
  require(std::isfinite(m.plan_time()), "plan_time", "must be finite");
  require(std::isfinite(m.step_seconds()) && m.step_seconds() > 0, "step_seconds",
          "must be finite and positive");
  require_box(m.ego_box(), "ego_box");
  q.vehicle = m.vehicle_id();
  q.session = m.session_id();
  q.window = m.window_id();
  q.site = m.site();
  q.plan_time = m.plan_time();
  q.statistic = m.statistic();
  q.step_seconds = m.step_seconds();
  q.ego_box = to_core(m.ego_box());

  const auto& candidates = m.candidates();
  require(!candidates.empty(), "candidates", "must not be empty");
  require(candidates.size() <= limits.max_candidates, "candidates",
          "has " + std::to_string(candidates.size()) + " candidates, more than the limit " +
              std::to_string(limits.max_candidates));
  q.candidate_count = candidates.size();
  q.steps = candidates[0].poses().size();
  require(q.steps > 0, "candidates[0].poses", "must not be empty");
  require(q.steps <= limits.max_steps, "candidates[0].poses",
          "has " + std::to_string(q.steps) + " poses, more than the limit " +
              std::to_string(limits.max_steps));
  q.candidates.reserve(q.candidate_count * q.steps);
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    append_poses(
        candidates[c].poses(), q.steps, [c] { return at("candidates", c) + ".poses"; },
        q.candidates);
  }

  if (m.has_native_index()) {
    require(m.native_index() < q.candidate_count, "native_index",
            "must be smaller than the number of candidates");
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
  require(agents.size() <= limits.max_agents, "agents",
          "has " + std::to_string(agents.size()) + " agents, more than the limit " +
              std::to_string(limits.max_agents));
  q.agent_count = agents.size();
  const std::size_t samples = agents.empty() ? 0 : agents[0].samples().size();
  require(samples <= limits.max_samples, "agents[0].samples",
          "has " + std::to_string(samples) + " samples, more than the limit " +
              std::to_string(limits.max_samples));
  q.futures = 1 + samples;
  q.agent_boxes.reserve(q.agent_count);
  q.valid.reserve(q.agent_count * q.steps);
  for (std::size_t j = 0; j < agents.size(); ++j) {
    const std::string field = at("agents", j);
    require_box(agents[j].box(), field + ".box");
    q.agent_boxes.push_back(to_core(agents[j].box()));
    append_valid(agents[j].valid(), q.steps, field + ".valid", q.valid);
    require(agents[j].samples().size() == samples, field + ".samples",
            "has " + std::to_string(agents[j].samples().size()) + " samples, expected " +
                std::to_string(samples) + " like agents[0]");
  }
  // [f][j][k]: the nominal future first, then the joint samples.
  q.predicted.reserve(q.futures * q.agent_count * q.steps);
  for (std::size_t f = 0; f < q.futures; ++f) {
    for (std::size_t j = 0; j < agents.size(); ++j) {
      if (f == 0) {
        append_poses(
            agents[j].nominal(), q.steps, [j] { return at("agents", j) + ".nominal"; },
            q.predicted);
      } else {
        append_poses(
            agents[j].samples()[f - 1].poses(), q.steps,
            [j, f] { return at(at("agents", j) + ".samples", f - 1) + ".poses"; }, q.predicted);
      }
    }
  }
  return q;
}

AgentFutures LoggedData::futures() const {
  return AgentFutures{1, agent_count, steps, poses, boxes, valid};
}

LoggedData outcome_from_message(const v1::Outcome& m, std::size_t steps,
                                const QueryLimits& limits) {
  LoggedData out;
  out.steps = steps;
  out.agent_count = m.agents().size();
  // The outcome holds every logged agent, not only the predicted ones: allow more of them.
  const std::size_t max_agents = 16 * limits.max_agents;
  require(out.agent_count <= max_agents, "agents",
          "has " + std::to_string(out.agent_count) + " agents, more than the limit " +
              std::to_string(max_agents));
  for (std::size_t j = 0; j < out.agent_count; ++j) {
    const auto& a = m.agents()[j];
    const std::string field = at("agents", j);
    require_box(a.box(), field + ".box");
    out.boxes.push_back(to_core(a.box()));
    append_poses(
        a.poses(), steps, [&field] { return field + ".poses"; }, out.poses);
    append_valid(a.valid(), steps, field + ".valid", out.valid);
  }
  return out;
}

namespace {
std::vector<v1::Pose2D> wire_poses(const Pose* first, std::size_t count) {
  std::vector<v1::Pose2D> out;
  out.reserve(count);
  for (std::size_t k = 0; k < count; ++k) out.push_back(to_wire(first[k]));
  return out;
}
std::vector<bool> wire_valid(const std::uint8_t* first, std::size_t count) {
  std::vector<bool> out(count);
  for (std::size_t k = 0; k < count; ++k) out[k] = first[k] != 0;
  return out;
}
}  // namespace

v1::PlanningQuery to_message(const QueryData& q) {
  v1::PlanningQuery m;
  m.vehicle_id(q.vehicle);
  m.session_id(q.session);
  m.window_id(q.window);
  m.site(q.site);
  m.plan_time(q.plan_time);
  m.step_seconds(q.step_seconds);
  m.statistic(q.statistic);
  m.ego_box(to_wire(q.ego_box));
  const std::size_t K = q.steps;
  for (std::size_t c = 0; c < q.candidate_count; ++c) {
    v1::PoseSequence seq;
    seq.poses(wire_poses(q.candidates.data() + c * K, K));
    m.candidates().push_back(std::move(seq));
  }
  m.has_native_index(q.native_index.has_value());
  m.native_index(static_cast<std::uint32_t>(q.native_index.value_or(0)));
  m.native_scores(q.native_scores);
  const std::size_t J = q.agent_count;
  for (std::size_t j = 0; j < J; ++j) {
    v1::QueryAgent a;
    a.id(std::to_string(j));
    a.box(to_wire(q.agent_boxes[j]));
    a.nominal(wire_poses(q.predicted.data() + j * K, K));
    a.valid(wire_valid(q.valid.data() + j * K, K));
    for (std::size_t f = 1; f < q.futures; ++f) {
      v1::PoseSequence seq;
      seq.poses(wire_poses(q.predicted.data() + (f * J + j) * K, K));
      a.samples().push_back(std::move(seq));
    }
    m.agents().push_back(std::move(a));
  }
  return m;
}

v1::Outcome to_message(const std::string& vehicle, const std::string& session, std::uint32_t window,
                       const LoggedData& logged) {
  v1::Outcome m;
  m.vehicle_id(vehicle);
  m.session_id(session);
  m.window_id(window);
  const std::size_t K = logged.steps;
  for (std::size_t j = 0; j < logged.agent_count; ++j) {
    v1::OutcomeAgent a;
    a.id(std::to_string(j));
    a.box(to_wire(logged.boxes[j]));
    a.poses(wire_poses(logged.poses.data() + j * K, K));
    a.valid(wire_valid(logged.valid.data() + j * K, K));
    m.agents().push_back(std::move(a));
  }
  return m;
}

}  // namespace clearcert::evaluator
