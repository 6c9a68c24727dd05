#include "clearcert/replay/study.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "clearcert/error.hpp"
#include "clearcert/evaluation.hpp"
#include "clearcert/fingerprint.hpp"
#include "clearcert/held_out.hpp"
#include "clearcert/replay/map_lookup.hpp"
#include "clearcert/replay/map_pipeline.hpp"
#include "clearcert/rng.hpp"
#include "format.hpp"
#include "workers.hpp"

namespace clearcert::replay {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

std::vector<std::string> fingerprints_of(const ReplayConfig& config) {
  std::vector<std::string> out;
  for (const auto& st : config.statistics) {
    out.push_back(pipeline_fingerprint(config, st));
  }
  return out;
}

// The outcome agent with the smallest certified margin against the selected trajectory.
struct Closest {
  std::optional<std::size_t> index;
};
Closest closest_agent(std::span<const Pose> selected, const Box& ego_box,
                      const OutcomeScenario& outcome, const MarginParams& margin) {
  Closest out;
  double best = std::numeric_limits<double>::infinity();
  const std::size_t K = outcome.steps;
  for (std::size_t j = 0; j < outcome.agent_ids.size(); ++j) {
    const AgentFutures one{1,
                           1,
                           K,
                           std::span<const Pose>(outcome.poses).subspan(j * K, K),
                           std::span<const Box>(outcome.agent_boxes).subspan(j, 1),
                           std::span<const std::uint8_t>(outcome.valid).subspan(j * K, K)};
    const double m = trajectory_certified_margin(selected, ego_box, one, margin);
    if (m < best) {
      best = m;
      out.index = j;
    }
  }
  return out;
}

std::vector<ResidualRow> evaluate(const Window& window, const ReplayConfig& config,
                                  const std::vector<std::string>& fingerprints, StageTimes* times) {
  const QueryScenario& q = window.query;
  const PlanningProblem problem = q.problem();
  auto t0 = Clock::now();
  const CandidateMargins margins = candidate_margins(problem, config.margin);
  if (times) times->margins += seconds_since(t0);
  const AgentFutures logged = window.outcome.logged();
  std::vector<ResidualRow> rows;
  for (std::size_t i = 0; i < config.statistics.size(); ++i) {
    t0 = Clock::now();
    const EvaluationSettings settings{config.statistics[i], config.margin, config.selector};
    const QueryEvaluation e = select_from_margins(problem, margins, settings);
    if (times) times->selection += seconds_since(t0);
    t0 = Clock::now();
    const std::size_t sel = e.selection.index;
    const double m_hat = e.plan_time_margins[sel];
    const RealizedMargins r =
        realized_margins(problem.candidates.poses.subspan(sel * q.steps, q.steps), q.ego_box,
                         logged, config.margin, m_hat);
    const Closest closest = closest_agent(problem.candidates.poses.subspan(sel * q.steps, q.steps),
                                          q.ego_box, window.outcome, config.margin);
    if (times) times->realized += seconds_since(t0);
    ResidualRow row;
    row.session = q.session;
    row.site = q.site;
    row.window = q.window;
    row.plan_time = q.plan_time;
    row.statistic = statistic_name(config.statistics[i]);
    row.fingerprint = fingerprints[i];
    row.selected = sel;
    row.native = q.native_index;
    row.fallback = e.selection.fallback;
    row.m_hat = m_hat;
    row.realized_hc = r.certified_margin;
    row.d_star = r.signed_distance;
    row.residual = r.residual;
    if (closest.index) {
      const std::size_t j = *closest.index;
      row.closest_agent = window.outcome.agent_ids[j];
      row.closest_predicted =
          std::find(q.agent_ids.begin(), q.agent_ids.end(), row.closest_agent) != q.agent_ids.end();
      row.closest_present_at_plan = window.outcome.valid[j * window.outcome.steps] != 0;
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

// Rows of one statistic in core form: units numbered by session in sorted order.
struct UnitRows {
  std::vector<UnitResidual> residuals;
  std::vector<TestWindow> windows;
  std::size_t units = 0;
};
UnitRows unit_rows(std::span<const ResidualRow> rows, const std::string& statistic) {
  std::map<std::string, std::size_t> unit;
  for (const auto& r : rows) {
    if (r.statistic == statistic) unit.emplace(r.session, 0);
  }
  std::size_t next = 0;
  for (auto& [id, u] : unit) u = next++;
  UnitRows out;
  out.units = unit.size();
  for (const auto& r : rows) {
    if (r.statistic != statistic) continue;
    const std::size_t u = unit[r.session];
    out.residuals.push_back({u, r.residual});
    out.windows.push_back({u, r.m_hat, r.d_star});
  }
  return out;
}

std::vector<ResidualRow> rows_of(std::span<const ResidualRow> rows,
                                 const std::set<std::string>& sessions) {
  std::vector<ResidualRow> out;
  for (const auto& r : rows) {
    if (sessions.count(r.session)) out.push_back(r);
  }
  return out;
}

}  // namespace

std::vector<ResidualRow> evaluate_window(const Window& window, const ReplayConfig& config) {
  return evaluate(window, config, fingerprints_of(config), nullptr);
}

Split split_sessions(std::vector<std::string> ids, std::uint64_t seed) {
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  Rng rng(mix_seed(seed, 0x5e551075ULL));
  for (std::size_t i = ids.size(); i > 1; --i) {
    std::swap(ids[i - 1], ids[rng.below(i)]);
  }
  Split out;
  const std::size_t half = ids.size() / 2;
  out.calibration.assign(ids.begin(), ids.begin() + static_cast<std::ptrdiff_t>(half));
  out.test.assign(ids.begin() + static_cast<std::ptrdiff_t>(half), ids.end());
  return out;
}

double calibrate(std::span<const ResidualRow> calibration, const std::string& statistic,
                 double eta) {
  const UnitRows u = unit_rows(calibration, statistic);
  const std::vector<double> scores = unit_scores(u.residuals);
  return conformal_quantile(scores, eta);
}

CertificateMetrics test_metrics(std::span<const ResidualRow> test, const std::string& statistic,
                                double q_hat, double rho) {
  const UnitRows u = unit_rows(test, statistic);
  return evaluate_certificates(u.windows, q_hat, rho);
}

SessionBootstrap session_bootstrap(const ReplayConfig& config) {
  return {kDefaultBootstrapResamples, mix_seed(config.seed, stable_hash("session_bootstrap"))};
}

std::vector<TableRow> table_one(std::span<const ResidualRow> calibration,
                                std::span<const ResidualRow> test,
                                std::span<const std::string> statistics,
                                std::span<const double> etas, double rho,
                                const SessionBootstrap& bootstrap) {
  std::vector<TableRow> out;
  for (double eta : etas) {
    for (const auto& st : statistics) {
      TableRow row;
      row.statistic = st;
      row.eta = eta;
      row.q_hat = calibrate(calibration, st, eta);
      row.n_calibration = unit_rows(calibration, st).units;
      const UnitRows t = unit_rows(test, st);
      row.n_test = t.units;
      row.test_windows = t.windows.size();
      const HeldOutCertificates h =
          evaluate_held_out_certificates(t.windows, row.q_hat, rho, bootstrap);
      row.metrics = {h.coverage, h.certificate_rate.rate, h.false_certification};
      row.cert_rate_interval = h.certificate_rate.interval;
      out.push_back(row);
    }
  }
  return out;
}

std::string format_table_one(std::span<const TableRow> rows) {
  std::ostringstream o;
  o << "| Statistic | η | q̂ [m] | Exact cov. [95 % CI] | Cert. rate [95 % CI] | Unit FC [95 % CI] "
       "| n cal / test |\n";
  o << "|---|---|---|---|---|---|---|\n";
  for (const auto& r : rows) {
    o << "| " << r.statistic << " | " << format::fixed(r.eta, 2) << " | "
      << format::fixed(r.q_hat, 2) << " | " << format::proportion(r.metrics.coverage) << " | "
      << format::proportion(r.metrics.certificate_rate) << " | "
      << format::proportion(r.metrics.false_certification) << " | " << r.n_calibration << " / "
      << r.n_test << " |\n";
  }
  return o.str();
}

std::string format_table_one(std::span<const ResidualRow> calibration,
                             std::span<const ResidualRow> test,
                             std::span<const std::string> statistics, std::span<const double> etas,
                             double rho, const SessionBootstrap& bootstrap) {
  return format_table_one(table_one(calibration, test, statistics, etas, rho, bootstrap));
}

std::vector<RepeatedSplits> repeated_splits(std::span<const ResidualRow> rows,
                                            std::span<const std::string> statistics,
                                            std::span<const std::string> ids,
                                            const ReplayConfig& config) {
  std::vector<RepeatedSplits> out;
  std::vector<UnitRows> per_stat;
  for (const auto& st : statistics) per_stat.push_back(unit_rows(rows, st));
  const std::size_t n_units = ids.size();
  std::vector<std::vector<double>> cov(per_stat.size() * config.etas.size());
  std::vector<double> q_sum(cov.size(), 0.0);
  std::size_t n_cal = 0;
  for (std::size_t r = 0; r < config.repeated_splits; ++r) {
    const Split s = split_sessions({ids.begin(), ids.end()}, mix_seed(config.seed, r + 1));
    n_cal = s.calibration.size();
    std::vector<bool> is_cal(n_units, false);
    {
      const std::set<std::string> c(s.calibration.begin(), s.calibration.end());
      for (std::size_t u = 0; u < n_units; ++u) is_cal[u] = c.count(ids[u]) > 0;
    }
    for (std::size_t i = 0; i < per_stat.size(); ++i) {
      std::vector<UnitResidual> cres;
      std::vector<TestWindow> tw;
      for (const auto& x : per_stat[i].residuals) {
        if (is_cal[x.unit]) cres.push_back(x);
      }
      for (const auto& w : per_stat[i].windows) {
        if (!is_cal[w.unit]) tw.push_back(w);
      }
      const std::vector<double> scores = unit_scores(cres);
      for (std::size_t e = 0; e < config.etas.size(); ++e) {
        const double q = conformal_quantile(scores, config.etas[e]);
        const auto m = evaluate_certificates(tw, q, config.rho);
        cov[i * config.etas.size() + e].push_back(m.coverage.value);
        q_sum[i * config.etas.size() + e] += q;
      }
    }
  }
  for (std::size_t i = 0; i < per_stat.size() && config.repeated_splits > 0; ++i) {
    for (std::size_t e = 0; e < config.etas.size(); ++e) {
      const auto& v = cov[i * config.etas.size() + e];
      RepeatedSplits rs;
      rs.statistic = statistics[i];
      rs.eta = config.etas[e];
      rs.splits = v.size();
      double sum = 0, sq = 0;
      for (double x : v) sum += x;
      rs.mean_coverage = sum / v.size();
      for (double x : v) sq += (x - rs.mean_coverage) * (x - rs.mean_coverage);
      rs.sd_coverage = v.size() > 1 ? std::sqrt(sq / (v.size() - 1)) : 0.0;
      rs.min_coverage = *std::min_element(v.begin(), v.end());
      rs.max_coverage = *std::max_element(v.begin(), v.end());
      rs.below_target = static_cast<double>(std::count_if(
                            v.begin(), v.end(), [&](double x) { return x < 1.0 - rs.eta; })) /
                        v.size();
      rs.lower_bound = 1.0 - rs.eta;
      rs.upper_bound = 1.0 - rs.eta + 1.0 / (n_cal + 1.0);
      rs.mean_q_hat = q_sum[i * config.etas.size() + e] / v.size();
      out.push_back(rs);
    }
  }

  return out;
}

void analyse(StudyResult& result, const ReplayConfig& config) {
  result.statistics.clear();
  for (const auto& st : config.statistics) result.statistics.push_back(statistic_name(st));
  result.fingerprints = fingerprints_of(config);
  std::vector<std::string> ids;
  std::map<std::string, std::vector<std::string>> by_site;
  for (const auto& r : result.rows) ids.push_back(r.session);
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  result.sessions_eligible = ids.size();
  result.split = split_sessions(ids, config.seed);
  const std::set<std::string> cal_set(result.split.calibration.begin(),
                                      result.split.calibration.end());
  for (auto& r : result.rows) {
    r.split = cal_set.count(r.session) ? "calibration" : "test";
    by_site[r.site].push_back(r.session);
  }
  result.windows = result.statistics.empty() ? 0 : result.rows.size() / result.statistics.size();
  const auto cal = rows_of(result.rows, cal_set);
  const auto test = rows_of(
      result.rows, std::set<std::string>(result.split.test.begin(), result.split.test.end()));
  const SessionBootstrap bootstrap = session_bootstrap(config);
  result.table = table_one(cal, test, result.statistics, config.etas, config.rho, bootstrap);

  // Within-site: each site split, calibrated and tested on its own sessions.
  result.sites.clear();
  for (auto& [site, site_ids] : by_site) {
    const Split s = split_sessions(site_ids, config.seed);
    const auto c = rows_of(result.rows, {s.calibration.begin(), s.calibration.end()});
    const auto t = rows_of(result.rows, {s.test.begin(), s.test.end()});
    result.sites.push_back(
        {site, table_one(c, t, result.statistics, config.etas, config.rho, bootstrap)});
  }

  // Disagreement with the native selector over every window, all sites and per site.
  result.disagreement.clear();
  for (const auto& st : result.statistics) {
    // site → session → (differ, windows)
    std::map<std::string, std::map<std::string, std::pair<std::size_t, std::size_t>>> count;
    for (const auto& r : result.rows) {
      if (r.statistic != st || !r.native) continue;
      for (const std::string& key : {std::string(), r.site}) {
        auto& c = count[key][r.session];
        c.first += r.selected != *r.native ? 1 : 0;
        c.second += 1;
      }
    }
    for (const auto& [site, sessions] : count) {
      std::vector<std::size_t> differ, windows;
      for (const auto& [session, c] : sessions) {
        differ.push_back(c.first);
        windows.push_back(c.second);
      }
      const WindowRate rate = window_rate(differ, windows, bootstrap.resamples, bootstrap.seed);
      result.disagreement.push_back({st, site, rate.rate, rate.interval});
    }
  }

  // Validity over repeated random splits.
  result.repeated = repeated_splits(result.rows, result.statistics, ids, config);

  // What realizes the clearance where the residual exceeds q̂.
  result.tail.clear();
  for (const TableRow& t : result.table) {
    TailAttribution a{t.statistic, t.eta};
    for (const auto& row : result.rows) {
      if (row.statistic != t.statistic || !(row.residual > t.q_hat)) continue;
      ++a.windows;
      a.unpredicted += !row.closest_predicted;
      a.absent_at_plan += !row.closest_present_at_plan;
    }
    result.tail.push_back(a);
  }

  // Coverage against target on the primary split.
  result.curve.clear();
  for (const auto& st : result.statistics) {
    for (double eta : config.curve_etas) {
      const double q = calibrate(cal, st, eta);
      result.curve.push_back({st, eta, q, test_metrics(test, st, q, config.rho).coverage});
    }
  }
}

StudyResult run_study(const std::filesystem::path& data_dir, const ReplayConfig& requested,
                      const ProgressFn& progress, StageTimes* times) {
  validate(requested);
  const ReplayConfig config = resolve_maps(requested, data_dir);
  const bool map_aware = config.scenario.maps.mode == MapMode::kOn;
  SiteMaps maps(config.scenario.maps.dir);
  const auto files = find_track_files(data_dir);
  const DataSource data = describe_data(data_dir);
  const auto fingerprints = fingerprints_of(config);
  struct PerFile {
    std::vector<ResidualRow> rows;
    std::size_t sessions = 0, skipped_tracks = 0, skipped_rows = 0;
    std::map<std::string, std::size_t> routes;
    StageTimes times;
  };
  std::vector<PerFile> per_file(files.size());
  std::atomic<std::size_t> next{0}, done{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex mutex;
  const LoadOptions load{config.skip_bad_tracks};
  auto work = [&] {
    for (;;) {
      const std::size_t i = next.fetch_add(1);
      if (i >= files.size() || failed) return;
      try {
        PerFile& out = per_file[i];
        auto t0 = Clock::now();
        const Recording rec = load_recording(files[i], load);
        out.times.load += seconds_since(t0);
        out.skipped_tracks = rec.skipped_tracks;
        out.skipped_rows = rec.skipped_rows;
        const auto sessions = split_recording(rec, config.scenario.sessions);
        out.sessions = sessions.size();
        const auto map = map_aware ? maps.get(files[i], rec.site) : nullptr;
        for (const Session& s : sessions) {
          t0 = Clock::now();
          const auto windows = build_session_windows(rec, s, config.scenario, map.get());
          out.times.scenario += seconds_since(t0);
          for (const auto& w : windows) {
            if (map_aware) ++out.routes[route_source_name(w.query.route_source)];
            auto rows = evaluate(w, config, fingerprints, &out.times);
            for (auto& r : rows) out.rows.push_back(std::move(r));
          }
        }
      } catch (...) {
        std::lock_guard lock(mutex);
        if (!failed) error = std::current_exception();
        failed = true;
        return;
      }
      const std::size_t d = ++done;
      if (progress) {
        std::lock_guard lock(mutex);
        progress(d, files.size());
      }
    }
  };
  std::size_t threads = config.threads ? config.threads : std::thread::hardware_concurrency();
  threads = std::clamp<std::size_t>(threads, 1, files.size());
  {
    WorkerThreads pool;
    try {
      for (std::size_t t = 1; t < threads; ++t) pool.start(work);
    } catch (...) {
      failed = true;  // the threads that started stop at their next file and are joined
      throw;
    }
    work();
  }
  if (error) std::rethrow_exception(error);

  StudyResult result;
  result.data = data;
  result.maps = config.scenario.maps.mode;
  result.recordings = files.size();
  result.threads = threads;
  for (auto& f : per_file) {
    result.sessions_total += f.sessions;
    result.skipped_tracks += f.skipped_tracks;
    result.skipped_rows += f.skipped_rows;
    for (const auto& [source, n] : f.routes) result.route_sources[source] += n;
    for (auto& r : f.rows) result.rows.push_back(std::move(r));
    if (times) {
      times->load += f.times.load;
      times->scenario += f.times.scenario;
      times->margins += f.times.margins;
      times->selection += f.times.selection;
      times->realized += f.times.realized;
    }
  }
  require(!result.rows.empty(), "data", data_dir.string() + " holds no eligible planning window");
  analyse(result, config);
  return result;
}

}  // namespace clearcert::replay
