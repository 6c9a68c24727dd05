// The evaluator in-process with real DDS participants (one process) and, where the case
// needs it, the real calibration server on 127.0.0.1 with an ephemeral port.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <thread>

#include "clearcert/conformal.hpp"
#include "clearcert/evaluation.hpp"
#include "clearcert/evaluator/dds.hpp"
#include "clearcert/evaluator/service.hpp"
#include "clearcert/evaluator/spool.hpp"
#include "clearcert/fingerprint.hpp"
#include "clearcert/v2/queryPubSubTypes.h"
#include "harness.hpp"
#include "synthetic_query.hpp"

namespace clearcert::evaluator {
namespace {

using testing::CalibrationService;
using testing::Planner;
using testing::TempDir;
constexpr double kInf = std::numeric_limits<double>::infinity();
using eprosima::fastrtps::types::ReturnCode_t;

const v2::Certificate& by_statistic(const std::vector<v2::Certificate>& all,
                                    const std::string& statistic, std::uint32_t window = 0) {
  for (const auto& c : all) {
    if (c.statistic() == statistic && c.window_id() == window) return c;
  }
  throw std::runtime_error("no certificate for " + statistic);
}

SyntheticSize small_size() { return {6, 21, 4, 16}; }

// An evaluator that calibrates with a real calibration service, and a planner for it.
struct CalibratedEvaluator {
  TempDir dir;
  CalibrationService server{dir.path / "calibration.sqlite"};
  EvaluatorService service{testing::test_config(dir.path, server.port())};
  Planner planner{testing::test_dds_settings()};
};

// The service's counters once it has handled `outcomes` outcomes (or after 20 s).
ServiceStats stats_after_outcomes(const EvaluatorService& service, std::uint64_t outcomes) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (service.stats().outcomes < outcomes && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return service.stats();
}

TEST(EvaluatorDds, CertificateValuesEqualTheCoreLibrarys) {
  TempDir dir;
  EvaluatorService service(testing::test_config(dir.path));
  Planner planner(testing::test_dds_settings());
  ASSERT_TRUE(planner.wait_matched());

  const QueryData q = synthetic_query(7);  // paper size
  planner.publish(to_message(q));
  const auto certificates = planner.certificates(3);
  ASSERT_EQ(certificates.size(), 3u);

  for (const Pipeline& p : service.pipelines_of(q.planner)) {
    const QueryEvaluation expected = evaluate_query(testing::problem_of(q), p.settings);
    const v2::Certificate& c = by_statistic(certificates, p.statistic_name);
    EXPECT_EQ(c.fingerprint(), p.fingerprint);
    EXPECT_EQ(c.fingerprint(), pipeline_fingerprint(q.planner, p.settings));
    EXPECT_EQ(c.planner_fingerprint(), q.planner);
    EXPECT_EQ(c.vehicle_id(), q.vehicle);
    EXPECT_EQ(c.session_id(), q.session);
    EXPECT_EQ(c.selected_index(), expected.selection.index) << p.statistic_name;
    EXPECT_EQ(c.fallback(), expected.selection.fallback);
    ASSERT_EQ(c.plan_time_margins().size(), q.candidate_count);
    for (std::size_t i = 0; i < q.candidate_count; ++i) {
      EXPECT_EQ(c.plan_time_margins()[i], expected.plan_time_margins[i]) << i;
    }
    EXPECT_EQ(c.plan_time_margin(), expected.plan_time_margins[expected.selection.index]);
    // Calibration is off: fail closed.
    EXPECT_EQ(c.status(), v2::NO_CALIBRATION);
    EXPECT_FALSE(c.certified());
    EXPECT_EQ(c.q_hat(), kInf);
    EXPECT_EQ(c.lower_bound(), -kInf);
    EXPECT_EQ(c.calibration_version(), -1);
    EXPECT_GT(c.compute_ns(), 0u);
  }
}

// calibration.enabled false: certificates said "no version ... on the watched alias yet" while
// nothing was watched, and every outcome's residuals piled up in the spool with no shipper.
TEST(EvaluatorDds, DisabledCalibrationSaysSoAndSpoolsNothing) {
  TempDir dir;
  const EvaluatorConfig config = testing::test_config(dir.path);
  ASSERT_FALSE(config.calibration.enabled);
  EvaluatorService service(config);
  Planner planner(testing::test_dds_settings());
  ASSERT_TRUE(planner.wait_matched());
  const QueryData q = synthetic_query(17, small_size());
  planner.publish(to_message(q));
  const auto certificates = planner.certificates(3);
  ASSERT_EQ(certificates.size(), 3u);
  for (const auto& c : certificates) {
    EXPECT_EQ(c.status(), v2::NO_CALIBRATION);
    EXPECT_EQ(c.reason(),
              "calibration_version: calibration is disabled on this evaluator (config "
              "calibration.enabled: false)");
  }
  planner.publish(to_message(q.vehicle, q.session, q.window, synthetic_outcome(q, 17)));
  const ServiceStats s = stats_after_outcomes(service, 1);
  EXPECT_EQ(s.outcomes, 1u);
  EXPECT_EQ(s.unmatched_outcomes, 0u);
  EXPECT_EQ(s.residuals_spooled, 0u);
  ResidualSpool spool(config.spool.path);
  EXPECT_EQ(spool.unshipped_count(), 0u);
}

TEST(EvaluatorDds, StatisticFieldSelectsOnePipeline) {
  TempDir dir;
  EvaluatorService service(testing::test_config(dir.path));
  Planner planner(testing::test_dds_settings());
  ASSERT_TRUE(planner.wait_matched());
  QueryData q = synthetic_query(8, small_size());
  q.statistic = "cvar0.3";  // any decimal β names the same pipeline
  planner.publish(to_message(q));
  const auto certificates = planner.certificates(1);
  ASSERT_EQ(certificates.size(), 1u);
  EXPECT_EQ(certificates[0].statistic(), "cvar0.30");
  EXPECT_EQ(certificates[0].status(), v2::NO_CALIBRATION);
}

// Discovery matches the two ends of a topic independently, so a planner can see the
// evaluator's certificate writer before that writer sees the planner's reader. Certificates
// written in that window must still arrive: the certificate topic is TRANSIENT_LOCAL.
TEST(EvaluatorDds, CertificateWrittenBeforeAReaderMatchedStillReachesIt) {
  TempDir dir;
  EvaluatorService service(testing::test_config(dir.path));
  Planner first(testing::test_dds_settings(), "first-planner");
  ASSERT_TRUE(first.wait_matched());
  first.publish(to_message(synthetic_query(11, small_size())));
  ASSERT_EQ(first.certificates(3).size(), 3u);

  Planner late(testing::test_dds_settings(), "late-planner");  // joins after the writes
  const auto certificates = late.certificates(3);
  ASSERT_EQ(certificates.size(), 3u);
  EXPECT_EQ(certificates[0].session_id(), synthetic_query(11, small_size()).session);
}

enum class Rejected { kQuery, kStatistic, kPlanner };

struct BadCase {
  std::string name;
  std::function<void(v2::PlanningQuery&)> spoil;
  std::string field;  // the reason must name it: a field of PlanningQuery
  // kStatistic: one Certificate holding the statistic as sent; kPlanner: one per pipeline,
  // without fingerprints (no pipeline of an identity that is not served).
  Rejected rejected = Rejected::kQuery;
};

// The wire's error contract (docs/evaluator.md, "What a Certificate holds"): a rejected query
// gets one INVALID_QUERY Certificate per pipeline it asked for, each naming its statistic and
// fingerprint, the reason "field: why" naming the message's own field; nothing certified.
TEST(EvaluatorDds, BadInputGetsInvalidQueryNamingTheFieldAndServiceKeepsServing) {
  TempDir dir;
  EvaluatorConfig config = testing::test_config(dir.path);
  config.limits.max_agents = 4;
  config.limits.max_samples = 16;
  EvaluatorService service(config);
  const std::vector<Pipeline> pipelines =
      make_pipelines(synthetic_planner(small_size()), config.pipeline);
  Planner planner(testing::test_dds_settings());
  ASSERT_TRUE(planner.wait_matched());
  const std::size_t K = small_size().steps, J = small_size().agents;
  ASSERT_EQ(synthetic_query(101, small_size()).valid[1 * K + 0], 1) << "agent 1 present at 0";

  const std::vector<BadCase> cases = {
      // Candidate 2, step 5, yaw.
      {"nan pose",
       [&](v2::PlanningQuery& m) { m.candidates()[3 * (2 * K + 5) + 2] = std::nan(""); },
       "candidates[" + std::to_string(3 * (2 * K + 5) + 2) + "]"},
      // Sample 3 = future 4, agent 1, step 0, x.
      {"inf agent pose", [&](v2::PlanningQuery& m) { m.futures()[3 * ((4 * J + 1) * K)] = kInf; },
       "futures[" + std::to_string(3 * ((4 * J + 1) * K)) + "]"},
      {"mismatched K", [](v2::PlanningQuery& m) { m.candidates().pop_back(); }, "candidates"},
      {"empty candidates", [](v2::PlanningQuery& m) { m.candidate_count(0); }, "candidate_count"},
      {"too many agents", [](v2::PlanningQuery& m) { m.agents().push_back(m.agents()[0]); },
       "agents"},
      {"too many samples", [](v2::PlanningQuery& m) { m.sample_count(17); }, "sample_count"},
      {"unknown statistic", [](v2::PlanningQuery& m) { m.statistic("median"); }, "statistic",
       Rejected::kStatistic},
      {"unserved statistic", [](v2::PlanningQuery& m) { m.statistic("cvar0.50"); }, "statistic",
       Rejected::kStatistic},
      {"beta out of range", [](v2::PlanningQuery& m) { m.statistic("cvar1.5"); }, "statistic",
       Rejected::kStatistic},
      {"native index out of range", [](v2::PlanningQuery& m) { m.native_index(99); },
       "native_index"},
      {"bad ego box", [](v2::PlanningQuery& m) { m.ego_box().width(-1); }, "ego_box.width"},
      {"zero step", [](v2::PlanningQuery& m) { m.step_seconds(0); }, "step_seconds"},
      {"short valid mask", [](v2::PlanningQuery& m) { m.valid().pop_back(); }, "valid"},
      {"no planner identity", [](v2::PlanningQuery& m) { m.planner_fingerprint(""); },
       "planner_fingerprint", Rejected::kPlanner},
      {"malformed planner identity",
       [](v2::PlanningQuery& m) { m.planner_fingerprint("replay-planner v2"); },
       "planner_fingerprint", Rejected::kPlanner},
  };
  std::size_t expected = 0;
  std::vector<std::string> sent_planner;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    QueryData q = synthetic_query(100 + i, small_size());
    q.window = static_cast<std::uint32_t>(i);
    v2::PlanningQuery m = to_message(q);
    ASSERT_EQ(m.statistic(), "");  // asks for every pipeline
    cases[i].spoil(m);
    sent_planner.push_back(m.planner_fingerprint());
    planner.publish(m);
    expected += cases[i].rejected == Rejected::kStatistic ? 1 : pipelines.size();
  }
  const auto certificates = planner.certificates(expected);
  ASSERT_EQ(certificates.size(), expected);
  std::map<std::uint32_t, std::vector<v2::Certificate>> by_window;
  for (const auto& c : certificates) by_window[c.window_id()].push_back(c);
  for (std::size_t i = 0; i < cases.size(); ++i) {
    SCOPED_TRACE(cases[i].name);
    const auto& answer = by_window[static_cast<std::uint32_t>(i)];
    ASSERT_EQ(answer.size(), cases[i].rejected == Rejected::kStatistic ? 1 : pipelines.size());
    for (std::size_t k = 0; k < answer.size(); ++k) {
      const v2::Certificate& c = answer[k];
      EXPECT_EQ(c.status(), v2::INVALID_QUERY);
      EXPECT_FALSE(c.certified());
      EXPECT_EQ(c.reason().rfind(cases[i].field + ": ", 0), 0u) << c.reason();
      EXPECT_EQ(c.q_hat(), kInf);
      EXPECT_EQ(c.lower_bound(), -kInf);
      EXPECT_TRUE(std::isnan(c.plan_time_margin()));
      EXPECT_TRUE(c.plan_time_margins().empty());
      EXPECT_EQ(c.calibration_version(), -1);
      EXPECT_EQ(c.eta(), config.calibration.eta);
      EXPECT_EQ(c.planner_fingerprint(), sent_planner[i]);  // echoed as sent
      if (cases[i].rejected == Rejected::kStatistic) {
        EXPECT_FALSE(c.statistic().empty());  // as sent
        EXPECT_TRUE(c.fingerprint().empty());
      } else if (cases[i].rejected == Rejected::kPlanner) {
        EXPECT_EQ(c.statistic(), pipelines[k].statistic_name);
        EXPECT_TRUE(c.fingerprint().empty());
      } else {
        EXPECT_EQ(c.statistic(), pipelines[k].statistic_name);
        EXPECT_EQ(c.fingerprint(), pipelines[k].fingerprint);
      }
    }
  }
  EXPECT_EQ(by_window[8].at(0).statistic(), "cvar1.5");
  EXPECT_EQ(by_window[8].at(0).reason(),
            "statistic: 'cvar1.5' is not a statistic: its β must be in (0, 1]");
  // Still serving; a valid query without a calibration: NO_CALIBRATION naming the
  // Certificate's own field.
  QueryData good = synthetic_query(5, small_size());
  good.window = 1000;
  planner.publish(to_message(good));
  const auto after = planner.certificates(expected + 3);
  ASSERT_EQ(after.size(), expected + 3);
  const v2::Certificate& none = by_statistic(after, "nominal", 1000);
  EXPECT_EQ(none.status(), v2::NO_CALIBRATION);
  EXPECT_EQ(none.reason().rfind("calibration_version: calibration is disabled", 0), 0u)
      << none.reason();  // this evaluator has no calibration service
  EXPECT_EQ(service.stats().invalid_queries, cases.size());
}

// Residual records for `sessions` sessions of one pipeline, straight to the server.
std::vector<calibration::ResidualRecord> calibration_records(const Pipeline& p,
                                                             std::size_t sessions) {
  std::vector<calibration::ResidualRecord> out;
  for (std::size_t s = 0; s < sessions; ++s) {
    calibration::ResidualRecord r;
    r.fingerprint = p.fingerprint;
    r.statistic = p.statistic_name;
    r.vehicle = "fleet";
    r.session = "calib#" + std::to_string(s);
    r.window = 0;
    r.plan_time_margin = 1.0 + 0.1 * static_cast<double>(s);
    r.realized_certified_margin = 1.0 - 0.05 * static_cast<double>(s % 7);
    r.realized_distance = 2.0;
    out.push_back(r);
  }
  return out;
}

TEST(EvaluatorDds, AppliesOnlyItsOwnFingerprintsVersionAndFailsClosedWhenStale) {
  TempDir dir;
  CalibrationService server(dir.path / "calibration.sqlite");
  EvaluatorConfig config = testing::test_config(dir.path, server.port());
  config.calibration.stale_after_seconds = 1.0;  // "a minute", shortened for the test
  EvaluatorService service(config);
  const std::vector<Pipeline> served = service.pipelines_of(synthetic_planner(small_size()));
  const Pipeline& nominal = served[0];
  const Pipeline& cvar = served[1];
  ASSERT_EQ(nominal.statistic_name, "nominal");

  // A version for the nominal pipeline, and one for a foreign pipeline that shares nothing.
  auto op = server.operator_client();
  const auto records = calibration_records(nominal, 19);
  op.submit_residuals(records);
  calibration::FreezeRequest freeze{
      nominal.fingerprint, "nominal", {0.10, 0.05}, calibration::AllSessions{}, ""};
  const auto version = op.freeze_version(freeze);
  op.set_alias(nominal.fingerprint, "production", version.version);
  std::vector<double> scores;
  for (const auto& r : records) scores.push_back(r.plan_time_margin - r.realized_certified_margin);
  const double expected_q_hat = conformal_quantile(scores, 0.10);
  ASSERT_TRUE(std::isfinite(expected_q_hat));

  Planner planner(testing::test_dds_settings());
  ASSERT_TRUE(planner.wait_matched());
  // Wait until the watch delivered the version: certificates turn OK.
  std::uint32_t window = 0;
  std::vector<v2::Certificate> certificates;
  for (; window < 200; ++window) {
    QueryData q = synthetic_query(9, small_size());
    q.window = window;
    q.statistic = "nominal";
    planner.publish(to_message(q));
    certificates = planner.certificates(window + 1);
    if (certificates.back().status() == v2::OK) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const v2::Certificate& ok = certificates.back();
  ASSERT_EQ(ok.status(), v2::OK) << ok.reason();
  EXPECT_EQ(ok.q_hat(), expected_q_hat);
  EXPECT_EQ(ok.calibration_version(), static_cast<std::int64_t>(version.version));
  EXPECT_EQ(ok.calibration_alias(), "production");
  const Certificate expected = certify(ok.plan_time_margin(), expected_q_hat, 0.0);
  EXPECT_EQ(ok.lower_bound(), expected.lower_bound);
  EXPECT_EQ(ok.certified(), expected.certified);

  // The CVaR pipeline has no version of its own: the nominal q̂ is never applied to it.
  QueryData q = synthetic_query(9, small_size());
  q.window = ++window;
  planner.publish(to_message(q));
  certificates = planner.certificates(window + 3);
  EXPECT_EQ(by_statistic(certificates, cvar.statistic_name, window).status(), v2::NO_CALIBRATION);
  EXPECT_EQ(by_statistic(certificates, cvar.statistic_name, window).q_hat(), kInf);
  EXPECT_EQ(by_statistic(certificates, cvar.statistic_name, window).reason(),
            "calibration_version: no version of fingerprint " + cvar.fingerprint +
                " on the watched alias yet");
  EXPECT_EQ(by_statistic(certificates, "nominal", window).status(), v2::OK);

  // The service goes away: the last version is kept for stale_after, then nothing certified.
  server.stop();
  const auto lost = std::chrono::steady_clock::now();
  std::size_t seen = certificates.size();
  v2::Certificate last;
  do {
    q.window = ++window;
    q.statistic = "nominal";
    planner.publish(to_message(q));
    last = planner.certificates(++seen).back();
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  } while (last.status() == v2::OK &&
           std::chrono::steady_clock::now() - lost < std::chrono::seconds(30));
  EXPECT_EQ(last.status(), v2::STALE_CALIBRATION) << last.reason();
  EXPECT_EQ(last.reason().rfind("calibration_version: the watch stream of version ", 0), 0u)
      << last.reason();
  EXPECT_FALSE(last.certified());
  EXPECT_EQ(last.q_hat(), expected_q_hat);  // reported, not applied
  // When it turns stale is the service's own clock, not this test's: the reason says how long
  // the stream has been lost, by the service's count, and the configured stale_after. That the
  // state keeps a version for stale_after and no longer (with an injected clock) is
  // EvaluatorCalibrationState.FailsClosed and
  // EvaluatorCertifier.AFiniteMarginIsCertifiedOnlyUnderAnOkCalibrationItClears.
  const std::string& reason = last.reason();
  const std::size_t ago = reason.find(" was lost ");
  ASSERT_NE(ago, std::string::npos) << reason;
  EXPECT_GE(std::stod(reason.substr(ago + 10)), 1.0) << reason;  // in ms, rounded down
  EXPECT_NE(reason.find("(stale after 1 s)"), std::string::npos) << reason;
}

TEST(EvaluatorDds, ResidualLoopShipsEachResidualOnceWithTheCoresValues) {
  CalibratedEvaluator e;
  ASSERT_TRUE(e.planner.wait_matched());

  const QueryData q = synthetic_query(21, small_size());
  const LoggedData logged = synthetic_outcome(q, 21, 3);
  e.planner.publish(to_message(q));
  const auto certificates = e.planner.certificates(3);
  ASSERT_EQ(certificates.size(), 3u);
  const v2::Outcome outcome = to_message(q.vehicle, q.session, q.window, logged);
  e.planner.publish(outcome);
  e.planner.publish(outcome);  // re-delivered: still stored once
  const auto reports = e.planner.residuals(3);
  ASSERT_EQ(reports.size(), 3u);

  auto op = e.server.operator_client();
  for (const Pipeline& p : e.service.pipelines_of(q.planner)) {
    const v2::Certificate& c = by_statistic(certificates, p.statistic_name);
    const std::span<const Pose> selected(q.candidates.data() + c.selected_index() * q.steps,
                                         q.steps);
    const RealizedMargins expected = realized_margins(selected, q.ego_box, logged.futures(),
                                                      p.settings.margin, c.plan_time_margin());
    const v2::ResidualReport* report = nullptr;
    for (const auto& r : reports) {
      if (r.statistic() == p.statistic_name) report = &r;
    }
    ASSERT_NE(report, nullptr);
    EXPECT_EQ(report->fingerprint(), p.fingerprint);
    EXPECT_EQ(report->planner_fingerprint(), q.planner);
    EXPECT_EQ(report->selected_index(), c.selected_index());
    EXPECT_EQ(report->plan_time_margin(), c.plan_time_margin());
    EXPECT_EQ(report->realized_certified_margin(), expected.certified_margin);
    EXPECT_EQ(report->realized_signed_distance(), expected.signed_distance);
    EXPECT_EQ(report->residual(), expected.residual);
    // Stored at the service exactly once.
    const auto v =
        op.freeze_version({p.fingerprint, p.statistic_name, {0.1}, calibration::AllSessions{}, ""});
    EXPECT_EQ(v.n, 1u);
    EXPECT_EQ(v.windows, 1u);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the duplicate's processing
  const ServiceStats s = e.service.stats();
  EXPECT_EQ(s.residuals_spooled, 3u);
  EXPECT_EQ(s.residuals_shipped, 3u);
  EXPECT_EQ(s.unmatched_outcomes, 1u);  // the second copy found no pending window
}

// A query with no predicted agent (m̂ = +∞) is never certified, and its window is not scored:
// with no logged agent either, m̂ − h_c would be +∞ − ∞, which the core refuses (audit3 D7).
// The outcome is counted as unscorable, not as invalid, and nothing is spooled.
TEST(EvaluatorDds, AWindowWithoutPredictedAgentsIsUnscorableNotInvalid) {
  CalibratedEvaluator e;
  ASSERT_TRUE(e.planner.wait_matched());
  QueryData q = synthetic_query(23, {6, 21, 0, 0});  // no agents, no samples
  q.statistic = "nominal";
  e.planner.publish(to_message(q));
  const auto certificates = e.planner.certificates(1);
  ASSERT_EQ(certificates.size(), 1u);
  EXPECT_FALSE(certificates[0].certified());
  e.planner.publish(to_message(q.vehicle, q.session, q.window, synthetic_outcome(q, 23, 0)));
  const ServiceStats s = stats_after_outcomes(e.service, 1);
  EXPECT_EQ(s.outcomes, 1u);
  EXPECT_EQ(s.invalid_outcomes, 0u);
  EXPECT_EQ(s.unscorable, 1u);
  EXPECT_EQ(s.residuals_spooled, 0u);
}

// A vehicle's shipper lingers (spool.linger_seconds): rows wait for a full batch, which ships
// at once when it fills, and a clean stop ships what still lingers.
TEST(EvaluatorDds, ResidualsLingerForAFullBatchAndAStopShipsTheRest) {
  TempDir dir;
  CalibrationService server(dir.path / "calibration.sqlite");
  EvaluatorConfig config = testing::test_config(dir.path, server.port());
  config.spool.linger_seconds = 60;  // longer than any wait below
  config.spool.batch_size = 9;       // three outcomes: each spools one row per pipeline
  std::optional<EvaluatorService> service(std::in_place, config);
  Planner planner(testing::test_dds_settings());
  ASSERT_TRUE(planner.wait_matched());
  ResidualSpool spool(dir.path / "spool.sqlite");
  auto outcome = [&](std::uint32_t w) {
    const QueryData q =
        synthetic_query(400 + w, small_size(), "vehicle-0", "linger#" + std::to_string(w), 0);
    planner.publish(to_message(q));
    planner.certificates(3 * (w + 1));
    planner.publish(to_message(q.vehicle, q.session, q.window, synthetic_outcome(q, w)));
  };
  auto spooled = [&](std::size_t n) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (spool.unshipped_count() + spool.shipped_count() < n &&
           std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return spool.unshipped_count() + spool.shipped_count() == n;
  };

  outcome(0);
  outcome(1);
  ASSERT_TRUE(spooled(6));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(spool.unshipped_count(), 6u) << "rows shipped before their batch filled";
  EXPECT_TRUE(planner.residuals(1, std::chrono::milliseconds(0)).empty());

  outcome(2);  // the batch is full: it ships now, well before the linger is over
  EXPECT_EQ(planner.residuals(9, std::chrono::seconds(20)).size(), 9u);
  EXPECT_EQ(spool.unshipped_count(), 0u);

  outcome(3);
  ASSERT_TRUE(spooled(12));
  EXPECT_EQ(spool.unshipped_count(), 3u);
  const std::vector<Pipeline> pipelines = service->pipelines_of(synthetic_planner(small_size()));
  service.reset();  // a clean stop: the three lingering rows go before it returns
  EXPECT_EQ(spool.unshipped_count(), 0u);
  auto op = server.operator_client();
  ASSERT_EQ(pipelines.size(), 3u);
  for (const Pipeline& p : pipelines) {
    const auto v =
        op.freeze_version({p.fingerprint, p.statistic_name, {0.1}, calibration::AllSessions{}, ""});
    EXPECT_EQ(v.windows, 4u) << p.statistic_name;
  }
}

TEST(EvaluatorDds, ServiceDownThenBackDeliversEveryResidual) {
  TempDir dir;
  // Reserve a port, then take the service down: the evaluator starts with nothing to talk to.
  auto server = std::make_unique<CalibrationService>(dir.path / "calibration.sqlite");
  const int port = server->port();
  server->stop();
  EvaluatorService service(testing::test_config(dir.path, port));
  Planner planner(testing::test_dds_settings());
  ASSERT_TRUE(planner.wait_matched());

  constexpr std::uint32_t kWindows = 20;
  for (std::uint32_t w = 0; w < kWindows; ++w) {
    QueryData q =
        synthetic_query(300 + w, small_size(), "vehicle-0", "down#" + std::to_string(w), 0);
    planner.publish(to_message(q));
    planner.certificates(3 * (w + 1));
    planner.publish(to_message(q.vehicle, q.session, q.window, synthetic_outcome(q, w)));
  }
  // Every residual is in the spool, none shipped.
  ResidualSpool spool(dir.path / "spool.sqlite");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (spool.unshipped_count() < 3 * kWindows && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_EQ(spool.unshipped_count(), 3 * kWindows);
  EXPECT_EQ(planner.residuals(0, std::chrono::milliseconds(0)).size(), 0u);
  // A failed submit takes its retries first (services/calibration/src/channel.cpp),
  // so the first failure may be counted a little after the spool is full.
  while (service.stats().ship_failures == 0 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_GT(service.stats().ship_failures, 0u);

  // Back (same port, same database): the spool drains, every residual arrives once.
  server = std::make_unique<CalibrationService>(dir.path / "calibration.sqlite", port);
  const auto reports = planner.residuals(3 * kWindows);
  EXPECT_EQ(reports.size(), 3 * kWindows);
  EXPECT_EQ(spool.unshipped_count(), 0u);
  auto op = server->operator_client();
  for (const Pipeline& p : service.pipelines_of(synthetic_planner(small_size()))) {
    const auto v =
        op.freeze_version({p.fingerprint, p.statistic_name, {0.1}, calibration::AllSessions{}, ""});
    EXPECT_EQ(v.n, kWindows);
    EXPECT_EQ(v.windows, kWindows);
  }
}

// Assumption 1 at the wire: two planner identities on one vehicle (an A/B test, or a planner
// update rolling out) are two pipelines. A version calibrated for one is never applied to the
// other, and one Outcome closes the residual loop of both.
TEST(EvaluatorDds, TwoPlannersOnOneVehicleGetTwoCalibrationsAppliedIndependently) {
  TempDir dir;
  CalibrationService server(dir.path / "calibration.sqlite");
  EvaluatorService service(testing::test_config(dir.path, server.port()));
  const QueryData a = synthetic_query(31, small_size());
  QueryData b = a;
  b.planner = "00000000000000b2";  // the same queries, from an updated planner
  const std::vector<Pipeline> pa = service.pipelines_of(a.planner);
  const std::vector<Pipeline> pb = service.pipelines_of(b.planner);
  for (std::size_t i = 0; i < pa.size(); ++i) EXPECT_NE(pa[i].fingerprint, pb[i].fingerprint);

  auto op = server.operator_client();
  op.submit_residuals(calibration_records(pa[0], 19));
  const auto version =
      op.freeze_version({pa[0].fingerprint, "nominal", {0.10}, calibration::AllSessions{}, ""});
  op.set_alias(pa[0].fingerprint, "production", version.version);

  Planner planner(testing::test_dds_settings());
  ASSERT_TRUE(planner.wait_matched());
  // Until A's calibration arrives, re-plan: then both planners ask for the same window.
  std::uint32_t window = 0;
  std::size_t seen = 0;
  for (; window < 200; ++window) {
    QueryData q = a;
    q.window = window;
    q.statistic = "nominal";
    planner.publish(to_message(q));
    if (planner.certificates(++seen).back().status() == v2::OK) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_LT(window, 200u);
  QueryData qa = a, qb = b;
  qa.window = qb.window = ++window;
  planner.publish(to_message(qa));
  planner.publish(to_message(qb));
  const auto certificates = planner.certificates(seen + 6);
  std::map<std::string, std::vector<v2::Certificate>> by_planner;
  for (const auto& c : certificates) {
    if (c.window_id() == window) by_planner[c.planner_fingerprint()].push_back(c);
  }
  ASSERT_EQ(by_planner[a.planner].size(), 3u);
  ASSERT_EQ(by_planner[b.planner].size(), 3u);
  EXPECT_EQ(by_statistic(by_planner[a.planner], "nominal", window).status(), v2::OK);
  EXPECT_EQ(by_statistic(by_planner[a.planner], "nominal", window).calibration_version(),
            static_cast<std::int64_t>(version.version));
  for (const auto& c : by_planner[b.planner]) {
    EXPECT_EQ(c.status(), v2::NO_CALIBRATION) << c.statistic();
    EXPECT_EQ(c.q_hat(), kInf);
    EXPECT_FALSE(c.certified());
  }
  // Same query values, same selections; only the identity (and so the q̂) differs.
  EXPECT_EQ(by_statistic(by_planner[a.planner], "cvar0.30", window).selected_index(),
            by_statistic(by_planner[b.planner], "cvar0.30", window).selected_index());

  planner.publish(to_message(qa.vehicle, qa.session, qa.window, synthetic_outcome(qa, 31)));
  const auto reports = planner.residuals(6);
  std::map<std::string, std::set<std::string>> fingerprints;
  for (const auto& r : reports) {
    if (r.window_id() == window) fingerprints[r.planner_fingerprint()].insert(r.fingerprint());
  }
  EXPECT_EQ(fingerprints[a.planner].size(), 3u);
  EXPECT_EQ(fingerprints[b.planner].size(), 3u);
  EXPECT_EQ(fingerprints[b.planner].count(pb[0].fingerprint), 1u);
}

// A participant that sends the query type's name with bytes Fast CDR cannot decode (here an
// unknown encapsulation kind). One such sample must not end the evaluator.
class UndecodableQuery : public v2::PlanningQueryPubSubType {
 public:
  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override {
    if (!v2::PlanningQueryPubSubType::serialize(data, payload)) return false;
    payload->data[1] = 7;  // neither CDR_BE nor CDR_LE
    return true;
  }
};

TEST(EvaluatorDds, AnUndecodableSampleIsDroppedAndTheServiceKeepsServing) {
  TempDir dir;
  EvaluatorService service(testing::test_config(dir.path));
  DdsParticipant hostile(testing::test_dds_settings(), "hostile-planner");
  // TypeSupport takes ownership of the pointer it is given (its only constructor).
  eprosima::fastdds::dds::TypeSupport type(std::make_unique<UndecodableQuery>().release());
  ASSERT_EQ(type.register_type(hostile.participant()), ReturnCode_t::RETCODE_OK);
  auto* topic = hostile.participant()->create_topic(kQueryTopic, type.get_type_name(),
                                                    eprosima::fastdds::dds::TOPIC_QOS_DEFAULT);
  ASSERT_NE(topic, nullptr);
  auto* publisher =
      hostile.participant()->create_publisher(eprosima::fastdds::dds::PUBLISHER_QOS_DEFAULT);
  auto* writer = publisher->create_datawriter_with_profile(topic, writer_profile("query"));
  ASSERT_NE(writer, nullptr);
  ASSERT_TRUE(wait_for_readers(writer, 1, std::chrono::seconds(20)));
  v2::PlanningQuery bad = to_message(synthetic_query(51, small_size()));
  ASSERT_TRUE(writer->write(&bad));

  Planner planner(testing::test_dds_settings());
  ASSERT_TRUE(planner.wait_matched());
  QueryData good = synthetic_query(52, small_size());
  good.window = 7;
  planner.publish(to_message(good));
  const auto certificates = planner.certificates(3);
  ASSERT_EQ(certificates.size(), 3u);  // the undecodable query got none
  for (const auto& c : certificates) EXPECT_EQ(c.window_id(), 7u);
  EXPECT_EQ(service.stats().queries, 1u);
  publisher->delete_datawriter(writer);
  hostile.participant()->delete_publisher(publisher);
}

TEST(EvaluatorDds, AConfiguredAllowListServesOnlyItsPlanners) {
  TempDir dir;
  EvaluatorConfig config = testing::test_config(dir.path);
  const std::string allowed = synthetic_planner(small_size());
  config.planners = {allowed};
  EvaluatorService service(config);
  Planner planner(testing::test_dds_settings());
  ASSERT_TRUE(planner.wait_matched());
  QueryData q = synthetic_query(41, small_size());
  q.planner = "00000000000000c3";
  planner.publish(to_message(q));
  const auto refused = planner.certificates(3);
  for (const auto& c : refused) {
    EXPECT_EQ(c.status(), v2::INVALID_QUERY);
    EXPECT_EQ(c.reason(),
              "planner_fingerprint: 00000000000000c3 is not a planner this evaluator "
              "serves (config planners)");
    EXPECT_EQ(c.planner_fingerprint(), q.planner);
    EXPECT_TRUE(c.fingerprint().empty());
  }
  q.planner = allowed;
  q.window = 1;
  planner.publish(to_message(q));
  const auto served = planner.certificates(6);
  for (std::size_t i = 3; i < 6; ++i) {
    EXPECT_EQ(served[i].status(), v2::NO_CALIBRATION);
    EXPECT_FALSE(served[i].fingerprint().empty());
  }
}

// With one slot, the identity that queried first held it for good: a planner restarted with
// another configuration was refused until the evaluator restarted.
TEST(EvaluatorDds, AnIdleIdentitysSlotGoesToTheNextPlanner) {
  TempDir dir;
  EvaluatorConfig config = testing::test_config(dir.path);
  config.limits.max_planners = 1;
  config.limits.planner_idle_seconds = 0.5;
  EvaluatorService service(config);
  Planner planner(testing::test_dds_settings());
  ASSERT_TRUE(planner.wait_matched());
  QueryData q = synthetic_query(43, small_size());
  q.planner = "00000000000000a1";
  planner.publish(to_message(q));
  ASSERT_EQ(planner.certificates(3).back().status(), v2::NO_CALIBRATION);
  // The same planner restarted with another configuration: refused while the first is fresh,
  // served once it has been idle for planner_idle_seconds.
  q.planner = "00000000000000b2";
  std::size_t seen = 3;
  v2::Certificate last;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  do {
    q.window = static_cast<std::uint32_t>(seen);
    planner.publish(to_message(q));
    seen += 3;
    last = planner.certificates(seen).back();
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  } while (last.status() == v2::INVALID_QUERY && std::chrono::steady_clock::now() < deadline);
  EXPECT_EQ(last.status(), v2::NO_CALIBRATION) << last.reason();
  EXPECT_EQ(last.planner_fingerprint(), "00000000000000b2");
  EXPECT_FALSE(last.fingerprint().empty());
}

}  // namespace
}  // namespace clearcert::evaluator
