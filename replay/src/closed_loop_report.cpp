#include "clearcert/replay/closed_loop_report.hpp"

#include <cmath>
#include <set>
#include <sstream>

#include "clearcert/error.hpp"
#include "clearcert/replay/closed_loop_svg.hpp"
#include "format.hpp"
#include "report_common.hpp"

namespace clearcert::replay {
namespace {

struct MetricLabel {
  const char* key;
  const char* label;
  int digits;
};
constexpr MetricLabel kLabels[] = {
    {"minimum_clearance", "Minimum clearance [m]", 3},
    {"p5_clearance", "5th-percentile clearance [m]", 3},
    {"overlap_exposure", "Overlap exposure", 4},
    {"exposure_below_0.5m", "Exposure below 0.5 m", 4},
    {"exposure_below_1m", "Exposure below 1.0 m", 4},
};

const MetricLabel& label_of(const std::string& key) {
  for (const MetricLabel& l : kLabels) {
    if (key == l.key) return l;
  }
  return kLabels[0];
}

std::string signed_fixed(double v, int digits) {
  const std::string s = format::fixed(v, digits);
  return (s[0] == '-' || s == format::fixed(0.0, digits)) ? s : "+" + s;
}

std::string case_file(const ClosedLoopCase& c) { return "case-" + c.kind + ".svg"; }

std::string finite_or_empty(double v) { return std::isfinite(v) ? format::shortest(v) : ""; }

}  // namespace

std::string format_closed_loop_table(const ClosedLoopResult& r) {
  std::ostringstream o;
  o << "| Metric | Native | Proposed | Difference [95 % CI] |\n|---|---|---|---|\n";
  for (const auto& m : r.diagnostic) {
    const MetricLabel& l = label_of(m.name);
    const PairedDifference& d = m.value;
    o << "| " << l.label << " | " << format::fixed(d.native_mean, l.digits) << " | "
      << format::fixed(d.proposed_mean, l.digits) << " | " << signed_fixed(d.difference, l.digits)
      << " [" << signed_fixed(d.lower, l.digits) << ", " << signed_fixed(d.upper, l.digits)
      << "] |\n";
  }
  return o.str();
}

std::string closed_loop_results_json(const ClosedLoopResult& r, const ClosedLoopConfig& config) {
  const ReplayConfig& rc = config.replay;
  ordered_json j;
  j["tool"] = "clearcert closed-loop";
  j["data"] = data_source_json(r.data);
  j["data"].update(ordered_json{{"recordings", r.recordings},
                                {"sessions_total", r.sessions_total},
                                {"sessions_rolled_out", r.sessions.size()},
                                {"windows", r.windows},
                                {"eligible_windows", r.eligible_windows},
                                {"skipped_tracks", r.skipped_tracks},
                                {"skipped_rows", r.skipped_rows}});
  const VehicleLimits& v = config.vehicle;
  j["protocol"] = {{"seed", rc.seed},
                   {"rho", rc.rho},
                   {"etas", rc.etas},
                   {"repeated_splits", rc.repeated_splits},
                   {"samples", rc.scenario.predictor.samples},
                   {"max_agents", rc.scenario.predictor.max_agents},
                   {"eligibility_radius", rc.scenario.eligibility.radius},
                   {"alpha", rc.margin.alpha},
                   {"rollout_seconds", config.rollout_seconds},
                   {"replan_seconds", config.replan_seconds},
                   {"tracking", tracking_model_name(config.tracking)},
                   {"vehicle",
                    {{"wheelbase_fraction", v.wheelbase_fraction},
                     {"max_acceleration", v.max_acceleration},
                     {"max_deceleration", v.max_deceleration},
                     {"max_steering", v.max_steering},
                     {"max_steering_rate", v.max_steering_rate},
                     {"lookahead_seconds", v.lookahead_seconds},
                     {"min_lookahead", v.min_lookahead},
                     {"substeps", v.substeps}}},
                   {"selector", selector_name(SelectorKind::kIntervention)},
                   {"gate_statistic", statistic_name(config.gate_statistic)},
                   {"gate", config.gate},
                   {"bootstrap_resamples", config.bootstrap_resamples}};
  j["planner_fingerprint"] = r.planner_fingerprint;
  ordered_json fp = ordered_json::object();
  for (std::size_t i = 0; i < r.statistics.size(); ++i) fp[r.statistics[i]] = r.fingerprints[i];
  j["fingerprints"] = fp;

  ordered_json table = ordered_json::array();
  for (const auto& m : r.diagnostic) {
    const PairedDifference& d = m.value;
    table.push_back({{"metric", m.name},
                     {"native", d.native_mean},
                     {"proposed", d.proposed_mean},
                     {"difference", d.difference},
                     {"ci95", {d.lower, d.upper}},
                     {"sessions", d.sessions},
                     {"resamples", d.resamples}});
  }
  j["diagnostic"] = {{"windows", r.windows},
                     {"retained", proportion(r.retained, r.retained_interval)},
                     {"fallback_windows", r.fallback_windows},
                     {"sessions", r.sessions.size()},
                     {"sessions_without_override", r.sessions_without_override},
                     {"sessions_with_agents", r.clearance_sessions},
                     {"collisions",
                      {{"native", r.collisions_native},
                       {"proposed", r.collisions_proposed},
                       {"native_at_fault", r.at_fault_native},
                       {"proposed_at_fault", r.at_fault_proposed}}},
                     {"progress_vs_log",
                      {{"native", r.progress_native},
                       {"proposed", r.progress_proposed},
                       {"sessions", r.progress_sessions}}},
                     {"table", table}};
  j["sessions"] = {{"calibration", r.split.calibration.size()}, {"test", r.split.test.size()}};
  j["certificate"] = table_json(r.certificate);
  j["repeated_splits"] = repeated_splits_json(r.repeated);
  ordered_json cases = ordered_json::array();
  for (const auto& c : r.cases) {
    cases.push_back({{"kind", c.kind},
                     {"session", c.session},
                     {"frame", c.frame},
                     {"time", static_cast<double>(c.frame) * rc.scenario.proposals.step_seconds},
                     {"native_clearance", number(c.native_clearance[c.frame])},
                     {"proposed_clearance", number(c.proposed_clearance[c.frame])},
                     {"closest_agent", c.closest_agent},
                     {"figure", case_file(c)}});
  }
  j["cases"] = cases;
  return j.dump(2) + "\n";
}

std::string closed_loop_report_markdown(const ClosedLoopResult& r, const ClosedLoopConfig& config) {
  const ReplayConfig& rc = config.replay;
  std::ostringstream o;
  o << "# clearcert closed-loop — the paper's closed-loop diagnostic and a closed-loop "
       "certificate on "
    << r.data.describe() << "\n\n";
  o << "Per session the ego starts from the logged state of the vehicle drawn at the session's "
       "first eligible slot and is driven for "
    << format::shortest(config.rollout_seconds) << " s, replanning every "
    << format::shortest(config.replan_seconds) << " s and executing the selected trajectory "
    << "through the " << tracking_model_name(config.tracking)
    << " tracking model; other agents replay their logs. Both policies run on the same "
    << r.sessions.size() << " sessions (of " << r.sessions_total << ", " << r.recordings
    << " recordings): native (the PDM-style selector) and the intervention rule gated on "
    << statistic_name(config.gate_statistic) << " m̂ ≥ " << format::shortest(config.gate) << ".\n\n";
  if (r.skipped_tracks) {
    o << "Skipped as malformed: " << r.skipped_tracks << " tracks (" << r.skipped_rows
      << " rows).\n\n";
  }
  o << "Planner fingerprint `" << r.planner_fingerprint << "`; pipelines:";
  for (std::size_t i = 0; i < r.statistics.size(); ++i) {
    o << (i ? "," : "") << " " << r.statistics[i] << " `" << r.fingerprints[i] << "`";
  }
  o << ".\n\n## Safety clearance diagnostic\n\n";
  o << "Executed exact OBB clearance d* against every logged agent, per session (frames with an "
       "agent), averaged over the "
    << (r.diagnostic.empty() ? 0 : r.diagnostic.front().value.sessions)
    << " sessions; exposure is the share of frames below the threshold. Difference = proposed − "
       "native with a paired bootstrap 95 % interval over sessions ("
    << config.bootstrap_resamples << " resamples).\n\n";
  o << format_closed_loop_table(r) << "\n";
  o << "| | Native | Proposed |\n|---|---|---|\n";
  o << "| Windows where the native proposal is kept [95 % CI] | — | " << r.retained.successes
    << " / " << r.retained.trials << " (" << format::fixed(100.0 * r.retained.value, 1) << " % ["
    << format::fixed(100.0 * r.retained.lower, 1) << ", "
    << format::fixed(100.0 * r.retained.upper, 1) << "]) |\n";
  o << "| Sessions without override | — | " << r.sessions_without_override << " / "
    << r.sessions.size() << " |\n";
  o << "| Windows where no candidate passed the gate (violation recorded) | — | "
    << r.fallback_windows << " |\n";
  o << "| Sessions with a collision (d* < 0 at some frame) | " << r.collisions_native << " | "
    << r.collisions_proposed << " |\n";
  o << "| of which the ego is at fault at the first overlap (it moves, the agent is not behind "
       "it) | "
    << r.at_fault_native << " | " << r.at_fault_proposed << " |\n";
  o << "| Progress along the route relative to the log (mean over " << r.progress_sessions
    << " sessions) | " << format::fixed(r.progress_native, 3) << " | "
    << format::fixed(r.progress_proposed, 3) << " |\n\n";
  o << "The interval of the windows kept: " << intervals_markdown({&r.retained_interval, 1})
    << " These are descriptive integration diagnostics, as in the paper: the intervention's "
       "zero-margin gate is uncalibrated.\n\n";

  o << "## Closed-loop certificate\n\n";
  o << "The frozen rollout policy (the intervention rule, its gate and the tracking model) is "
       "calibrated over sessions: window w scores s_w = m̂_w − h_c(executed path over the "
       "horizon after w, logged agents), a session scores the maximum over its "
    << "eligible windows, and q̂ comes from the " << r.split.calibration.size()
    << " calibration sessions as in Theorem 1 (docs/math.md, \"Closed-loop certificate\"). "
       "Metrics on the "
    << r.split.test.size() << " test sessions (" << r.eligible_windows
    << " eligible windows in all); rho = " << format::shortest(rc.rho) << ".\n\n";
  o << format_table_one(r.certificate) << "\n" << table_one_intervals_markdown(r.certificate);
  o << "\nChecks on this split (Theorem 1 bounds the coverage in expectation over splits, not on "
       "each):\n\n"
    << coverage_checks_markdown(r.certificate);
  o << "\n### Validity over " << rc.repeated_splits << " random session splits\n\n";
  o << repeated_splits_markdown(r.repeated);
  o << "\n## Illustrated cases\n\n";
  if (r.cases.empty()) o << "No session had an override, so there is no case to show.\n";
  for (const auto& c : r.cases) {
    o << "- **" << c.kind << "** — " << c.session << ", frame " << c.frame << ": d* "
      << format::fixed(c.native_clearance[c.frame], 2) << " m native, "
      << format::fixed(c.proposed_clearance[c.frame], 2) << " m proposed.\n\n  ![" << c.kind << "]("
      << case_file(c) << ")\n";
  }
  return o.str();
}

std::string closed_loop_windows_csv(const ClosedLoopResult& r, const ClosedLoopConfig&) {
  std::ostringstream o;
  o << "session,site,window,frame,plan_time,eligible,native,selected,retained,fallback,"
       "clearance_native,clearance_proposed,realized_hc,d_star";
  for (const auto& s : r.statistics) o << ",m_hat_" << s << ",residual_" << s;
  o << ",split\n";
  std::set<std::string> calibration(r.split.calibration.begin(), r.split.calibration.end());
  std::set<std::string> test(r.split.test.begin(), r.split.test.end());
  for (const auto& s : r.sessions) {
    const char* split = calibration.count(s.session) ? "calibration"
                        : test.count(s.session)      ? "test"
                                                     : "";
    for (const auto& w : s.windows) {
      o << s.session << ',' << s.site << ',' << w.index << ',' << w.frame << ','
        << format::shortest(w.plan_time) << ',' << (w.eligible ? 1 : 0) << ',' << w.native << ','
        << w.selected << ',' << (w.selected == w.native ? 1 : 0) << ',' << (w.fallback ? 1 : 0)
        << ',' << finite_or_empty(w.clearance_native) << ','
        << finite_or_empty(w.clearance_proposed) << ',' << finite_or_empty(w.realized_hc) << ','
        << finite_or_empty(w.d_star);
      for (std::size_t i = 0; i < w.m_hat.size(); ++i) {
        o << ',' << finite_or_empty(w.m_hat[i]) << ','
          << (w.eligible ? format::shortest(window_residual(w.m_hat[i], w.realized_hc)) : "");
      }
      o << ',' << (w.eligible ? split : "") << '\n';
    }
  }
  return o.str();
}

void write_closed_loop_outputs(const ClosedLoopResult& result, const ClosedLoopConfig& config,
                               const std::filesystem::path& out_dir) {
  const std::string json = closed_loop_results_json(result, config);
  const std::string md = closed_loop_report_markdown(result, config);
  const std::string csv = closed_loop_windows_csv(result, config);
  std::vector<OutputFile> files{{"windows.csv", csv}};
  for (const auto& c : result.cases) files.push_back({case_file(c), closed_loop_case_svg(c)});
  files.push_back({"report.md", md});
  files.push_back({"results.json", json});
  // The case figures vary with the data: an earlier run's that this one lacks must go.
  write_output_set(out_dir, files, [](const std::string& name) {
    return name.starts_with("case-") && name.ends_with(".svg");
  });
}

}  // namespace clearcert::replay
