// The evaluator's pure parts: config, message boundary, calibration state, pending windows, spool.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <set>

#include "clearcert/error.hpp"
#include "clearcert/evaluator/calibration_state.hpp"
#include "clearcert/evaluator/certifier.hpp"
#include "clearcert/evaluator/config.hpp"
#include "clearcert/evaluator/dds.hpp"
#include "clearcert/evaluator/pending_windows.hpp"
#include "clearcert/evaluator/pipeline.hpp"
#include "clearcert/evaluator/service.hpp"
#include "clearcert/evaluator/spool.hpp"
#include "clearcert/evaluator/type_support.hpp"
#include "clearcert/fingerprint.hpp"
#include "clearcert/replay/config.hpp"
#include "clearcert/v2/queryPubSubTypes.h"
#include "harness.hpp"
#include "synthetic_query.hpp"

namespace clearcert::evaluator {
namespace {

using testing::TempDir;
using namespace std::chrono_literals;

std::string field_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InvalidArgument& e) {
    return e.field();
  }
  return "<no error>";
}

// A directory for configuration files, with the QoS profiles where a config's default looks.
void add_qos_file(const TempDir& dir) {
  std::filesystem::create_directories(dir.path / "qos");
  std::filesystem::copy_file(
      std::filesystem::path(CLEARCERT_SOURCE_DIR) / "deploy/qos/clearcert.xml",
      dir.path / "qos/clearcert.xml");
}

TEST(EvaluatorConfig, DeployedConfigLoadsAndGivesTheReplaysFingerprints) {
  const EvaluatorConfig c =
      load_config(std::filesystem::path(CLEARCERT_SOURCE_DIR) / "deploy/evaluator.yaml");
  EXPECT_EQ(c.calibration.alias, "production");
  EXPECT_EQ(c.dds.qos_file.filename(), "clearcert.xml");
  EXPECT_TRUE(std::filesystem::exists(c.dds.qos_file));
  EXPECT_TRUE(c.planners.empty());  // any identity, up to the limit
  // The replay planner's identity for the replay's defaults, combined with the shipped
  // settings, gives exactly the fingerprints `clearcert replay` writes.
  const replay::ReplayConfig replay_defaults;
  const std::string planner = planner_fingerprint(replay::planner_config(replay_defaults));
  const auto pipelines = make_pipelines(planner, c.pipeline);
  ASSERT_EQ(pipelines.size(), 3u);
  for (std::size_t i = 0; i < pipelines.size(); ++i) {
    EXPECT_EQ(pipelines[i].fingerprint,
              replay::pipeline_fingerprint(replay_defaults, replay_defaults.statistics[i]));
  }
  EXPECT_EQ(pipelines[1].statistic_name, "cvar0.30");
  EXPECT_EQ(c.spool.linger_seconds, 10.0);  // a vehicle's shipments: fuller batches
}

TEST(EvaluatorConfig, UnknownKeysAndBadValuesNameTheSetting) {
  TempDir dir;
  add_qos_file(dir);
  auto write = [&](const std::string& text) {
    const auto p = dir.path / "c.yaml";
    std::ofstream(p) << text;
    return p;
  };
  EXPECT_EQ(field_of([&] { load_config(write("calibration: {etaa: 0.1}\n")); }),
            "config.calibration.etaa");
  // Named by the core's parameter (eta, selector), by yaml-cpp not at all (a bad conversion,
  // exit 1), by the DDS plugins' file property: each is named by its key now.
  const std::pair<const char*, const char*> named[] = {
      {"calibration: {eta: 1.5}\n", "config.calibration.eta"},
      {"pipeline: {selector: {kind: safety-gate}}\n", "config.pipeline.selector.kind"},
      {"pipeline: {statistics: [{a: 1}]}\n", "config.pipeline.statistics[0]"},
      {"dds: {security: {enabled: true, identity_ca: /nope/ca.pem}}\n",
       "config.dds.security.identity_ca"},
  };
  for (const auto& [yaml, field] : named) {
    EXPECT_EQ(field_of([&] { load_config(write(yaml)); }), field) << yaml;
  }
  EXPECT_EQ(field_of([&] { load_config(dir.path / "absent.yaml"); }), "config");
  try {
    load_config(dir.path / "absent.yaml");
  } catch (const InvalidArgument& e) {
    EXPECT_NE(e.reason().find("does not exist"), std::string::npos) << e.what();
  }
  EXPECT_EQ(field_of([&] {
              load_config(write("calibration: {enabled: true, address: \"127.0.0.1:50051,\"}\n"));
            }),
            "config.calibration.address");
  EXPECT_EQ(field_of([&] { load_config(write("pipeline: {statistics: [nominal, cvarX]}\n")); }),
            "config.pipeline.statistics[1]");
  EXPECT_EQ(field_of([&] { load_config(write("pipeline: {alpha: -1}\n")); }),
            "config.pipeline.alpha");
  // The planner's settings are the planner's: the evaluator no longer reads them.
  EXPECT_EQ(field_of([&] { load_config(write("pipeline: {replay_config: r.json}\n")); }),
            "config.pipeline.replay_config");
  EXPECT_EQ(field_of([&] { load_config(write("limits: {max_agents: many}\n")); }),
            "config.limits.max_agents");
  for (const char* limit : {"max_candidates", "max_steps", "max_agents", "max_samples"}) {
    EXPECT_EQ(field_of([&] { load_config(write(std::string("limits: {") + limit + ": 0}\n")); }),
              std::string("config.limits.") + limit);
  }
  EXPECT_EQ(field_of([&] { load_config(write("dds: {security: {enabled: true}}\n")); }),
            "config.dds.security.identity_ca");
  EXPECT_EQ(field_of([&] { load_config(write("planners: [0123456789abcdef, ABC]\n")); }),
            "config.planners[1]");
  EXPECT_EQ(
      field_of([&] { load_config(write("planners: [0123456789abcdef, 0123456789abcdef]\n")); }),
      "config.planners[1]");
  EXPECT_EQ(field_of([&] {
              load_config(
                  write("planners: [0123456789abcdef, 0123456789abcde0]\n"
                        "limits: {max_planners: 1}\n"));
            }),
            "config.planners");
  for (const char* linger : {"-1", ".nan", ".inf", "3601"}) {
    EXPECT_EQ(field_of([&] {
                load_config(write(std::string("spool: {linger_seconds: ") + linger + "}\n"));
              }),
              "config.spool.linger_seconds")
        << linger;
  }
  EXPECT_EQ(load_config(write("spool: {linger_seconds: 0}\n")).spool.linger_seconds, 0.0);
  EXPECT_EQ(load_config(write("planners: [0123456789abcdef]\n")).planners,
            std::vector<std::string>{"0123456789abcdef"});
  // A different α is a different pipeline.
  const auto changed = load_config(write("pipeline: {alpha: 20}\n"));
  const std::string planner = synthetic_planner();
  EXPECT_NE(make_pipelines(planner, changed.pipeline)[0].fingerprint,
            make_pipelines(planner, PipelineSettings{})[0].fingerprint);
}

// Each duration becomes a std::chrono type: 1e12 s or .inf overflowed into a negative time
// ("stale after -9.22337e+09 s"), 1e17 into "retrying every -9223372036854775808 ms", and
// 0.0001 rounded to 0 ms. Out of its range, each is an error naming the key.
TEST(EvaluatorConfig, DurationsOutsideTheirRangeNameTheSetting) {
  TempDir dir;
  add_qos_file(dir);
  auto load = [&](const std::string& section, const std::string& key, const std::string& value) {
    const auto p = dir.path / "c.yaml";
    std::ofstream(p) << section << ": {" << key << ": " << value << "}\n";
    return load_config(p);
  };
  const std::pair<const char*, const char*> keys[] = {{"calibration", "stale_after_seconds"},
                                                      {"calibration", "reconnect_seconds"},
                                                      {"spool", "retry_seconds"},
                                                      {"pending", "ttl_seconds"}};
  for (const auto& [section, key] : keys) {
    const std::string field = std::string("config.") + section + "." + key;
    for (const char* bad : {"1e12", "1e17", "1e300", ".inf", ".nan", "0", "-1", "0.0001"}) {
      EXPECT_EQ(field_of([&] { load(section, key, bad); }), field) << bad;
    }
    EXPECT_NO_THROW(load(section, key, "0.001")) << field;
    EXPECT_NO_THROW(load(section, key, "3600")) << field;
  }
  EXPECT_EQ(to_duration<std::chrono::milliseconds>(0.001), 1ms);
  EXPECT_EQ(to_duration<std::chrono::milliseconds>(0.0015), 2ms);  // up, never to 0
  EXPECT_EQ(to_duration<Clock::duration>(86400), std::chrono::hours(24));
}

// docs/evaluator.md promised dds.qos_file qos/clearcert.xml while the default was empty, and
// the evaluator then failed with Fast DDS's "Profile 'clearcert_certificate_writer' not found".
TEST(EvaluatorConfig, TheDefaultFilesLieBesideTheConfigAndAMissingQosFileIsNamed) {
  TempDir dir;
  const auto yaml = dir.path / "evaluator.yaml";
  std::ofstream(yaml) << "log_level: warn\n";
  EXPECT_EQ(field_of([&] { load_config(yaml); }), "config.dds.qos_file");
  add_qos_file(dir);
  const EvaluatorConfig c = load_config(yaml);
  EXPECT_EQ(c.dds.qos_file, dir.path / "qos/clearcert.xml");
  EXPECT_EQ(c.spool.path, dir.path / "evaluator-spool.sqlite");  // not the working directory's

  EvaluatorConfig unset = testing::test_config(dir.path);
  unset.dds.qos_file.clear();
  EXPECT_EQ(field_of([&] { EvaluatorService service(unset); }), "config.dds.qos_file");
}

// A QoS file with the participant profile alone, no endpoint profile.
std::filesystem::path participant_only_qos_file(const TempDir& dir) {
  const auto qos = dir.path / "participant-only.xml";
  std::ofstream(qos) << R"(<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles>
<participant profile_name="clearcert_participant"><rtps/></participant>
</profiles></dds>
)";
  return qos;
}

void expect_the_missing_writer_profile_named(const EvaluatorConfig& config) {
  try {
    EvaluatorService service(config);
    ADD_FAILURE() << "started without endpoint profiles";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "config.dds.qos_file");
    EXPECT_NE(e.reason().find("clearcert_certificate_writer"), std::string::npos) << e.what();
    EXPECT_NE(e.reason().find(config.dds.qos_file.string()), std::string::npos) << e.what();
  }
}

TEST(EvaluatorConfig, AQosFileWithoutTheEndpointProfilesIsNamed) {
  TempDir dir;
  EvaluatorConfig config = testing::test_config(dir.path);
  config.dds.qos_file = participant_only_qos_file(dir);
  expect_the_missing_writer_profile_named(config);
}

// Fast DDS keeps the profiles of every file a process loaded in one registry, and the checks
// asked it: after a complete file (deploy/qos/clearcert.xml, as another test or service in the
// process loads it) a file without endpoint profiles, or without the participant profile,
// passed, and its endpoints took the other file's QoS.
TEST(EvaluatorConfig, ProfilesLoadedBeforeFromAnotherFileDoNotStandInForTheNamedFiles) {
  TempDir dir;
  EvaluatorConfig config = testing::test_config(dir.path);  // the complete deployed file
  { EvaluatorService complete(config); }  // its profiles are now in the process's registry
  config.dds.qos_file = participant_only_qos_file(dir);
  expect_the_missing_writer_profile_named(config);

  const auto endpoints_only = dir.path / "endpoints-only.xml";
  std::ofstream(endpoints_only) << R"(<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles>
<data_writer profile_name="clearcert_certificate_writer"><topic><historyQos><kind>KEEP_LAST</kind></historyQos></topic></data_writer>
</profiles></dds>
)";
  try {
    check_participant_profile(endpoints_only, "clearcert_participant", "config.dds.qos_file",
                              "config.dds.participant_profile");
    ADD_FAILURE() << "a file without the participant profile was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "config.dds.participant_profile");
    EXPECT_EQ(e.reason(), std::string("no participant profile 'clearcert_participant' in ")
                              .append(endpoints_only.string()));
  }
  const std::optional<QosFileProfiles> profiles = read_qos_profiles(endpoints_only);
  ASSERT_TRUE(profiles.has_value());
  EXPECT_TRUE(profiles->participants.empty());
  EXPECT_EQ(profiles->writers, std::set<std::string>{"clearcert_certificate_writer"});
  EXPECT_TRUE(profiles->readers.empty());
}

// Both were found only once the service ran, exit 1 naming no key: the TLS root as "cannot read
// …/certs/ca.pem" (the template's comment named ca.pem, make-dev-certs.sh writes ca.crt), the
// profile as "no participant profile 'clearcert_participant_tcp' in …".
TEST(EvaluatorConfig, AMissingRootCertificateOrAnUnknownParticipantProfileIsNamed) {
  TempDir dir;
  add_qos_file(dir);
  const auto yaml = dir.path / "c.yaml";
  auto load = [&](const std::string& text) {
    std::ofstream(yaml) << text;
    return load_config(yaml);
  };
  try {
    load("calibration: {insecure: false, root_certificate: certs/ca.pem}\n");
    ADD_FAILURE() << "a missing root certificate was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "config.calibration.root_certificate");
    EXPECT_EQ(e.reason(), (dir.path / "certs/ca.pem").string() + " does not exist");
  }
  std::filesystem::create_directories(dir.path / "certs");
  std::ofstream(dir.path / "certs/ca.crt") << "-----BEGIN CERTIFICATE-----\n";
  EXPECT_EQ(load("calibration: {insecure: false, root_certificate: certs/ca.crt}\n")
                .calibration.root_certificate,
            dir.path / "certs/ca.crt");
  // Not read when calibration is off, nor to print fingerprints.
  EXPECT_NO_THROW(load("calibration: {enabled: false, root_certificate: certs/ca.pem}\n"));
  std::ofstream(yaml) << "calibration: {root_certificate: certs/ca.pem}\n";
  EXPECT_NO_THROW(load_config(yaml, Files::kUnchecked));

  try {
    load("dds: {participant_profile: clearcert_participant_tcp}\n");
    ADD_FAILURE() << "an unknown participant profile was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "config.dds.participant_profile");
    EXPECT_EQ(e.reason(), std::string("no participant profile 'clearcert_participant_tcp' in ")
                              .append((dir.path / "qos/clearcert.xml").string()));
  }
  EXPECT_EQ(load("dds: {participant_profile: clearcert_participant_udp}\n").dds.participant_profile,
            "clearcert_participant_udp");
  std::ofstream(yaml) << "dds: {participant_profile: clearcert_participant_tcp}\n";
  EXPECT_NO_THROW(load_config(yaml, Files::kUnchecked));
}

TEST(EvaluatorConfig, AnUnusableSpoolPathIsNamedAtStartUp) {
  TempDir dir;
  std::ofstream(dir.path / "file") << "not a directory\n";
  EvaluatorConfig config = testing::test_config(dir.path);
  config.spool.path = dir.path / "file" / "spool.sqlite";
  EXPECT_EQ(field_of([&] { EvaluatorService service(config); }), "config.spool.path");
}

TEST(EvaluatorPlanners, EachIdentityHasItsOwnPipelinesAndTheAllowListIsEnforced) {
  const std::string a = "0123456789abcdef", b = "fedcba9876543210", c = "00000000000000ff";
  PlannerRegistry any(PipelineSettings{}, {}, 2);
  const auto first = any.pipelines_of(a);
  EXPECT_TRUE(first.added);
  const auto again = any.pipelines_of(a);
  EXPECT_FALSE(again.added);
  EXPECT_EQ(again.pipelines, first.pipelines);
  const auto other = any.pipelines_of(b);  // an A/B test: the second planner of a vehicle
  ASSERT_EQ(other.pipelines->size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NE((*other.pipelines)[i].fingerprint, (*first.pipelines)[i].fingerprint);
    EXPECT_EQ((*other.pipelines)[i].fingerprint,
              pipeline_fingerprint(b, (*other.pipelines)[i].settings));
  }
  EXPECT_EQ(field_of([&] { any.pipelines_of(c); }), "planner_fingerprint");  // over the limit
  EXPECT_EQ(field_of([&] { any.pipelines_of(""); }), "planner_fingerprint");
  EXPECT_EQ(field_of([&] { any.pipelines_of("0123456789ABCDEF"); }), "planner_fingerprint");

  PlannerRegistry only_a(PipelineSettings{}, {a}, 8);
  EXPECT_TRUE(only_a.pipelines_of(a).added);
  EXPECT_EQ(field_of([&] { only_a.pipelines_of(b); }), "planner_fingerprint");
  for (const Pipeline& p : only_a.unbound()) EXPECT_TRUE(p.fingerprint.empty());
}

// limits.max_planners is "planner identities served at once": a slot was never freed, so with
// one slot a planner restarted with another configuration was refused until the evaluator
// restarted. An identity idle for planner_idle_seconds now frees its slot; allow-listed ones
// are served for good.
TEST(EvaluatorPlanners, AnIdleIdentityFreesItsSlotAndAnAllowListedOneNever) {
  const std::string a = "0123456789abcdef", b = "fedcba9876543210";
  const auto t0 = PlannerRegistry::Clock::now();
  PlannerRegistry one(PipelineSettings{}, {}, 1, 10s);
  const auto first = one.pipelines_of(a, t0);
  EXPECT_TRUE(first.added);
  EXPECT_EQ(one.pipelines_of(a, t0 + 8s).pipelines, first.pipelines);  // a queries on
  EXPECT_EQ(field_of([&] { one.pipelines_of(b, t0 + 17s); }), "planner_fingerprint");
  const auto restarted = one.pipelines_of(b, t0 + 18s);  // a idle for 10 s
  EXPECT_TRUE(restarted.added);
  ASSERT_EQ(restarted.released.size(), 1u);
  EXPECT_EQ(restarted.released[0].planner, a);
  EXPECT_EQ(restarted.released[0].pipelines, first.pipelines);  // what the service unwatches
  EXPECT_EQ(field_of([&] { one.pipelines_of(a, t0 + 19s); }), "planner_fingerprint");
  EXPECT_TRUE(one.release_idle(t0 + 27s).empty());
  ASSERT_EQ(one.release_idle(t0 + 28s).size(), 1u);
  EXPECT_TRUE(one.pipelines_of(a, t0 + 29s).added);  // served anew

  PlannerRegistry pinned(PipelineSettings{}, {a}, 1, 10s);
  EXPECT_TRUE(pinned.pipelines_of(a, t0).added);
  EXPECT_TRUE(pinned.release_idle(t0 + 1000s).empty());
  EXPECT_FALSE(pinned.pipelines_of(a, t0 + 1001s).added);
}

TEST(EvaluatorMessages, TheViewReadsTheMessageInPlaceAndHoldsItsValues) {
  const QueryData q = synthetic_query(3, {5, 11, 3, 4});
  const v2::PlanningQuery m = to_message(q);
  const QueryView view = view_query(m, QueryLimits{});
  EXPECT_EQ(view.planner, q.planner);
  EXPECT_EQ(view.candidate_count, q.candidate_count);
  EXPECT_EQ(view.futures, q.futures);
  // No copy: the spans point into the received sample's flat arrays.
  EXPECT_EQ(static_cast<const void*>(view.candidates.data()),
            static_cast<const void*>(m.candidates().data()));
  EXPECT_EQ(static_cast<const void*>(view.predicted.data()),
            static_cast<const void*>(m.futures().data()));
  ASSERT_EQ(view.predicted.size(), q.predicted.size());
  for (std::size_t i = 0; i < q.predicted.size(); ++i) {
    EXPECT_EQ(view.predicted[i].x, q.predicted[i].x);
    EXPECT_EQ(view.predicted[i].y, q.predicted[i].y);
    EXPECT_EQ(view.predicted[i].yaw, q.predicted[i].yaw);
  }
  for (std::size_t i = 0; i < q.candidates.size(); ++i) {
    EXPECT_EQ(view.candidates[i].yaw, q.candidates[i].yaw);
  }
  EXPECT_EQ(view.valid, q.valid);
  EXPECT_EQ(view.native_index, q.native_index);
  EXPECT_TRUE(std::equal(view.native_scores.begin(), view.native_scores.end(),
                         q.native_scores.begin(), q.native_scores.end()));
}

TEST(EvaluatorMessages, EveryShapeErrorNamesTheMessagesField) {
  const QueryData q = synthetic_query(3, {5, 11, 3, 4});
  const auto field = [&](const std::function<void(v2::PlanningQuery&)>& edit) {
    v2::PlanningQuery m = to_message(q);
    edit(m);
    return field_of([&] { view_query(m, QueryLimits{}); });
  };
  EXPECT_EQ(field([](auto&) {}), "<no error>");
  EXPECT_EQ(field([](auto& m) { m.planner_fingerprint(""); }), "planner_fingerprint");
  EXPECT_EQ(field([](auto& m) { m.planner_fingerprint("replay-planner"); }), "planner_fingerprint");
  EXPECT_EQ(field([](auto& m) { m.vehicle_id(""); }), "vehicle_id");
  EXPECT_EQ(field([](auto& m) { m.step_seconds(0); }), "step_seconds");
  EXPECT_EQ(field([](auto& m) { m.ego_box().width(-1); }), "ego_box.width");
  EXPECT_EQ(field([](auto& m) { m.candidate_count(0); }), "candidate_count");
  EXPECT_EQ(field([](auto& m) { m.candidate_count(65); }), "candidate_count");
  EXPECT_EQ(field([](auto& m) { m.steps(0); }), "steps");
  EXPECT_EQ(field([](auto& m) { m.steps(12); }), "candidates");  // 3·C·K no longer holds
  EXPECT_EQ(field([](auto& m) { m.candidates().pop_back(); }), "candidates");
  EXPECT_EQ(field([](auto& m) { m.native_scores().push_back(1); }), "native_scores");
  EXPECT_EQ(field([](auto& m) { m.native_index(5); }), "native_index");
  EXPECT_EQ(field([](auto& m) { m.sample_count(3); }), "futures");
  EXPECT_EQ(field([](auto& m) { m.sample_count(129); }), "sample_count");
  EXPECT_EQ(field([](auto& m) { m.valid().push_back(true); }), "valid");
  EXPECT_EQ(field([](auto& m) { m.futures().resize(m.futures().size() + 3); }), "futures");
  EXPECT_EQ(field([](auto& m) { m.agents()[2].box().length(0); }), "agents[2].box.length");
  // Sides beyond kMaxBoxSize: their reach could overflow (finding 7, docs/error-model.md).
  EXPECT_EQ(field([](auto& m) { m.ego_box().length(1.7e308); }), "ego_box.length");
  EXPECT_EQ(field([](auto& m) { m.agents()[1].box().width(2 * kMaxBoxSize); }),
            "agents[1].box.width");
  EXPECT_EQ(field([](auto& m) { m.agents()[1].box().width(kMaxBoxSize); }), "<no error>");
  EXPECT_EQ(field([](auto& m) { m.agents().resize(33); }), "agents");
}

TEST(EvaluatorCertifier, AnInvalidPoseIsNamedAsTheMessagesFlatIndex) {
  const auto pipelines = make_pipelines(synthetic_planner({5, 11, 3, 4}), PipelineSettings{});
  const CalibrationState state({}, 10s, 0.1);
  QueryData q = synthetic_query(3, {5, 11, 3, 4});
  const auto certify = [&](const v2::PlanningQuery& m) {
    const QueryView view = view_query(m, QueryLimits{});  // shapes only: passes
    return field_of([&] { certify_query(view, pipelines, state, {}, Clock::now()); });
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  v2::PlanningQuery m = to_message(q);
  EXPECT_EQ(certify(m), "<no error>");
  // Candidate 2, step 7, yaw: index 3·(2·11 + 7) + 2.
  m.candidates()[3 * (2 * 11 + 7) + 2] = nan;
  EXPECT_EQ(certify(m), "candidates[89]");
  // Future 4 (a sample), agent 1, step 5, y: index 3·((4·3 + 1)·11 + 5) + 1.
  m = to_message(q);
  const std::size_t present = (1 * 11 + 5);
  ASSERT_EQ(q.valid[present], 1);
  m.futures()[3 * ((4 * 3 + 1) * 11 + 5) + 1] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(certify(m), "futures[445]");
  // Coordinates beyond ±kMaxCoordinate, in a candidate (its x) and in a future (its y); at
  // the bound itself the query is evaluated.
  m = to_message(q);
  m.candidates()[3 * 11] = -2e9;
  EXPECT_EQ(certify(m), "candidates[33]");
  m = to_message(q);
  m.futures()[3 * present + 1] = std::nextafter(kMaxCoordinate, 1e300);
  EXPECT_EQ(certify(m), "futures[" + std::to_string(3 * present + 1) + "]");
  m.futures()[3 * present + 1] = kMaxCoordinate;
  EXPECT_EQ(certify(m), "<no error>");
  // An absent pose is never read: whatever it holds, the query is evaluated.
  m = to_message(q);
  std::size_t absent = q.valid.size();
  for (std::size_t i = 0; i < q.valid.size(); ++i) {
    if (q.valid[i] == 0) absent = i;
  }
  ASSERT_LT(absent, q.valid.size()) << "the synthetic query has an agent that leaves";
  for (std::size_t f = 0; f < q.futures; ++f) m.futures()[3 * (f * 3 * 11 + absent)] = nan;
  EXPECT_EQ(certify(m), "<no error>");
}

// What a participant of any vendor can put on the wire: bytes that Fast CDR cannot decode
// into the type. fastddsgen's own type support throws for some of them (into the DDS reader's
// thread); the one the evaluator registers reports a failed deserialization.
TEST(EvaluatorTypeSupport, UndecodableSamplesAreRejectedNotThrown) {
  using Payload = eprosima::fastrtps::rtps::SerializedPayload_t;  // owns its buffer; no copies
  using Bytes = std::vector<std::uint8_t>;
  const auto serialize = [](const v2::PlanningQuery& m) {
    v2::PlanningQueryPubSubType type;
    Payload payload(type.getSerializedSizeProvider(const_cast<v2::PlanningQuery*>(&m))());
    EXPECT_TRUE(type.serialize(const_cast<v2::PlanningQuery*>(&m), &payload));
    return Bytes(payload.data, payload.data + payload.length);
  };
  const auto load = [](const Bytes& bytes, Payload& payload) {
    std::memcpy(payload.data, bytes.data(), bytes.size());
    payload.length = static_cast<std::uint32_t>(bytes.size());
  };
  const auto decodes = [&](const Bytes& bytes) {
    Payload payload(static_cast<std::uint32_t>(bytes.size()));
    load(bytes, payload);
    SafeDecoding<v2::PlanningQueryPubSubType> type;
    v2::PlanningQuery out;
    return type.deserialize(&payload, &out);
  };
  QueryData q = synthetic_query(3, {2, 3, 1, 1});
  q.native_index.reset();
  const Bytes without = serialize(to_message(q));
  q.native_index = 1;
  const Bytes with = serialize(to_message(q));
  ASSERT_TRUE(decodes(without));
  // The first byte that differs is has_native_index; a boolean must be 0 or 1.
  std::size_t flag = 0;
  while (flag < with.size() && with[flag] == without[flag]) ++flag;
  ASSERT_LT(flag, with.size());
  Bytes bad_bool = without;
  bad_bool[flag] = 2;
  Bytes bad_encapsulation = without;
  bad_encapsulation[1] = 7;  // neither CDR_BE (0) nor CDR_LE (1)
  for (const Bytes& bad : {bad_bool, bad_encapsulation}) {
    Payload payload(static_cast<std::uint32_t>(bad.size()));
    load(bad, payload);
    v2::PlanningQueryPubSubType generated;
    v2::PlanningQuery out;
    EXPECT_ANY_THROW(generated.deserialize(&payload, &out))
        << "fastddsgen's type support no longer throws: SafeDecoding may go";
    EXPECT_FALSE(decodes(bad));
  }
  EXPECT_FALSE(decodes(Bytes(without.begin(), without.begin() + without.size() / 2)));
}

TEST(EvaluatorMessages, OutcomeMustMatchTheQuerysSteps) {
  const QueryData q = synthetic_query(3, {5, 11, 3, 4});
  const v2::Outcome m = to_message("v", "s", 0, synthetic_outcome(q, 3));
  EXPECT_EQ(outcome_from_message(m, 11, QueryLimits{}).agent_count, 5u);
  EXPECT_EQ(field_of([&] { outcome_from_message(m, 12, QueryLimits{}); }), "steps");
  v2::Outcome bad = m;
  bad.poses()[4] = std::numeric_limits<double>::quiet_NaN();  // agent 0, step 1, y
  EXPECT_EQ(field_of([&] { outcome_from_message(bad, 11, QueryLimits{}); }), "poses[4]");
  bad = m;
  bad.valid().pop_back();
  EXPECT_EQ(field_of([&] { outcome_from_message(bad, 11, QueryLimits{}); }), "valid");
}

TEST(EvaluatorCertifier, UnknownStatisticIsAnInvalidArgument) {
  const auto pipelines = make_pipelines(synthetic_planner(), PipelineSettings{});
  EXPECT_EQ(requested_pipelines("", pipelines).size(), 3u);
  EXPECT_EQ(requested_pipelines("cvar0.10", pipelines), std::vector<std::size_t>{2});
  EXPECT_EQ(field_of([&] { requested_pipelines("cvar0.20", pipelines); }), "statistic");
  EXPECT_EQ(field_of([&] { requested_pipelines("mean", pipelines); }), "statistic");
  // Found by planning_query_fuzz: a β that only rounds to a pipeline's β is not that pipeline.
  EXPECT_EQ(field_of([&] { requested_pipelines("cvar0.095", pipelines); }), "statistic");
  EXPECT_EQ(field_of([&] { requested_pipelines("cvar0.304", pipelines); }), "statistic");
  EXPECT_EQ(requested_pipelines("cvar3e-1", pipelines), std::vector<std::size_t>{1});
}

// Found by tests/fuzz/planning_query_fuzz: a query without sampled futures passed the boundary
// and the core then rejected it for CVaR, naming its own field (predicted.futures).
TEST(EvaluatorCertifier, CvarWithoutSampledFuturesNamesTheMessagesField) {
  const auto pipelines = make_pipelines(synthetic_planner(), PipelineSettings{});
  const CalibrationState state({}, 10s, 0.1);
  QueryData q = synthetic_query(4, {5, 11, 3, 0});  // three agents, no samples
  const auto certify = [&](const std::string& statistic) {
    q.statistic = statistic;
    const v2::PlanningQuery m = to_message(q);
    const QueryView view = view_query(m, QueryLimits{});
    return field_of([&] { certify_query(view, pipelines, state, {}, Clock::now()); });
  };
  EXPECT_EQ(certify("cvar0.30"), "sample_count");
  EXPECT_EQ(certify(""), "sample_count");       // every pipeline, CVaR among them
  EXPECT_EQ(certify("nominal"), "<no error>");  // needs no samples
  q = synthetic_query(4, {5, 11, 0, 0});        // no agents at all
  EXPECT_EQ(certify("cvar0.10"), "sample_count");
}

// Audit3 D1: a query with no predicted agent has m̂ = +∞ for every candidate. It was certified
// with a lower bound of +∞, though no calibration window has an m̂ of +∞ (the residual loop
// drops them). It keeps its calibration status, is not certified, has no bound (−∞), and its
// reason says why.
TEST(EvaluatorCertifier, NoPredictedAgentIsNotCertifiedAndTheReasonSaysWhy) {
  const auto pipelines = make_pipelines(synthetic_planner(), PipelineSettings{});
  std::map<std::string, std::string> served;
  for (const Pipeline& p : pipelines) served.emplace(p.fingerprint, p.statistic_name);
  CalibrationState state(served, 10s, 0.1);
  for (const Pipeline& p : pipelines) {
    state.stream_up(p.fingerprint);
    ASSERT_TRUE(state.apply(p.fingerprint, {p.fingerprint, p.statistic_name, 1, 0.5}));
  }
  QueryData q = synthetic_query(4, {5, 11, 0, 0});  // no agents
  q.statistic = "nominal";
  const v2::PlanningQuery m = to_message(q);
  const QueryView view = view_query(m, QueryLimits{});
  const auto t0 = Clock::now();
  const CertifiedQuery ok = certify_query(view, pipelines, state, {}, t0);
  ASSERT_EQ(ok.certificates.size(), 1u);
  const v2::Certificate& c = ok.certificates[0];
  EXPECT_EQ(c.plan_time_margin(), std::numeric_limits<double>::infinity());
  EXPECT_EQ(c.status(), v2::OK);
  EXPECT_FALSE(c.certified());
  EXPECT_EQ(c.lower_bound(), -std::numeric_limits<double>::infinity());
  EXPECT_EQ(c.reason().rfind("plan_time_margin: is +inf", 0), 0u) << c.reason();
  // Stale: the calibration's reason, and still no bound.
  for (const Pipeline& p : pipelines) state.stream_lost(p.fingerprint, t0);
  const CertifiedQuery stale = certify_query(view, pipelines, state, {}, t0 + 11s);
  EXPECT_EQ(stale.certificates[0].status(), v2::STALE_CALIBRATION);
  EXPECT_EQ(stale.certificates[0].lower_bound(), -std::numeric_limits<double>::infinity());
  EXPECT_EQ(stale.certificates[0].reason().rfind("calibration_version:", 0), 0u);
}

// The certified flag itself, with a finite m̂ (above, m̂ = +∞ is not certified whatever the
// calibration's status): certified under an OK calibration whose q̂ + ρ it reaches, not under
// one it does not reach, nor under a stale one or none, with the bound m̂ − q̂ in every case.
// The calibration's age is the `now` of each call, not the wall clock.
TEST(EvaluatorCertifier, AFiniteMarginIsCertifiedOnlyUnderAnOkCalibrationItClears) {
  const auto pipelines = make_pipelines(synthetic_planner(), PipelineSettings{});
  std::map<std::string, std::string> served;
  for (const Pipeline& p : pipelines) served.emplace(p.fingerprint, p.statistic_name);
  CalibrationState state(served, 10s, 0.1);
  QueryData q = synthetic_query(4, {5, 11, 2, 8});
  q.statistic = "nominal";
  const v2::PlanningQuery m = to_message(q);
  const QueryView view = view_query(m, QueryLimits{});
  CalibrationSettings settings;
  settings.rho = 0.2;
  const auto t0 = Clock::now();
  auto certificate = [&](Clock::time_point now) {
    const CertifiedQuery out = certify_query(view, pipelines, state, settings, now);
    EXPECT_EQ(out.certificates.size(), 1u);
    return out.certificates.at(0);
  };

  const v2::Certificate none = certificate(t0);
  const double m_hat = none.plan_time_margin();
  ASSERT_TRUE(std::isfinite(m_hat)) << "two predicted agents give a finite m̂";
  EXPECT_EQ(none.status(), v2::NO_CALIBRATION);
  EXPECT_FALSE(none.certified());

  const auto apply = [&](std::uint64_t version, double q_hat) {
    for (const Pipeline& p : pipelines) {
      state.stream_up(p.fingerprint);
      ASSERT_TRUE(state.apply(p.fingerprint, {p.fingerprint, p.statistic_name, version, q_hat}));
    }
  };
  const double cleared = m_hat - 0.25;  // m̂ ≥ q̂ + ρ
  apply(1, cleared);
  const v2::Certificate ok = certificate(t0);
  EXPECT_EQ(ok.status(), v2::OK);
  EXPECT_EQ(ok.q_hat(), cleared);
  EXPECT_EQ(ok.lower_bound(), m_hat - cleared);
  EXPECT_TRUE(ok.certified());

  const double not_cleared = m_hat - 0.15;  // m̂ − q̂ = 0.15 < ρ
  apply(2, not_cleared);
  const v2::Certificate short_of_rho = certificate(t0);
  EXPECT_EQ(short_of_rho.status(), v2::OK);
  EXPECT_EQ(short_of_rho.lower_bound(), m_hat - not_cleared);
  EXPECT_FALSE(short_of_rho.certified());

  // Stream lost: still certified while the calibration is kept (10 s), not once it is stale.
  apply(3, cleared);
  for (const Pipeline& p : pipelines) state.stream_lost(p.fingerprint, t0);
  const v2::Certificate kept = certificate(t0 + 9s);
  EXPECT_EQ(kept.status(), v2::OK);
  EXPECT_TRUE(kept.certified());
  const v2::Certificate stale = certificate(t0 + 11s);
  EXPECT_EQ(stale.status(), v2::STALE_CALIBRATION);
  EXPECT_EQ(stale.calibration_version(), 3);
  EXPECT_EQ(stale.lower_bound(), m_hat - cleared);  // for information only
  EXPECT_FALSE(stale.certified());
  EXPECT_EQ(stale.reason().rfind("calibration_version:", 0), 0u) << stale.reason();
}

TEST(EvaluatorCalibrationState, FailsClosed) {
  CalibrationState state({{"fpA", "nominal"}, {"fpB", "cvar0.30"}}, 10s, 0.1);
  const auto t0 = Clock::now();
  EXPECT_EQ(state.view("fpA", t0).status, CalibrationStatus::kNoCalibration);
  // Another fingerprint's or statistic's version is refused.
  EXPECT_FALSE(state.apply("fpA", {"fpB", "cvar0.30", 1, 0.5}));
  EXPECT_FALSE(state.apply("fpA", {"fpA", "cvar0.30", 1, 0.5}));
  EXPECT_EQ(state.view("fpA", t0).status, CalibrationStatus::kNoCalibration);
  // A version without q̂ for our η is no calibration either.
  state.stream_up("fpA");
  EXPECT_TRUE(state.apply("fpA", {"fpA", "nominal", 1, std::nullopt}));
  EXPECT_EQ(state.view("fpA", t0).status, CalibrationStatus::kNoCalibration);
  EXPECT_TRUE(state.apply("fpA", {"fpA", "nominal", 2, 0.7}));
  const CalibrationView ok = state.view("fpA", t0 + 1h);  // connected: age does not matter
  EXPECT_EQ(ok.status, CalibrationStatus::kOk);
  EXPECT_EQ(ok.version, 2u);
  EXPECT_EQ(ok.q_hat, 0.7);
  EXPECT_EQ(state.view("fpB", t0).status, CalibrationStatus::kNoCalibration);
  // Stream lost: kept for 10 s, then stale.
  state.stream_lost("fpA", t0);
  EXPECT_EQ(state.view("fpA", t0 + 9s).status, CalibrationStatus::kOk);
  const CalibrationView stale = state.view("fpA", t0 + 11s);
  EXPECT_EQ(stale.status, CalibrationStatus::kStale);
  EXPECT_EQ(stale.q_hat, 0.7);
  // Back: fresh again.
  state.stream_up("fpA");
  EXPECT_EQ(state.view("fpA", t0 + 12s).status, CalibrationStatus::kOk);
}

TEST(EvaluatorCalibrationState, APlannerSeenLaterIsServedWithoutAVersion) {
  CalibrationState state({}, 10s, 0.1);
  const auto t0 = Clock::now();
  EXPECT_EQ(state.view("fpA", t0).reason.rfind("fingerprint:", 0), 0u);
  state.add("fpA", "nominal");
  const CalibrationView none = state.view("fpA", t0);
  EXPECT_EQ(none.status, CalibrationStatus::kNoCalibration);
  EXPECT_EQ(none.reason.rfind("calibration_version:", 0), 0u);
  state.stream_up("fpA");
  EXPECT_TRUE(state.apply("fpA", {"fpA", "nominal", 4, 0.25}));
  state.add("fpA", "nominal");  // seen again: keeps its version
  EXPECT_EQ(state.view("fpA", t0).status, CalibrationStatus::kOk);
}

TEST(EvaluatorPendingWindows, BoundedBySizeAndAge) {
  PendingWindows pending(2, 5s);
  const auto t0 = Clock::now();
  pending.put({"v", "s", 0, "p"}, {}, t0);
  pending.put({"v", "s", 1, "p"}, {}, t0 + 1s);
  pending.put({"v", "s", 2, "p"}, {}, t0 + 2s);  // evicts window 0
  EXPECT_EQ(pending.evicted(), 1u);
  EXPECT_TRUE(pending.take("v", "s", 0).empty());
  EXPECT_EQ(pending.expire(t0 + 6500ms), 1u);  // window 1 is 5.5 s old
  EXPECT_EQ(pending.expired(), 1u);
  EXPECT_EQ(pending.take("v", "s", 2).size(), 1u);
  EXPECT_EQ(pending.size(), 0u);
}

TEST(EvaluatorPendingWindows, OneOutcomeAnswersTheWindowOfEveryPlanner) {
  PendingWindows pending(10, 5s);
  const auto t0 = Clock::now();
  PendingWindow a, b, other;
  a.planner = "pa";
  b.planner = "pb";
  other.planner = "pa";
  pending.put({"v", "s", 3, "pa"}, a, t0);
  pending.put({"v", "s", 3, "pb"}, b, t0);
  pending.put({"v", "s", 4, "pa"}, other, t0);  // another window
  pending.put({"w", "s", 3, "pa"}, other, t0);  // another vehicle
  const auto taken = pending.take("v", "s", 3);
  ASSERT_EQ(taken.size(), 2u);
  EXPECT_EQ(taken[0].planner, "pa");
  EXPECT_EQ(taken[1].planner, "pb");
  EXPECT_EQ(pending.size(), 2u);
}

ResidualRow row(const std::string& session, double m_hat) {
  return {0,      "fp", "nominal", "v",   "planner", session, 0,
          "site", 3,    1.5,       m_hat, 0.5,       0.8,     m_hat - 0.5};
}

TEST(EvaluatorSpool, DurableIdempotentAndOrdered) {
  TempDir dir;
  const auto path = dir.path / "spool.sqlite";
  {
    ResidualSpool spool(path);
    const ResidualRow rows[] = {row("a", 1.0), row("b", 2.0), row("a", 9.0)};
    EXPECT_EQ(spool.append(rows), 2u);  // the second "a" is the same key
    EXPECT_EQ(spool.append(std::span(rows, 1)), 0u);
  }
  ResidualSpool spool(path);  // reopened: still there
  const auto spooled_at = spool.oldest_unshipped_spooled_at();
  ASSERT_TRUE(spooled_at);
  const auto now_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                          std::chrono::system_clock::now().time_since_epoch())
                          .count();
  EXPECT_LE(*spooled_at, now_ms);
  EXPECT_GT(*spooled_at, now_ms - 60'000);
  auto unshipped = spool.unshipped(10);
  ASSERT_EQ(unshipped.size(), 2u);
  EXPECT_EQ(unshipped[0].session, "a");
  EXPECT_EQ(unshipped[0].plan_time_margin, 1.0);  // first write wins
  EXPECT_EQ(unshipped[0].selected, 3u);
  EXPECT_EQ(unshipped[0].planner, "planner");
  EXPECT_EQ(unshipped[1].residual, 1.5);
  const std::int64_t first = unshipped[0].id;
  spool.mark_shipped(std::span(&first, 1));
  EXPECT_EQ(spool.unshipped_count(), 1u);
  EXPECT_EQ(spool.shipped_count(), 1u);
  EXPECT_EQ(spool.unshipped(10).front().session, "b");
  spool.prune_shipped(0);
  EXPECT_EQ(spool.shipped_count(), 0u);
  EXPECT_EQ(spool.unshipped_count(), 1u);
  const std::int64_t second = spool.unshipped(10).front().id;
  spool.mark_shipped(std::span(&second, 1));
  EXPECT_FALSE(spool.oldest_unshipped_spooled_at()) << "nothing waits";
}

// A spool written before the planner identity was on the wire has no planner column: it is
// added, and the rows waiting in it are still shipped.
TEST(EvaluatorSpool, AnOlderSpoolGainsThePlannerColumnAndKeepsItsRows) {
  TempDir dir;
  const auto path = dir.path / "old.sqlite";
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    const char* sql =
        "CREATE TABLE residuals (id INTEGER PRIMARY KEY, fingerprint TEXT NOT NULL,"
        " statistic TEXT NOT NULL, vehicle TEXT NOT NULL, session TEXT NOT NULL,"
        " window_id INTEGER NOT NULL, site TEXT NOT NULL, selected INTEGER NOT NULL,"
        " plan_time REAL NOT NULL, plan_time_margin REAL NOT NULL,"
        " realized_certified_margin REAL NOT NULL, realized_distance REAL NOT NULL,"
        " residual REAL NOT NULL, shipped INTEGER NOT NULL DEFAULT 0,"
        " UNIQUE (fingerprint, statistic, session, window_id));"
        "INSERT INTO residuals (fingerprint, statistic, vehicle, session, window_id, site,"
        " selected, plan_time, plan_time_margin, realized_certified_margin, realized_distance,"
        " residual) VALUES ('fp', 'nominal', 'v', 'old', 0, 'site', 1, 0, 1.0, 0.5, 0.8, 0.5);";
    ASSERT_EQ(sqlite3_exec(db, sql, nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
  }
  ResidualSpool spool(path);
  const ResidualRow rows[] = {row("new", 2.0)};
  EXPECT_EQ(spool.append(rows), 1u);
  const auto unshipped = spool.unshipped(10);
  ASSERT_EQ(unshipped.size(), 2u);
  EXPECT_EQ(unshipped[0].session, "old");
  EXPECT_EQ(unshipped[0].planner, "");
  EXPECT_FALSE(spool.oldest_unshipped_spooled_at()) << "the old row's time is unknown";
  EXPECT_EQ(unshipped[1].planner, "planner");
}

}  // namespace
}  // namespace clearcert::evaluator
