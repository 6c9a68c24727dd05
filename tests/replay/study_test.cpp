// The study end to end on a few recordings (recorded and simulated traffic): determinism across
// runs and thread counts, and the report's invariants recomputed by hand from the residual rows.
#include "clearcert/replay/study.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include "clearcert/error.hpp"
#include "clearcert/fingerprint.hpp"
#include "clearcert/replay/report.hpp"
#include "test_data.hpp"

namespace clearcert::replay {
namespace {

using testing::TempDir;
using testing::Traffic;

ReplayConfig small_config() {
  ReplayConfig c;
  c.repeated_splits = 20;
  c.threads = 1;
  return c;
}

// Six recordings of each source: recorded, four sites and 27 complete sessions; simulated,
// three sites and 48 sessions (tests/CMakeLists.txt makes that world).
struct Fixture {
  explicit Fixture(Traffic traffic)
      : data(testing::link_recordings(dir, testing::few_recordings(traffic), traffic)),
        result(run_study(data, small_config())) {}
  TempDir dir;
  std::filesystem::path data;
  StudyResult result;
};

class Study : public testing::TrafficTest {
 protected:
  Fixture& fixture() {
    static std::map<Traffic, std::unique_ptr<Fixture>> cache;
    auto& f = cache[GetParam()];
    if (!f) f = std::make_unique<Fixture>(GetParam());
    return *f;
  }
  const StudyResult& study() { return fixture().result; }
  std::vector<std::string> few(std::size_t n) { return testing::few_recordings(GetParam(), n); }
  std::size_t expected_sessions() const { return GetParam() == Traffic::kRecorded ? 27 : 48; }
};

std::string read(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream o;
  o << in.rdbuf();
  return o.str();
}

TEST_P(Study, DeterministicAcrossRunsAndThreadCounts) {
  ReplayConfig two = small_config();
  two.threads = 2;
  const std::string a = results_json(study(), small_config());
  const std::string b = results_json(run_study(fixture().data, small_config()), small_config());
  const StudyResult r2 = run_study(fixture().data, two);
  EXPECT_EQ(a, b);
  EXPECT_EQ(a, results_json(r2, small_config()));
  EXPECT_EQ(residuals_csv(study()), residuals_csv(r2));
  // Another seed is another split.
  ReplayConfig other = small_config();
  other.seed = 2;
  StudyResult r3 = study();
  analyse(r3, other);
  EXPECT_NE(r3.split.calibration, study().split.calibration);
}

TEST_P(Study, SessionsSplitDisjointly) {
  const StudyResult& r = study();
  EXPECT_EQ(r.recordings, 6u);
  EXPECT_EQ(r.sessions_total, expected_sessions());
  EXPECT_GT(r.sessions_eligible, 20u);
  EXPECT_EQ(r.split.calibration.size() + r.split.test.size(), r.sessions_eligible);
  EXPECT_EQ(r.split.calibration.size(), r.sessions_eligible / 2);
  std::set<std::string> cal(r.split.calibration.begin(), r.split.calibration.end());
  for (const auto& t : r.split.test) EXPECT_EQ(cal.count(t), 0u);
  for (const auto& row : r.rows) {
    EXPECT_EQ(row.split, cal.count(row.session) ? "calibration" : "test");
  }
  // split_sessions is a pure function of (ids, seed) and ignores duplicates and order.
  std::vector<std::string> ids{"c", "a", "b", "d", "a", "e"};
  const Split s1 = split_sessions(ids, 7);
  std::reverse(ids.begin(), ids.end());
  const Split s2 = split_sessions(ids, 7);
  EXPECT_EQ(s1.calibration, s2.calibration);
  EXPECT_EQ(s1.calibration.size(), 2u);
  EXPECT_EQ(s1.test.size(), 3u);
}

TEST_P(Study, RowsAreConsistent) {
  const StudyResult& r = study();
  ASSERT_EQ(r.rows.size(), r.windows * 3);
  const ReplayConfig c = small_config();
  std::set<std::string> fps(r.fingerprints.begin(), r.fingerprints.end());
  EXPECT_EQ(fps.size(), 3u);  // each statistic is its own pipeline
  for (const auto& row : r.rows) {
    EXPECT_EQ(row.fingerprint, pipeline_fingerprint(c, parse_statistic(row.statistic)));
    EXPECT_DOUBLE_EQ(row.residual, row.m_hat - row.realized_hc);
    EXPECT_LE(row.realized_hc, row.d_star);  // Lemma 1 on the realized outcome
    EXPECT_LT(row.selected, 15u);
    EXPECT_TRUE(std::isfinite(row.m_hat));
    EXPECT_GE(row.closest_agent, 0);  // eligibility guarantees an agent at t = 0
    EXPECT_TRUE(!row.closest_predicted || row.closest_present_at_plan);
  }
  // Tail attribution counts the windows above each q̂.
  ASSERT_EQ(r.tail.size(), r.table.size());
  for (std::size_t i = 0; i < r.tail.size(); ++i) {
    const auto above = std::count_if(r.rows.begin(), r.rows.end(), [&](const ResidualRow& row) {
      return row.statistic == r.table[i].statistic && row.residual > r.table[i].q_hat;
    });
    EXPECT_EQ(r.tail[i].windows, static_cast<std::size_t>(above));
    EXPECT_LE(r.tail[i].absent_at_plan, r.tail[i].unpredicted);
  }
}

// q̂ is the k-th smallest calibration unit score, k = ⌈(n+1)(1−η)⌉; coverage counts units
// whose every window has d* ≥ m̂ − q̂; certificate rate counts windows with m̂ ≥ q̂ + ρ.
void check_invariants(const StudyResult& r, const ReplayConfig& c) {
  ASSERT_EQ(r.table.size(), c.etas.size() * c.statistics.size());
  std::size_t finite = 0;
  for (const TableRow& t : r.table) {
    std::map<std::string, double> score;
    std::map<std::string, bool> covered;
    std::size_t windows = 0, certified = 0;
    for (const auto& row : r.rows) {
      if (row.statistic != t.statistic) continue;
      if (row.split == "calibration") {
        auto [it, fresh] = score.emplace(row.session, row.residual);
        if (!fresh) it->second = std::max(it->second, row.residual);
      } else {
        auto [it, fresh] = covered.emplace(row.session, true);
        it->second = it->second && row.d_star >= row.m_hat - t.q_hat;
        ++windows;
        certified += row.m_hat >= t.q_hat + c.rho;
      }
    }
    std::vector<double> scores;
    for (auto& [s, v] : score) scores.push_back(v);
    std::sort(scores.begin(), scores.end());
    ASSERT_EQ(t.n_calibration, scores.size());
    ASSERT_EQ(t.n_test, covered.size());
    const std::size_t n = scores.size();
    const auto k = static_cast<std::size_t>(std::ceil((n + 1) * (1.0 - t.eta) - 1e-9));
    if (k <= n) {
      EXPECT_EQ(t.q_hat, scores[k - 1]) << t.statistic << " eta " << t.eta;
      ++finite;
    } else {
      EXPECT_TRUE(std::isinf(t.q_hat));
    }
    std::size_t ok = 0;
    for (auto& [s, v] : covered) ok += v;
    EXPECT_EQ(t.metrics.coverage.successes, ok);
    EXPECT_EQ(t.metrics.coverage.trials, t.n_test);
    EXPECT_EQ(t.metrics.certificate_rate.successes, certified);
    EXPECT_EQ(t.metrics.certificate_rate.trials, windows);
    EXPECT_EQ(t.test_windows, windows);
    EXPECT_LE(t.metrics.false_certification.successes, t.n_test);
  }
  EXPECT_GT(finite, 0u);
}

TEST_P(Study, ReportInvariantsHold) {
  check_invariants(study(), small_config());
  const StudyResult& r = study();
  // Per site: each site's sessions split between its own calibration and test halves.
  std::map<std::string, std::set<std::string>> sessions;
  for (const auto& row : r.rows) sessions[row.site].insert(row.session);
  ASSERT_EQ(r.sites.size(), sessions.size());
  for (const auto& s : r.sites) {
    for (const auto& t : s.rows) EXPECT_EQ(t.n_calibration + t.n_test, sessions[s.site].size());
  }
  // Disagreement counts windows.
  for (const auto& d : r.disagreement) {
    if (d.site.empty()) {
      EXPECT_EQ(d.rate.trials, r.windows);
    }
  }
  // Repeated splits: one coverage per split, the bounds of Theorem 1.
  ASSERT_EQ(r.repeated.size(), 6u);
  for (const auto& s : r.repeated) {
    EXPECT_EQ(s.splits, 20u);
    EXPECT_LE(s.min_coverage, s.mean_coverage);
    EXPECT_LE(s.mean_coverage, s.max_coverage);
    EXPECT_DOUBLE_EQ(s.upper_bound, 1 - s.eta + 1.0 / (r.split.calibration.size() + 1));
  }
}

TEST_P(Study, WindowsEverySecondScoreTheUnitMaximum) {
  ReplayConfig c = small_config();
  c.scenario.sessions.every_second = true;
  c.repeated_splits = 0;
  c.etas = {0.5, 0.3};  // three calibration sessions: finite ranks
  TempDir dir;
  const auto data = testing::link_recordings(dir, few(3), GetParam());
  const StudyResult r = run_study(data, c);
  EXPECT_GT(r.windows, 3 * r.sessions_eligible);
  check_invariants(r, c);
}

TEST_P(Study, OutputsAreWrittenWithTheSchema) {
  TempDir out;
  write_outputs(study(), small_config(), out.path() / "o");
  const std::string csv = read(out.path() / "o" / "residuals.csv");
  EXPECT_EQ(csv.rfind("session,site,window,statistic,fingerprint,selected,native,m_hat,"
                      "realized_hc,d_star,residual,",
                      0),
            0u);
  EXPECT_EQ(static_cast<std::size_t>(std::count(csv.begin(), csv.end(), '\n')),
            study().rows.size() + 1);
  const std::string json = read(out.path() / "o" / "results.json");
  for (const char* key :
       {"\"sessions\"", "\"calibration\"", "\"results\"", "\"q_hat\"", "\"coverage\"",
        "\"cert_rate\"", "\"unit_fc\"", "\"n_calibration\"", "\"n_test\"", "\"per_site\"",
        "\"disagreement\"", "\"repeated_splits\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key;
  }
  EXPECT_NE(json.find(R"("sessions_mode": "fixed")"), std::string::npos);
  // Simulated traffic says so, in results.json and in the report's first line.
  const bool sumo = GetParam() == Traffic::kSumo;
  EXPECT_NE(json.find(sumo ? R"("source": "sumo",
    "sumo_version": "1.15.0",
    "seed": 7,)"
                           : R"("source": "recordings",)"),
            std::string::npos)
      << json.substr(0, 300);
  const std::string svg = read(out.path() / "o" / "coverage.svg");
  EXPECT_NE(svg.find("cvar0.10"), std::string::npos);
  const std::string report = read(out.path() / "o" / "report.md");
  EXPECT_NE(report.find("## Table I"), std::string::npos);
  // One window per session: every rate says it carries Wilson's interval, Table I's and the
  // per-site table's alike.
  const std::string wilson =
      "The certificate rate counts windows: Wilson, as each session has one window.";
  EXPECT_NE(report.find(wilson), report.rfind(wilson)) << report;
  EXPECT_EQ(report.substr(0, report.find('\n')),
            std::string("# clearcert replay — the paper's Table I on ") +
                (sumo ? "simulated traffic (SUMO 1.15.0, seed 7)" : "recorded traffic"));
  // Table I from raw rows (what a demo receives over the wire) is the report's table.
  std::vector<ResidualRow> cal, test;
  for (const auto& row : study().rows) (row.split == "calibration" ? cal : test).push_back(row);
  const ReplayConfig c = small_config();
  EXPECT_EQ(format_table_one(cal, test, study().statistics, c.etas, c.rho, session_bootstrap(c)),
            format_table_one(study().table));
}

TEST_P(Study, ForEachWindowVisitsWhatTheStudyEvaluates) {
  TempDir dir;
  const auto data = testing::link_recordings(dir, few(2), GetParam());
  std::size_t recordings = 0, windows = 0;
  for_each_window(data, ScenarioConfig{}, {}, [&](const Recording& rec, std::vector<Window>& ws) {
    ++recordings;
    for (const auto& w : ws) EXPECT_EQ(w.query.session.rfind(rec.id() + "#", 0), 0u);
    windows += ws.size();
  });
  EXPECT_EQ(recordings, 2u);
  ReplayConfig c = small_config();
  c.repeated_splits = 0;
  c.etas = {0.5};
  EXPECT_EQ(run_study(data, c).windows, windows);
}

// Rows of `sessions` sessions with `windows` windows each; in every fourth session m̂ = 5 m,
// elsewhere −1 m, in every window: the windows of a session agree.
std::vector<ResidualRow> agreeing_rows(std::size_t sessions, std::size_t windows,
                                       const std::string& prefix) {
  std::vector<ResidualRow> rows;
  ResidualRow base;
  base.site = "S";
  base.statistic = "nominal";
  for (std::size_t s = 0; s < sessions; ++s) {
    for (std::size_t w = 0; w < windows; ++w) {
      ResidualRow row = base;
      row.session = std::string(prefix).append(std::to_string(s));
      row.window = static_cast<std::uint32_t>(w);
      row.m_hat = s % 4 == 0 ? 5.0 : -1.0;
      row.realized_hc = row.m_hat;  // residual 0: q̂ = 0
      row.d_star = 10.0;
      row.native = w % 2;
      rows.push_back(row);
    }
  }
  return rows;
}

// Wilson's interval over 800 windows of 40 sessions whose windows agree claimed the precision
// of 800 independent trials (±0.03); they carry that of 40 (±0.13).
TEST(TableOne, TheCertificateRateOverDependentWindowsResamplesSessions) {
  const std::vector<std::string> statistics = {"nominal"};
  const std::vector<double> etas = {0.1};
  const SessionBootstrap bootstrap{2000, 1};
  const auto cal = agreeing_rows(40, 1, "c");
  const auto several = table_one(cal, agreeing_rows(40, 20, "t"), statistics, etas, 0, bootstrap);
  ASSERT_EQ(several.size(), 1u);
  const Proportion& rate = several[0].metrics.certificate_rate;
  EXPECT_EQ(rate.successes, 200u);
  EXPECT_EQ(rate.trials, 800u);
  EXPECT_EQ(several[0].cert_rate_interval.kind, IntervalKind::kSessionBootstrap);
  EXPECT_EQ(several[0].cert_rate_interval.sessions, 40u);
  const Proportion over_windows = wilson_interval(200, 800);
  EXPECT_GT(rate.upper - rate.lower, 3 * (over_windows.upper - over_windows.lower))
      << rate.lower << " " << rate.upper;
  // Coverage and unit false certification count sessions: Wilson over the 40.
  EXPECT_EQ(several[0].metrics.coverage.trials, 40u);
  EXPECT_EQ(several[0].metrics.coverage.lower, wilson_interval(40, 40).lower);

  // One window per session: the windows are the sessions, and Wilson's interval is exact in kind.
  const auto one = table_one(cal, agreeing_rows(40, 1, "t"), statistics, etas, 0, bootstrap);
  EXPECT_EQ(one[0].cert_rate_interval.kind, IntervalKind::kWilson);
  EXPECT_EQ(one[0].metrics.certificate_rate.lower, wilson_interval(10, 40).lower);
  EXPECT_EQ(one[0].metrics.certificate_rate.upper, wilson_interval(10, 40).upper);
}

TEST(StudyConfig, ConfigFileErrorsNameTheSetting) {
  TempDir dir;
  const ReplayConfig defaults;
  const auto bad_key = dir.write("a.json", R"({"scenario": {"predictor": {"sample": 3}}})");
  try {
    load_config(bad_key, defaults);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "config.scenario.predictor.sample");
  }
  // Limits that keep a typo from becoming an allocation failure.
  ReplayConfig huge = defaults;
  huge.scenario.predictor.samples = 100000000;
  try {
    validate(huge);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(std::string(e.what()), "scenario.predictor.samples: must be at most 4096");
  }
  huge = defaults;
  huge.scenario.predictor.max_agents = 100000;
  EXPECT_THROW(validate(huge), InvalidArgument);
  huge = defaults;
  huge.repeated_splits = 1'000'000'000;  // --splits 1e9 ran for days
  EXPECT_THROW(validate(huge), InvalidArgument);
  const auto bad_value = dir.write("b.json", R"({"etas": [0.1, 1.5]})");
  EXPECT_THROW(load_config(bad_value, defaults), InvalidArgument);
  // Errors name the setting as the file writes it, not the validator's own name for it.
  auto field_of = [&](const char* json) {
    try {
      load_config(dir.write("f.json", json), defaults);
    } catch (const InvalidArgument& e) {
      return e.field();
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(field_of(R"({"etas": [0.1, 1.5]})"), "etas[1]");
  EXPECT_EQ(field_of(R"({"curve_etas": [0]})"), "curve_etas[0]");
  EXPECT_EQ(field_of(R"({"margin": {"alpha": -1}})"), "margin.alpha");
  EXPECT_EQ(field_of(R"({"margin": {"padding_lateral": -1}})"), "margin.padding_lateral");
  EXPECT_EQ(field_of(R"({"scenario": {"eligibility": {"radius": 0}}})"),
            "scenario.eligibility.radius");
  EXPECT_EQ(field_of(R"({"statistics": ["nominal", "cvar"]})"), "config.statistics[1]");
  EXPECT_EQ(field_of(R"({"repeated_splits": 20000})"), "repeated_splits");
  const auto good = dir.write(
      "c.json",
      R"({"statistics": ["nominal", "cvar0.2"], "scenario": {"predictor": {"samples": 16}}})");
  const ReplayConfig c = load_config(good, defaults);
  EXPECT_EQ(c.scenario.predictor.samples, 16u);
  ASSERT_EQ(c.statistics.size(), 2u);
  EXPECT_DOUBLE_EQ(c.statistics[1].beta, 0.2);
  EXPECT_NE(pipeline_fingerprint(c, c.statistics[0]),
            pipeline_fingerprint(defaults, c.statistics[0]));
}

INSTANTIATE_TEST_SUITE_P(Traffic, Study, ::testing::Values(Traffic::kRecorded, Traffic::kSumo),
                         testing::traffic_name);

// A world.json of source sumo without a version printed "simulated traffic (SUMO )".
TEST(DataSourceOf, AWorldWithoutAVersionSaysItIsUnknown) {
  TempDir dir;
  dir.write("world.json", R"({"source": "sumo", "seed": 2})");
  EXPECT_EQ(describe_data(dir.path()).describe(),
            "simulated traffic (SUMO version unknown, seed 2)");
}

}  // namespace
}  // namespace clearcert::replay
