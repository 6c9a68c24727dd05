// The example planner's pieces (clearcert-replay-planner, a client of the evaluator): recorded
// windows of the replay library turned into PlanningQuery / Outcome messages carrying the
// planner identity planner_fingerprint(replay::planner_config(config)), the session split it
// replays in two phases, and residual reports turned back into the replay's rows, so that the demo
// prints Table I with the replay's own formatter from what came over DDS and gRPC.
#pragma once

#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "clearcert/evaluator/messages.hpp"
#include "clearcert/replay/scenario.hpp"
#include "clearcert/replay/study.hpp"
#include "clearcert/v2/residual.h"

namespace clearcert::replay_planner {

// Exact copies of the scenario's values (no rounding: the demo's numbers must equal the
// replay's).
evaluator::QueryData query_data(const replay::QueryScenario& scenario, const std::string& vehicle,
                                const std::string& planner);
evaluator::LoggedData logged_data(const replay::OutcomeScenario& outcome);

// The ids of every session with at least one eligible window — the set `clearcert replay`
// splits — found without building predictions (choose_ego over each session's slots).
std::vector<std::string> eligible_sessions(const std::filesystem::path& data_dir,
                                           const replay::ScenarioConfig& config,
                                           const replay::LoadOptions& load);

// A residual report as a row of the replay's residuals.csv (no native index: the selector
// of the study does not use it).
replay::ResidualRow residual_row(const v2::ResidualReport& report, const std::string& split);

}  // namespace clearcert::replay_planner
