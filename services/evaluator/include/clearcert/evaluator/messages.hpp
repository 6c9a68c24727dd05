// The DDS boundary: PlanningQuery and Outcome messages validated and turned into core data.
//
// A received query is read in place: view_query checks every field the message can get wrong
// except its poses (is_valid, geometry.hpp), and returns spans over the message's flat pose arrays
// (the wire layout of idl/clearcert/v2 is the core's layout). The poses are checked where
// they are first read, in the margin kernel's first pass; certify_query turns the core's
// error into the message's field (invalid_pose_error). Every failure is an InvalidArgument
// naming the field the way the IDL spells it ("candidate_count", "futures[1234]",
// "agents[2].box.width") — the evaluator answers it with INVALID_QUERY.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "clearcert/error.hpp"
#include "clearcert/evaluation.hpp"
#include "clearcert/evaluator/config.hpp"
#include "clearcert/v2/outcome.h"
#include "clearcert/v2/query.h"

namespace clearcert::evaluator {

// A validated query. Its pose spans view the message (or QueryData) it was made from, which
// must outlive it.
struct QueryView {
  std::string vehicle;
  std::string planner;  // planner_fingerprint, validated
  std::string session;
  std::uint32_t window = 0;
  std::string site;
  double plan_time = 0;
  std::string statistic;  // as requested; empty = every pipeline
  double step_seconds = 0.1;
  Box ego_box{};
  std::size_t candidate_count = 0;
  std::size_t steps = 0;
  std::span<const Pose> candidates;  // [c][k]
  std::size_t agent_count = 0;
  std::size_t futures = 0;          // 1 + N
  std::vector<Box> agent_boxes;     // [j]
  std::span<const Pose> predicted;  // [f][j][k]
  std::vector<std::uint8_t> valid;  // [j][k]
  std::optional<std::size_t> native_index;
  std::span<const double> native_scores;

  PlanningProblem problem() const;
};

// Throws InvalidArgument for any malformed or over-limit field (pose finiteness aside).
QueryView view_query(const v2::PlanningQuery& message, const QueryLimits& limits);

// The error naming the first invalid pose of `query` the kernel reads (every candidate pose,
// every present agent pose) as the message's field, e.g. "futures[1234]: must be finite
// (future 3, agent 2, step 7, yaw)"; nullopt when every such pose is valid.
std::optional<InvalidArgument> invalid_pose_error(const QueryView& query);

// A query as a planner builds it, owning its data.
struct QueryData {
  std::string vehicle;
  std::string planner;  // planner_fingerprint
  std::string session;
  std::uint32_t window = 0;
  std::string site;
  double plan_time = 0;
  std::string statistic;
  double step_seconds = 0.1;
  Box ego_box{};
  std::size_t candidate_count = 0;
  std::size_t steps = 0;
  std::vector<Pose> candidates;  // [c][k]
  std::size_t agent_count = 0;
  std::size_t futures = 0;          // 1 + N
  std::vector<Box> agent_boxes;     // [j]
  std::vector<Pose> predicted;      // [f][j][k]
  std::vector<std::uint8_t> valid;  // [j][k]
  std::optional<std::size_t> native_index;
  std::vector<double> native_scores;
};

// The realized side: every logged agent over `steps` steps (F = 1), owning its poses.
struct LoggedData {
  std::size_t agent_count = 0;
  std::size_t steps = 0;
  std::vector<Box> boxes;
  std::vector<Pose> poses;          // [j][k]
  std::vector<std::uint8_t> valid;  // [j][k]

  AgentFutures futures() const;
};

// `steps` is the K of the query this outcome answers. Checks every present pose.
LoggedData outcome_from_message(const v2::Outcome& message, std::size_t steps,
                                const QueryLimits& limits);

// The planner's side: view_query(to_message(q)) holds exactly q's values.
v2::PlanningQuery to_message(const QueryData& query);
v2::Outcome to_message(const std::string& vehicle, const std::string& session, std::uint32_t window,
                       const LoggedData& logged);

inline Box to_core(const v2::BoxSize& b) { return {b.length(), b.width()}; }
v2::BoxSize to_wire(const Box& b);

}  // namespace clearcert::evaluator
