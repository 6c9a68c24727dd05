#include "replay_planner.hpp"

#include <algorithm>

#include "clearcert/replay/sessions.hpp"

namespace clearcert::replay_planner {

evaluator::QueryData query_data(const replay::QueryScenario& s, const std::string& vehicle,
                                const std::string& planner) {
  evaluator::QueryData q;
  q.vehicle = vehicle;
  q.planner = planner;
  q.session = s.session;
  q.window = s.window;
  q.site = s.site;
  q.plan_time = s.plan_time;
  q.step_seconds = s.step_seconds;
  q.ego_box = s.ego_box;
  q.candidate_count = s.candidate_count;
  q.steps = s.steps;
  q.candidates = s.candidates;
  q.agent_count = s.agent_ids.size();
  q.futures = s.futures;
  q.agent_boxes = s.agent_boxes;
  q.predicted = s.predicted;
  q.valid = s.predicted_valid;
  q.native_index = s.native_index;
  q.native_scores = s.native_scores;
  return q;
}

evaluator::LoggedData logged_data(const replay::OutcomeScenario& o) {
  evaluator::LoggedData l;
  l.agent_count = o.agent_ids.size();
  l.steps = o.steps;
  l.boxes = o.agent_boxes;
  l.poses = o.poses;
  l.valid = o.valid;
  return l;
}

std::vector<std::string> eligible_sessions(const std::filesystem::path& data_dir,
                                           const replay::ScenarioConfig& config,
                                           const replay::LoadOptions& load) {
  std::vector<std::string> ids;
  for (const auto& file : replay::find_track_files(data_dir)) {
    const replay::Recording rec = replay::load_recording(file, load);
    for (const replay::Session& s : replay::split_recording(rec, config.sessions)) {
      const auto frames = replay::slot_frames(s, rec, config.sessions);
      for (std::uint32_t w = 0; w < frames.size(); ++w) {
        if (replay::choose_ego(rec, s, w, frames[w], config)) {
          ids.push_back(s.id);
          break;
        }
      }
    }
  }
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  return ids;
}

replay::ResidualRow residual_row(const v2::ResidualReport& r, const std::string& split) {
  replay::ResidualRow row;
  row.session = r.session_id();
  row.site = r.site();
  row.window = r.window_id();
  row.plan_time = r.plan_time();
  row.statistic = r.statistic();
  row.fingerprint = r.fingerprint();
  row.selected = r.selected_index();
  row.m_hat = r.plan_time_margin();
  row.realized_hc = r.realized_certified_margin();
  row.d_star = r.realized_signed_distance();
  row.residual = r.residual();
  row.split = split;
  return row;
}

}  // namespace clearcert::replay_planner
