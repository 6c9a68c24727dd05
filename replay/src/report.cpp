#include "clearcert/replay/report.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "clearcert/error.hpp"
#include "clearcert/replay/map_pipeline.hpp"
#include "format.hpp"
#include "report_common.hpp"

namespace clearcert::replay {
namespace {

// The planner identity of the pipeline that ran (the map mode as run_study resolved it).
std::string ran_planner_fingerprint(const StudyResult& r, ReplayConfig config) {
  config.scenario.maps.mode = r.maps;
  return planner_fingerprint(planner_config(config));
}

}  // namespace

std::string results_json(const StudyResult& r, const ReplayConfig& config) {
  ordered_json j;
  j["tool"] = "clearcert replay";
  j["data"] = data_source_json(r.data);
  j["data"].update(ordered_json{{"recordings", r.recordings},
                                {"sessions_total", r.sessions_total},
                                {"sessions_eligible", r.sessions_eligible},
                                {"windows", r.windows},
                                {"skipped_tracks", r.skipped_tracks},
                                {"skipped_rows", r.skipped_rows}});
  ordered_json protocol = {{"seed", config.seed},
                           {"rho", config.rho},
                           {"etas", config.etas},
                           {"repeated_splits", config.repeated_splits},
                           {"samples", config.scenario.predictor.samples},
                           {"max_agents", config.scenario.predictor.max_agents},
                           {"eligibility_radius", config.scenario.eligibility.radius},
                           {"windows_every_second", config.scenario.sessions.every_second},
                           {"sessions_mode", session_mode_name(config.scenario.sessions.mode)}};
  protocol["alpha"] = config.margin.alpha;
  protocol["selector"] = selector_name(config.selector.kind);
  protocol["gate"] = config.selector.gate;
  // The planner that ran: "off" = the map-less pipeline, "on" = the map-aware one.
  protocol["maps"] = map_mode_name(r.maps);
  if (r.maps == MapMode::kOn) protocol["routes"] = r.route_sources;
  j["protocol"] = protocol;
  ordered_json fp = ordered_json::object();
  for (std::size_t i = 0; i < r.statistics.size(); ++i) fp[r.statistics[i]] = r.fingerprints[i];
  j["planner_fingerprint"] = ran_planner_fingerprint(r, config);
  j["fingerprints"] = fp;
  j["sessions"] = {{"calibration", r.split.calibration.size()}, {"test", r.split.test.size()}};
  j["results"] = table_json(r.table);
  ordered_json sites = ordered_json::array();
  for (const auto& s : r.sites) {
    std::size_t n_cal = s.rows.empty() ? 0 : s.rows.front().n_calibration;
    std::size_t n_test = s.rows.empty() ? 0 : s.rows.front().n_test;
    sites.push_back({{"site", s.site},
                     {"sessions", {{"calibration", n_cal}, {"test", n_test}}},
                     {"results", table_json(s.rows)}});
  }
  j["per_site"] = sites;
  ordered_json dis = ordered_json::array();
  for (const auto& d : r.disagreement) {
    ordered_json row = {{"statistic", d.statistic},
                        {"site", d.site.empty() ? "all" : d.site},
                        {"rate", d.rate.value},
                        {"differ", d.rate.successes},
                        {"windows", d.rate.trials}};
    row.update(interval_json(d.rate, d.interval));
    dis.push_back(row);
  }
  j["disagreement"] = dis;
  j["repeated_splits"] = repeated_splits_json(r.repeated);
  ordered_json curve = ordered_json::array();
  for (const auto& c : r.curve) {
    curve.push_back({{"statistic", c.statistic},
                     {"eta", c.eta},
                     {"target", 1.0 - c.eta},
                     {"q_hat", number(c.q_hat)},
                     {"coverage", proportion(c.coverage)}});
  }
  j["coverage_curve"] = curve;
  ordered_json tail = ordered_json::array();
  for (const auto& t : r.tail) {
    tail.push_back({{"statistic", t.statistic},
                    {"eta", t.eta},
                    {"windows_above_q_hat", t.windows},
                    {"closest_unpredicted", t.unpredicted},
                    {"closest_absent_at_plan", t.absent_at_plan}});
  }
  j["tail_attribution"] = tail;
  return j.dump(2) + "\n";
}

std::string residuals_csv(const StudyResult& r) {
  std::ostringstream o;
  o << "session,site,window,statistic,fingerprint,selected,native,m_hat,realized_hc,d_star,"
       "residual,split,plan_time,fallback,closest_agent,closest_predicted\n";
  for (const auto& x : r.rows) {
    o << x.session << ',' << x.site << ',' << x.window << ',' << x.statistic << ',' << x.fingerprint
      << ',' << x.selected << ',' << (x.native ? std::to_string(*x.native) : std::string()) << ','
      << format::shortest(x.m_hat) << ',' << format::shortest(x.realized_hc) << ','
      << format::shortest(x.d_star) << ',' << format::shortest(x.residual) << ',' << x.split << ','
      << format::shortest(x.plan_time) << ',' << (x.fallback ? 1 : 0) << ',' << x.closest_agent
      << ',' << (x.closest_predicted ? 1 : 0) << '\n';
  }
  return o.str();
}

std::string report_markdown(const StudyResult& r, const ReplayConfig& config) {
  std::ostringstream o;
  o << "# clearcert replay — the paper's Table I on " << r.data.describe() << "\n\n";
  if (r.data.simulated()) {
    o << "The traffic is simulated by SUMO (`clearcert simulate`), not recorded: these numbers "
         "say how the method behaves on SUMO's drivers, not on real ones.\n\n";
  }
  o << "Recordings: " << r.recordings
    << (config.scenario.sessions.mode == SessionMode::kPerRecording
            ? "; sessions (one per recording): "
            : "; complete 30 s sessions: ")
    << r.sessions_total << "; eligible sessions: " << r.sessions_eligible
    << "; windows: " << r.windows << "; skipped tracks: " << r.skipped_tracks << ".\n";
  o << "Split (seed " << config.seed << "): " << r.split.calibration.size() << " calibration and "
    << r.split.test.size()
    << " test sessions, session-disjoint. ρ = " << format::shortest(config.rho)
    << ". Planner identity `" << ran_planner_fingerprint(r, config) << "`; pipeline fingerprints:";
  for (std::size_t i = 0; i < r.statistics.size(); ++i) {
    o << " " << r.statistics[i] << " `" << r.fingerprints[i] << "`";
  }
  o << ".\n\n## Table I\n\n" << format_table_one(r.table) << "\n";

  o << table_one_intervals_markdown(r.table) << "\n";
  // What the Must-show asks, stated from the numbers rather than asserted.
  o << "Checks on this split:\n\n" << coverage_checks_markdown(r.table);
  for (double eta : config.etas) {
    const TableRow* nominal = nullptr;
    for (const auto& row : r.table) {
      if (row.eta == eta && row.statistic == "nominal") nominal = &row;
    }
    if (!nominal) continue;
    for (const auto& row : r.table) {
      if (row.eta != eta || row.statistic == "nominal") continue;
      o << "- η = " << format::fixed(eta, 2) << ": q̂(" << row.statistic
        << ") = " << format::fixed(row.q_hat, 2) << (row.q_hat < nominal->q_hat ? " < " : " ≥ ")
        << "q̂(nominal) = " << format::fixed(nominal->q_hat, 2)
        << (row.q_hat < nominal->q_hat ? "" : " — CVaR does NOT need a smaller correction here")
        << ".\n";
    }
  }

  o << "\n## Within-site (each site calibrated and tested on its own sessions)\n\n";
  std::vector<TableRow> site_rows;
  for (const auto& s : r.sites) site_rows.insert(site_rows.end(), s.rows.begin(), s.rows.end());
  o << "Over each site's own test sessions. " << table_one_intervals_markdown(site_rows) << "\n";
  o << "| Site | Statistic | η | q̂ [m] | Exact cov. | Cert. rate | Unit FC | n cal / test |\n";
  o << "|---|---|---|---|---|---|---|---|\n";
  for (const auto& s : r.sites) {
    for (const auto& row : s.rows) {
      o << "| " << s.site << " | " << row.statistic << " | " << format::fixed(row.eta, 2) << " | "
        << format::fixed(row.q_hat, 2) << " | " << format::proportion(row.metrics.coverage) << " | "
        << format::proportion(row.metrics.certificate_rate) << " | "
        << format::proportion(row.metrics.false_certification) << " | " << row.n_calibration
        << " / " << row.n_test << " |\n";
    }
  }

  o << "\n## Disagreement with the PDM-style native selector (all windows)\n\n";
  std::vector<RateInterval> intervals;
  for (const auto& d : r.disagreement) intervals.push_back(d.interval);
  o << "95 % intervals, over each row's sessions: " << intervals_markdown(intervals) << "\n\n";
  o << "| Statistic | Site | Differ / windows | Rate [95 % CI] |\n|---|---|---|---|\n";
  for (const auto& d : r.disagreement) {
    o << "| " << d.statistic << " | " << (d.site.empty() ? "all" : d.site) << " | "
      << d.rate.successes << " / " << d.rate.trials << " | " << format::proportion(d.rate)
      << " |\n";
  }

  o << "\n## Validity over " << config.repeated_splits << " random session splits\n\n";
  o << "Theorem 1 bounds the coverage averaged over splits by [1 − η, 1 − η + 1/(n+1)].\n\n";
  o << repeated_splits_markdown(r.repeated);

  o << "\n## Who realizes the clearance where the residual exceeds q̂ (all sessions)\n\n";
  o << "| Statistic | η | Windows with s > q̂ | Closest agent not predicted | of which absent at t "
       "= 0 "
       "|\n|---|---|---|---|---|\n";
  for (const auto& t : r.tail) {
    o << "| " << t.statistic << " | " << format::fixed(t.eta, 2) << " | " << t.windows << " | "
      << t.unpredicted << " | " << t.absent_at_plan << " |\n";
  }
  o << "\n## Coverage against target (primary split)\n\n![coverage](coverage.svg)\n\n";
  o << "| Statistic | 1 − η | q̂ [m] | Exact cov. [95 % CI] |\n|---|---|---|---|\n";
  for (const auto& c : r.curve) {
    o << "| " << c.statistic << " | " << format::fixed(1.0 - c.eta, 2) << " | "
      << format::fixed(c.q_hat, 3) << " | " << format::proportion(c.coverage) << " |\n";
  }
  return o.str();
}

void write_outputs(const StudyResult& result, const ReplayConfig& config,
                   const std::filesystem::path& out_dir) {
  // Everything is rendered before anything is written.
  const std::string json = results_json(result, config);
  const std::string md = report_markdown(result, config);
  const std::string csv = residuals_csv(result);
  const std::string svg = coverage_svg(result);
  // Always the same four names: none of an earlier run can be left stale.
  write_output_set(
      out_dir,
      {{"residuals.csv", csv}, {"coverage.svg", svg}, {"report.md", md}, {"results.json", json}});
}

}  // namespace clearcert::replay
