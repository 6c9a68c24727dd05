// clearcert-calibration's configuration: a setting that is misspelled, misplaced or set twice
// is an error naming it, never a silent default.
#include "clearcert/calibration/config.hpp"

#include <gtest/gtest.h>

#include <string>
#include <utility>

#include "clearcert/error.hpp"
#include "support.hpp"

namespace clearcert::calibration::testing {
namespace {

// "field: reason" of loading `extra` after a minimal config, "" if it loads.
std::string config_error(const std::string& extra) {
  TempDir dir;
  try {
    load_config_text(dir, "c.db", extra);
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "";
}

const std::string kHash(64, 'a');

TEST(CalibrationConfig, AMisspelledSettingIsAnErrorNamingIt) {
  // Each started with a default before: port 50051, windows kept for ever, no monitor.
  const std::pair<std::string, std::string> cases[] = {
      {"lsiten: \"127.0.0.1:0\"\n", "lsiten: is not a known setting"},
      {"retention_day: 30\n", "retention_day: is not a known setting"},
      {"monitor: {aliase: [production]}\n", "monitor.aliase: is not a known setting"},
      {"limits: {max_batch_record: 10}\n", "limits.max_batch_record: is not a known setting"},
      {"tls: {certificate: a.pem, key: a.key, ca: b.pem}\n", "tls.ca: is not a known setting"},
      {"tokens:\n  - {name: a, role: vehicle, sha256: " + kHash + ", expires: 2027}\n",
       "tokens[0].expires: is not a known setting"},
      // The evaluator's spelling, which the demo's calibration config used unnoticed.
      {"log_level: warn\n", "log_level: is not a known setting"},
  };
  for (const auto& [yaml, error] : cases) EXPECT_EQ(config_error(yaml), error) << yaml;
}

TEST(CalibrationConfig, ASectionWrittenAsAValueOrASettingGivenTwiceIsAnError) {
  // These were yaml-cpp's "operator[] call on a scalar", or the first copy won.
  EXPECT_EQ(config_error("limits: 5\n"), "limits: must be a mapping of settings (key: value)");
  EXPECT_EQ(config_error("tokens: [abc]\n"),
            "tokens[0]: must be a mapping of settings (key: value)");
  EXPECT_EQ(config_error("retention_days: 7\nretention_days: 30\n"),
            "retention_days: is set twice");
}

TEST(CalibrationConfig, AnUnknownLogLevelIsAnError) {
  // spdlog reads an unknown name as "off": the service ran with no log at all.
  EXPECT_EQ(config_error("log: {level: verbose}\n"),
            "log.level: must be one of trace, debug, info, warn, error, critical, off (not "
            "\"verbose\")");
  EXPECT_NE(config_error("log: {level: WARN}\n"), "");
  TempDir dir;
  EXPECT_EQ(load_config_text(dir, "c.db", "log: {level: warn}\n").log_level, "warn");
}

TEST(CalibrationConfig, OneTokenHasOneEntry) {
  const std::string a = "  - {name: a, role: vehicle, sha256: " + kHash + "}\n";
  // The first entry won unseen: an operator listed after a vehicle with the same hash was denied.
  EXPECT_EQ(
      config_error("tokens:\n" + a + "  - {name: b, role: operator, sha256: " + kHash + "}\n"),
      "tokens[1].sha256: is also tokens[0]'s");
  EXPECT_EQ(config_error("tokens:\n" + a +
                         "  - {name: a, role: operator, sha256: " + std::string(64, 'b') + "}\n"),
            "tokens[1].name: \"a\" is also tokens[0]'s: the logs name a caller by it");
  TempDir dir;
  const ServerConfig c = load_config_text(
      dir, "c.db",
      "tokens:\n" + a + "  - {name: b, role: operator, sha256: " + std::string(64, 'b') + "}\n");
  ASSERT_EQ(c.tokens.size(), 2u);
  EXPECT_EQ(c.tokens[1].role, Role::kOperator);
}

TEST(CalibrationConfig, ADatabaseInADirectoryThatDoesNotExistIsNamed) {
  TempDir dir;
  ServerConfig c = test_config(dir.path());
  c.database = dir.path() / "var/lib/clearcert/calibration.db";
  // SQLite said only "unable to open database file".
  try {
    CalibrationServer server(c);
    ADD_FAILURE() << "started";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(e.field(), "database");
    EXPECT_EQ(e.reason(), "the directory " + (dir.path() / "var/lib/clearcert").string() + " of " +
                              c.database.string() + " does not exist");
  }
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "var"));
}

}  // namespace
}  // namespace clearcert::calibration::testing
