// DDS Security on (PKI-DH, Access-Permissions, AES-GCM-GMAC) with the material that
// deploy/dds-security/make-pki.sh makes: a planner with valid credentials is served; one
// without security, and one whose identity another CA signed, get nothing.
#include <grp.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "clearcert/evaluator/service.hpp"
#include "harness.hpp"
#include "synthetic_query.hpp"

namespace clearcert::evaluator {
namespace {

using testing::Planner;
using testing::Process;
using testing::TempDir;

void make_pki(const std::filesystem::path& out, const std::vector<std::string>& names,
              const std::vector<std::string>& options = {}) {
  std::vector<std::string> argv{"/bin/bash",
                                CLEARCERT_SOURCE_DIR "/deploy/dds-security/make-pki.sh"};
  argv.insert(argv.end(), options.begin(), options.end());
  argv.push_back(out.string());
  argv.insert(argv.end(), names.begin(), names.end());
  Process p(argv, out.string() + ".log");
  ASSERT_EQ(p.wait(), 0);
}

TEST(EvaluatorSecurity, OnlyAParticipantWithValidCredentialsIsServed) {
  TempDir dir;
  make_pki(dir.path / "fleet", {"evaluator", "planner"});
  make_pki(dir.path / "intruder", {"planner"});  // self-consistent, but another CA

  EvaluatorConfig config = testing::test_config(dir.path);
  config.dds.security = make_pki_identity(dir.path / "fleet/evaluator", "evaluator");
  EvaluatorService service(config);

  DdsSettings plain = testing::test_dds_settings();
  DdsSettings intruder_settings = plain;
  intruder_settings.security = make_pki_identity(dir.path / "intruder/planner", "planner");
  DdsSettings fleet_settings = plain;
  fleet_settings.security = make_pki_identity(dir.path / "fleet/planner", "planner");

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

std::string text_of(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Files in `dir`, by name (not recursive).
std::set<std::string> files_in(const std::filesystem::path& dir) {
  std::set<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    names.insert(e.path().filename().string());
  }
  return names;
}

// The CA keys and every participant's key lay in one directory, the one the evaluator's config
// pointed at: whoever read a vehicle's copy could mint identities for any topic. Now the CAs
// are in ca/ and each participant's bundle holds its own files and nothing else.
TEST(EvaluatorSecurity, MakePkiKeepsTheCaKeysOutOfEachParticipantsBundle) {
  TempDir dir;
  make_pki(dir.path / "fleet", {"evaluator", "planner"});
  const auto out = dir.path / "fleet";
  EXPECT_EQ(files_in(out), (std::set<std::string>{"ca", "evaluator", "planner"}));
  const auto ca = files_in(out / "ca");
  EXPECT_EQ(ca.count("identity_ca_key.pem"), 1u);
  EXPECT_EQ(ca.count("permissions_ca_key.pem"), 1u);
  for (const std::string name : {"evaluator", "planner"}) {
    const SecuritySettings s = make_pki_identity(out / name, name);
    std::set<std::string> expected;
    for (const auto& p : {s.identity_ca, s.identity_certificate, s.private_key, s.permissions_ca,
                          s.governance, s.permissions}) {
      EXPECT_EQ(p.parent_path(), out / name);
      expected.insert(p.filename().string());
    }
    EXPECT_EQ(files_in(out / name), expected) << name;  // one key: its own
  }
  // A second run adds a participant and keeps the CAs and the identities already issued.
  const std::string evaluator_cert = text_of(out / "evaluator/evaluator_cert.pem");
  make_pki(out, {"evaluator-2"});
  EXPECT_EQ(files_in(out), (std::set<std::string>{"ca", "evaluator", "evaluator-2", "planner"}));
  EXPECT_EQ(text_of(out / "evaluator/evaluator_cert.pem"), evaluator_cert);
  EXPECT_EQ(text_of(out / "evaluator-2/identity_ca.pem"), text_of(out / "ca/identity_ca.pem"));
}

// The grants were valid 2020–2035 whatever the identity: identities of 3650 days outlived their
// permissions by years, and after 2035 fresh permissions were expired when made. Now a grant
// ends when its identity certificate does.
TEST(EvaluatorSecurity, MakePkiGrantsExpireWithTheirIdentity) {
  TempDir dir;
  make_pki(dir.path / "fleet", {"evaluator", "planner"});
  for (const std::string name : {"evaluator", "planner"}) {
    const auto bundle = dir.path / "fleet" / name;
    const auto log = dir.path / (name + "-enddate.log");
    Process openssl(
        {"/usr/bin/env", "openssl", "x509", "-in", (bundle / (name + "_cert.pem")).string(),
         "-noout", "-enddate", "-dateopt", "iso_8601"},
        log);
    ASSERT_EQ(openssl.wait(), 0);
    std::string end = text_of(log);  // notAfter=2036-12-22 09:54:25Z
    ASSERT_EQ(end.rfind("notAfter=", 0), 0u) << end;
    end = end.substr(9, 19);
    end[10] = 'T';
    const std::string permissions = text_of(bundle / (name + "_permissions.p7s"));
    EXPECT_NE(permissions.find(std::string("<not_after>").append(end).append("</not_after>")),
              std::string::npos)
        << name << " ends " << end << ":\n"
        << permissions;
  }
}

// The evaluator unit runs as clearcert and the keys were root's alone (0600): the evaluator
// could not read its key. --key-group gives each participant's key to a group, 0640; the CA
// keys stay 0600; a second run without it makes the keys 0600 again.
TEST(EvaluatorSecurity, MakePkiKeyGroupLetsThatGroupReadTheParticipantsKeys) {
  TempDir dir;
  const group* own = getgrgid(getegid());
  ASSERT_NE(own, nullptr);
  const auto out = dir.path / "fleet";
  struct stat st {};
  const auto mode_of = [&](const std::filesystem::path& p) {
    EXPECT_EQ(stat(p.c_str(), &st), 0) << p;
    return st.st_mode & 07777;
  };
  make_pki(out, {"evaluator", "planner"}, {"--key-group", own->gr_name});
  for (const char* key : {"evaluator/evaluator_key.pem", "planner/planner_key.pem"}) {
    EXPECT_EQ(mode_of(out / key), 0640u) << key;
    EXPECT_EQ(st.st_gid, own->gr_gid) << key;
  }
  EXPECT_EQ(mode_of(out / "ca/identity_ca_key.pem"), 0600u);
  EXPECT_EQ(mode_of(out / "ca/permissions_ca_key.pem"), 0600u);
  EXPECT_EQ(mode_of(out / "ca"), 0700u);
  make_pki(out, {"evaluator"});
  EXPECT_EQ(mode_of(out / "evaluator/evaluator_key.pem"), 0600u);

  Process unknown({"/bin/bash", CLEARCERT_SOURCE_DIR "/deploy/dds-security/make-pki.sh",
                   "--key-group", "no-such-group-clearcert", (dir.path / "none").string()},
                  dir.path / "none.log");
  EXPECT_EQ(unknown.wait(), 2);
  EXPECT_FALSE(std::filesystem::exists(dir.path / "none"));
}

}  // namespace
}  // namespace clearcert::evaluator
