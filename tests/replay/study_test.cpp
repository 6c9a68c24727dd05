// The study end to end on a few recordings (recorded and simulated traffic): determinism across
// runs and thread counts, and the report's invariants recomputed by hand from the residual rows.
#include "clearcert/replay/study.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include "clearcert/error.hpp"
#include "clearcert/fingerprint.hpp"
#include "clearcert/replay/report.hpp"
#include "clearcert/rng.hpp"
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

std::set<std::string> as_set(const std::vector<std::string>& ids) {
  return {ids.begin(), ids.end()};
}

// One Table I row recomputed by hand from the residual rows of the sessions `cal` and `test`:
// q̂ is the k-th smallest calibration unit score (a session's largest residual),
// k = ⌈(n+1)(1−η)⌉, +∞ without that rank; a test unit is covered when every window has
// d* ≥ m̂ − q̂; a window is certified when m̂ ≥ q̂ + ρ; a unit is falsely certified when one of
// its certified windows has d* < ρ.
struct ExpectedRow {
  double q_hat = 0;
  std::size_t n_calibration = 0, n_test = 0, windows = 0, certified = 0, covered = 0,
              falsely_certified = 0;
  double coverage() const { return static_cast<double>(covered) / n_test; }
};
ExpectedRow expected_row(std::span<const ResidualRow> rows, const std::set<std::string>& cal,
                         const std::set<std::string>& test, const std::string& statistic,
                         double eta, double rho) {
  std::map<std::string, double> score;
  for (const auto& row : rows) {
    if (row.statistic != statistic || !cal.count(row.session)) continue;
    auto [it, fresh] = score.emplace(row.session, row.residual);
    if (!fresh) it->second = std::max(it->second, row.residual);
  }
  std::vector<double> scores;
  for (auto& [s, v] : score) scores.push_back(v);
  std::sort(scores.begin(), scores.end());
  ExpectedRow e;
  e.n_calibration = scores.size();
  const std::size_t n = scores.size();
  const auto k = static_cast<std::size_t>(std::ceil((n + 1) * (1.0 - eta) - 1e-9));
  e.q_hat = k <= n ? scores[k - 1] : std::numeric_limits<double>::infinity();
  std::map<std::string, std::pair<bool, bool>> unit;  // session → (covered, falsely certified)
  for (const auto& row : rows) {
    if (row.statistic != statistic || !test.count(row.session)) continue;
    auto [it, fresh] = unit.emplace(row.session, std::pair{true, false});
    it->second.first = it->second.first && row.d_star >= row.m_hat - e.q_hat;
    const bool certified = row.m_hat >= e.q_hat + rho;
    it->second.second = it->second.second || (certified && row.d_star < rho);
    ++e.windows;
    e.certified += certified;
  }
  e.n_test = unit.size();
  for (auto& [session, u] : unit) {
    e.covered += u.first;
    e.falsely_certified += u.second;
  }
  return e;
}

void expect_row(const TableRow& t, const ExpectedRow& e) {
  SCOPED_TRACE(t.statistic + " eta " + std::to_string(t.eta));
  EXPECT_EQ(t.q_hat, e.q_hat);
  EXPECT_EQ(t.n_calibration, e.n_calibration);
  EXPECT_EQ(t.n_test, e.n_test);
  EXPECT_EQ(t.test_windows, e.windows);
  EXPECT_EQ(t.metrics.coverage.successes, e.covered);
  EXPECT_EQ(t.metrics.coverage.trials, e.n_test);
  EXPECT_EQ(t.metrics.certificate_rate.successes, e.certified);
  EXPECT_EQ(t.metrics.certificate_rate.trials, e.windows);
  EXPECT_EQ(t.metrics.false_certification.successes, e.falsely_certified);
  EXPECT_EQ(t.metrics.false_certification.trials, e.n_test);
}

// A table (η outer, statistic inner) against its rows recomputed from `rows`.
void expect_table(std::span<const TableRow> table, std::span<const ResidualRow> rows,
                  const std::set<std::string>& cal, const std::set<std::string>& test,
                  std::span<const std::string> statistics, const ReplayConfig& c) {
  ASSERT_EQ(table.size(), c.etas.size() * statistics.size());
  for (std::size_t e = 0; e < c.etas.size(); ++e) {
    for (std::size_t i = 0; i < statistics.size(); ++i) {
      const TableRow& t = table[e * statistics.size() + i];
      EXPECT_EQ(t.statistic, statistics[i]);
      EXPECT_EQ(t.eta, c.etas[e]);
      expect_row(t, expected_row(rows, cal, test, statistics[i], c.etas[e], c.rho));
    }
  }
}

// Table I on the primary split (at least one q̂ finite, else coverage is vacuous), and the
// per-site table: each site's sessions split by the study's seed, calibrated and tested on
// their own.
void check_invariants(const StudyResult& r, const ReplayConfig& c) {
  expect_table(r.table, r.rows, as_set(r.split.calibration), as_set(r.split.test), r.statistics, c);
  EXPECT_TRUE(std::any_of(r.table.begin(), r.table.end(),
                          [](const TableRow& t) { return std::isfinite(t.q_hat); }));
  std::map<std::string, std::vector<std::string>> by_site;
  for (const auto& row : r.rows) by_site[row.site].push_back(row.session);
  ASSERT_EQ(r.sites.size(), by_site.size());
  for (const auto& s : r.sites) {
    SCOPED_TRACE(s.site);
    const Split split = split_sessions(by_site[s.site], c.seed);
    expect_table(s.rows, r.rows, as_set(split.calibration), as_set(split.test), r.statistics, c);
  }
}

// Equal, or both the same infinity (a mean of q̂ over splits where one q̂ is +∞).
void expect_near(double actual, double expected) {
  if (std::isinf(expected)) {
    EXPECT_EQ(actual, expected);
  } else {
    EXPECT_NEAR(actual, expected, 1e-12);
  }
}

// As Table I prints a number: fixed decimals, 0 where "-0.00" would print, +∞ for a q̂ without
// its rank.
std::string fixed(double v, int digits) {
  if (std::isinf(v)) return "+∞";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  const std::string out = buf;
  return out.find_first_not_of("-0.") == std::string::npos ? out.substr(out[0] == '-') : out;
}

TEST_P(Study, ReportInvariantsHold) { check_invariants(study(), small_config()); }

// Windows whose selected candidate differs from the native selector's, per statistic, over all
// sites ("") and per site.
TEST_P(Study, DisagreementCountsTheWindowsThatDifferFromTheNativeSelector) {
  const StudyResult& r = study();
  std::map<std::pair<std::string, std::string>, std::pair<std::size_t, std::size_t>> expected;
  for (const auto& row : r.rows) {
    if (!row.native) continue;
    for (const std::string& site : {std::string(), row.site}) {
      auto& [differ, windows] = expected[{row.statistic, site}];
      differ += row.selected != *row.native;
      ++windows;
    }
  }
  ASSERT_EQ(r.disagreement.size(), expected.size());
  std::size_t differ_all_sites = 0;
  for (const auto& d : r.disagreement) {
    SCOPED_TRACE(d.statistic + " site '" + d.site + "'");
    ASSERT_EQ(expected.count({d.statistic, d.site}), 1u);
    const auto [differ, windows] = expected.at({d.statistic, d.site});
    EXPECT_EQ(d.rate.successes, differ);
    EXPECT_EQ(d.rate.trials, windows);
    if (d.site.empty()) {
      EXPECT_EQ(windows, r.windows);  // every window has a native index
      differ_all_sites += differ;
    }
  }
  EXPECT_GT(differ_all_sites, 0u);  // else a count that never counts would pass
}

// Repeated splits: split r is split_sessions(ids, mix_seed(seed, r + 1)); coverage, q̂ and the
// share below 1 − η recomputed on each, and the bounds of Theorem 1.
TEST_P(Study, RepeatedSplitsRecomputeEachSplitsCoverage) {
  const StudyResult& r = study();
  const ReplayConfig c = small_config();
  std::vector<std::string> ids;
  for (const auto& row : r.rows) ids.push_back(row.session);
  std::vector<Split> splits;
  for (std::size_t k = 0; k < c.repeated_splits; ++k) {
    splits.push_back(split_sessions(ids, mix_seed(c.seed, k + 1)));
  }
  ASSERT_EQ(r.repeated.size(), r.statistics.size() * c.etas.size());
  std::size_t below_one = 0;
  for (std::size_t i = 0; i < r.statistics.size(); ++i) {
    for (std::size_t e = 0; e < c.etas.size(); ++e) {
      const RepeatedSplits& s = r.repeated[i * c.etas.size() + e];
      SCOPED_TRACE(s.statistic + " eta " + std::to_string(s.eta));
      EXPECT_EQ(s.statistic, r.statistics[i]);
      EXPECT_EQ(s.eta, c.etas[e]);
      double sum = 0, q_sum = 0, lo = 1, hi = 0;
      std::size_t below = 0;
      for (const Split& split : splits) {
        const ExpectedRow x = expected_row(r.rows, as_set(split.calibration), as_set(split.test),
                                           s.statistic, s.eta, c.rho);
        sum += x.coverage();
        q_sum += x.q_hat;
        lo = std::min(lo, x.coverage());
        hi = std::max(hi, x.coverage());
        below += x.coverage() < 1 - s.eta;
      }
      EXPECT_EQ(s.splits, c.repeated_splits);
      expect_near(s.mean_coverage, sum / splits.size());
      expect_near(s.mean_q_hat, q_sum / splits.size());
      EXPECT_EQ(s.min_coverage, lo);
      EXPECT_EQ(s.max_coverage, hi);
      expect_near(s.below_target, static_cast<double>(below) / splits.size());
      EXPECT_DOUBLE_EQ(s.lower_bound, 1 - s.eta);
      EXPECT_DOUBLE_EQ(s.upper_bound, 1 - s.eta + 1.0 / (r.split.calibration.size() + 1));
      below_one += lo < 1;
    }
  }
  EXPECT_GT(below_one, 0u);  // some split misses a unit: a coverage stuck at 1 would show
}

// The coverage curve: q̂ of each curve η on the primary calibration sessions, coverage on its
// test sessions.
TEST_P(Study, CoverageCurveIsMeasuredOnTheTestSessions) {
  const StudyResult& r = study();
  const ReplayConfig c = small_config();
  ASSERT_EQ(r.curve.size(), r.statistics.size() * c.curve_etas.size());
  const auto cal = as_set(r.split.calibration), test = as_set(r.split.test);
  for (std::size_t i = 0; i < r.statistics.size(); ++i) {
    for (std::size_t e = 0; e < c.curve_etas.size(); ++e) {
      const CurvePoint& p = r.curve[i * c.curve_etas.size() + e];
      SCOPED_TRACE(p.statistic + " eta " + std::to_string(p.eta));
      EXPECT_EQ(p.statistic, r.statistics[i]);
      EXPECT_EQ(p.eta, c.curve_etas[e]);
      const ExpectedRow x = expected_row(r.rows, cal, test, p.statistic, p.eta, c.rho);
      EXPECT_EQ(p.q_hat, x.q_hat);
      EXPECT_EQ(p.coverage.successes, x.covered);
      EXPECT_EQ(p.coverage.trials, x.n_test);
    }
  }
}

// With ρ > 0 a window is certified only when m̂ ≥ q̂ + ρ, and falsely so when d* < ρ: Table I
// and the per-site table use config.rho.
TEST_P(Study, AClearanceRequirementRhoRaisesTheBarOfEveryTable) {
  ReplayConfig c = small_config();
  c.rho = 1.0;
  StudyResult r = study();
  analyse(r, c);
  check_invariants(r, c);
  std::size_t certified = 0, certified_at_zero = 0, falsely = 0;
  for (std::size_t i = 0; i < r.table.size(); ++i) {
    certified += r.table[i].metrics.certificate_rate.successes;
    certified_at_zero += study().table[i].metrics.certificate_rate.successes;
    falsely += r.table[i].metrics.false_certification.successes;
  }
  EXPECT_LT(certified, certified_at_zero);
  EXPECT_GT(falsely, 0u);  // at ρ = 0 it is 0 on this data: no certified window has d* < 0
  std::cout << "rho " << c.rho << ": " << certified << " certified windows (" << certified_at_zero
            << " at rho 0), " << falsely << " falsely certified units\n";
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
  // Table I from raw rows (what a demo receives over the wire): each line's statistic, η, q̂,
  // coverage, unit false certification and counts as recomputed by hand.
  std::vector<ResidualRow> cal, test;
  for (const auto& row : study().rows) (row.split == "calibration" ? cal : test).push_back(row);
  const ReplayConfig c = small_config();
  std::istringstream table(
      format_table_one(cal, test, study().statistics, c.etas, c.rho, session_bootstrap(c)));
  std::string line;
  std::getline(table, line);
  std::getline(table, line);
  const auto cal_ids = as_set(study().split.calibration), test_ids = as_set(study().split.test);
  for (double eta : c.etas) {
    for (const auto& st : study().statistics) {
      ASSERT_TRUE(std::getline(table, line));
      const ExpectedRow x = expected_row(study().rows, cal_ids, test_ids, st, eta, c.rho);
      const std::string head = std::string("| ")
                                   .append(st)
                                   .append(" | ")
                                   .append(fixed(eta, 2))
                                   .append(" | ")
                                   .append(fixed(x.q_hat, 2))
                                   .append(" | ")
                                   .append(fixed(x.coverage(), 3))
                                   .append(" [");
      EXPECT_EQ(line.rfind(head, 0), 0u) << line << "\nexpected to start with " << head;
      const std::string tail =
          std::string(" | ")
              .append(fixed(static_cast<double>(x.falsely_certified) / x.n_test, 3))
              .append(" [")
              .append(fixed(wilson_interval(x.falsely_certified, x.n_test).lower, 3));
      EXPECT_NE(line.find(tail), std::string::npos) << line << "\nexpected " << tail;
      const std::string counts = std::string(" | ")
                                     .append(std::to_string(x.n_calibration))
                                     .append(" / ")
                                     .append(std::to_string(x.n_test))
                                     .append(" |");
      EXPECT_TRUE(line.ends_with(counts)) << line << "\nexpected to end with " << counts;
    }
  }
  EXPECT_FALSE(std::getline(table, line)) << line;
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

// A unit is falsely certified when one of its certified windows (m̂ ≥ q̂ + ρ) has d* < ρ. Four
// test sessions of two windows against q̂ = 0, at ρ = 1 and at ρ = 0:
//   a: m̂ = 5, d* = 10 in both: certified, clear;
//   b: m̂ = 5, d* = 10 then 0.5: certified, and below ρ = 1 in its second window;
//   c: m̂ = 0.5, d* = 0.2: certified only at ρ = 0, where d* ≥ ρ;
//   d: m̂ = 5, d* = −0.1 then 10: certified, and below ρ at either ρ.
TEST(TableOne, FalseCertificationCountsUnitsWithACertifiedWindowBelowRho) {
  const std::vector<std::string> statistics = {"nominal"};
  const std::vector<double> etas = {0.1};
  const SessionBootstrap bootstrap{200, 1};
  const auto cal = agreeing_rows(40, 1, "c");  // residual 0: q̂ = 0
  std::vector<ResidualRow> test;
  auto add = [&](const char* session, double m_hat, double d_first, double d_second) {
    for (const double d : {d_first, d_second}) {
      ResidualRow row;
      row.session = session;
      row.site = "S";
      row.statistic = "nominal";
      row.window = static_cast<std::uint32_t>(test.size());
      row.m_hat = m_hat;
      row.d_star = d;
      row.realized_hc = std::min(d, m_hat);
      row.residual = row.m_hat - row.realized_hc;
      test.push_back(row);
    }
  };
  add("a", 5.0, 10.0, 10.0);
  add("b", 5.0, 10.0, 0.5);
  add("c", 0.5, 0.2, 0.2);
  add("d", 5.0, -0.1, 10.0);
  const auto at_one = table_one(cal, test, statistics, etas, 1.0, bootstrap);
  ASSERT_EQ(at_one.size(), 1u);
  EXPECT_EQ(at_one[0].q_hat, 0.0);
  EXPECT_EQ(at_one[0].metrics.certificate_rate.successes, 6u);     // a, b, d
  EXPECT_EQ(at_one[0].metrics.false_certification.successes, 2u);  // b, d
  EXPECT_EQ(at_one[0].metrics.false_certification.trials, 4u);
  const auto at_zero = table_one(cal, test, statistics, etas, 0.0, bootstrap);
  EXPECT_EQ(at_zero[0].metrics.certificate_rate.successes, 8u);
  EXPECT_EQ(at_zero[0].metrics.false_certification.successes, 1u);  // d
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
