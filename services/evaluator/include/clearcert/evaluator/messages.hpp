// The DDS boundary: PlanningQuery and Outcome messages validated and turned into owning core
// data. Everything a message can get wrong is checked here, before any evaluation, and
// reported as InvalidArgument naming the field the way the IDL spells it
// ("candidates[3].poses[7].yaw", "agents[2].samples") — the evaluator maps that to a
// Certificate with status INVALID_QUERY.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "clearcert/evaluation.hpp"
#include "clearcert/evaluator/config.hpp"
#include "clearcert/v1/outcome.h"
#include "clearcert/v1/query.h"

namespace clearcert::evaluator {

struct QueryData {
  std::string vehicle;
  std::string session;
  std::uint32_t window = 0;
  std::string site;
  double plan_time = 0;
  std::string statistic;  // as requested; empty = every pipeline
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

  PlanningProblem problem() const;  // views into this struct
};

// Throws InvalidArgument for any malformed or over-limit field.
QueryData query_from_message(const v1::PlanningQuery& message, const QueryLimits& limits);

// The realized side: every logged agent over `steps` steps (F = 1).
struct LoggedData {
  std::size_t agent_count = 0;
  std::size_t steps = 0;
  std::vector<Box> boxes;
  std::vector<Pose> poses;          // [j][k]
  std::vector<std::uint8_t> valid;  // [j][k]

  AgentFutures futures() const;
};

// `steps` is the K of the query this outcome answers.
LoggedData outcome_from_message(const v1::Outcome& message, std::size_t steps,
                                const QueryLimits& limits);

// The inverse, for planners: query_from_message(to_message(q)) reproduces q exactly.
v1::PlanningQuery to_message(const QueryData& query);
v1::Outcome to_message(const std::string& vehicle, const std::string& session, std::uint32_t window,
                       const LoggedData& logged);

// Core ↔ wire value types (shared with the planner side).
inline Pose to_core(const v1::Pose2D& p) { return {p.x(), p.y(), p.yaw()}; }
inline Box to_core(const v1::BoxSize& b) { return {b.length(), b.width()}; }
v1::Pose2D to_wire(const Pose& p);
v1::BoxSize to_wire(const Box& b);

}  // namespace clearcert::evaluator
