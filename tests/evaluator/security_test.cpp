// DDS Security on (PKI-DH, Access-Permissions, AES-GCM-GMAC) with the material that
// deploy/dds-security/make-pki.sh makes: a planner with valid credentials is served; one
// without security, and one whose identity another CA signed, get nothing.
#include <gtest/gtest.h>

#include <cstdlib>
#include <thread>

#include "clearcert/evaluator/service.hpp"
#include "harness.hpp"
#include "synthetic_query.hpp"

namespace clearcert::evaluator {
namespace {

using testing::Planner;
using testing::Process;
using testing::TempDir;

void make_pki(const std::filesystem::path& out, const std::vector<std::string>& names) {
  std::vector<std::string> argv{
      "/bin/bash", CLEARCERT_SOURCE_DIR "/deploy/dds-security/make-pki.sh", out.string()};
  argv.insert(argv.end(), names.begin(), names.end());
  Process p(argv, out.string() + ".log");
  ASSERT_EQ(p.wait(), 0);
}

TEST(EvaluatorSecurity, OnlyAParticipantWithValidCredentialsIsServed) {
  TempDir dir;
  make_pki(dir.path / "fleet", {"evaluator", "planner"});
  make_pki(dir.path / "intruder", {"planner"});  // self-consistent, but another CA

  EvaluatorConfig config = testing::test_config(dir.path);
  config.dds.security = make_pki_identity(dir.path / "fleet", "evaluator");
  EvaluatorService service(config);

  DdsSettings plain = testing::test_dds_settings();
  DdsSettings intruder_settings = plain;
  intruder_settings.security = make_pki_identity(dir.path / "intruder", "planner");
  DdsSettings fleet_settings = plain;
  fleet_settings.security = make_pki_identity(dir.path / "fleet", "planner");

  Planner unauthenticated(plain, "no-credentials");
  Planner intruder(intruder_settings, "intruder");
  Planner planner(fleet_settings, "fleet-planner");
  ASSERT_TRUE(planner.wait_matched(std::chrono::seconds(30)));

  QueryData q = synthetic_query(31, {6, 21, 4, 16});
  q.statistic = "nominal";
  for (Planner* p : {&unauthenticated, &intruder, &planner}) p->publish(to_message(q));
  ASSERT_EQ(planner.certificates(1).size(), 1u);
  EXPECT_EQ(planner.certificates(1)[0].status(), v2::NO_CALIBRATION);

  // The others never match the evaluator, so nothing they send is read and nothing comes back.
  EXPECT_FALSE(unauthenticated.wait_matched(std::chrono::seconds(2)));
  EXPECT_FALSE(intruder.wait_matched(std::chrono::seconds(1)));
  EXPECT_EQ(unauthenticated.certificate_count(), 0u);
  EXPECT_EQ(intruder.certificate_count(), 0u);
  EXPECT_EQ(service.stats().queries, 1u);
}

}  // namespace
}  // namespace clearcert::evaluator
