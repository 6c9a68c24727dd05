// YamlSection: every key of a configuration is read or named as an error.
#include "clearcert/config/yaml_section.hpp"

#include <gtest/gtest.h>

#include <functional>

namespace clearcert::config {
namespace {

// "field: reason" of what `f` throws, "" if it does not.
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "";
}

TEST(YamlSection, ReadsKnownKeysAndLeavesAbsentOnesAtTheirDefault) {
  YamlSection top(YAML::Load("port: 5\nname: ~\nlimits: {rows: 7}\n"), "");
  int port = 0, rows = 0, missing = 3;
  std::string name = "default";
  top.read("port", port);
  top.read("name", name);
  top.read("missing", missing);
  YamlSection limits = top.section("limits");
  limits.read("rows", rows);
  limits.finish();
  top.finish();
  EXPECT_EQ(port, 5);
  EXPECT_EQ(name, "default");  // `name: ~` counts as absent
  EXPECT_EQ(missing, 3);
  EXPECT_EQ(rows, 7);
}

TEST(YamlSection, AKeyNothingReadIsAnErrorNamingItsPath) {
  const YAML::Node root = YAML::Load("port: 5\nlimits: {rows: 7, rowz: 8}\nlisten: x\n");
  EXPECT_EQ(error_of([&] {
              YamlSection top(root, "");
              int port = 0, rows = 0;
              top.read("port", port);
              YamlSection limits = top.section("limits");
              limits.read("rows", rows);
              limits.finish();
            }),
            "limits.rowz: is not a known setting");
  EXPECT_EQ(error_of([&] {
              YamlSection top(root, "config");
              top.section("limits");
              int port = 0;
              top.read("port", port);
              top.finish();
            }),
            "config.listen: is not a known setting");
}

TEST(YamlSection, ASectionThatIsNotAMappingOrSetsAKeyTwiceIsAnError) {
  const YAML::Node root = YAML::Load("limits: 5\ntls: [a, b]\nlog: {level: info, level: warn}\n");
  YamlSection top(root, "");
  EXPECT_EQ(error_of([&] { top.section("limits"); }),
            "limits: must be a mapping of settings (key: value)");
  EXPECT_EQ(error_of([&] { top.section("tls"); }),
            "tls: must be a mapping of settings (key: value)");
  // yaml-cpp keeps both copies and a lookup finds the first: an override would be ignored.
  EXPECT_EQ(error_of([&] { top.section("log"); }), "log.level: is set twice");
  EXPECT_EQ(error_of([] { YamlSection(YAML::Load("a: 1\na: 2\n"), "config"); }),
            "config.a: is set twice");
  EXPECT_EQ(error_of([] { YamlSection(YAML::Load("[1, 2]"), ""); }),
            "config: must be a mapping of settings (key: value)");
}

TEST(YamlSection, AValueOfTheWrongShapeOrTypeNamesTheKey) {
  YamlSection top(YAML::Load("port: many\nname: [a, b]\nratio: 0.5\n"), "x");
  int port = 0, ratio = 0;
  std::string name;
  EXPECT_EQ(error_of([&] { top.read("port", port); }), "x.port: has the wrong type (many)");
  EXPECT_EQ(error_of([&] { top.read("name", name); }), "x.name: must be a single value");
  EXPECT_EQ(error_of([&] { top.read("ratio", ratio); }), "x.ratio: has the wrong type (0.5)");
  EXPECT_EQ(port, 0);  // untouched by a failed read
}

TEST(YamlSection, PathsAreRelativeToTheGivenBase) {
  YamlSection top(YAML::Load("a: rel/file.pem\nb: /abs/file.pem\n"), "");
  std::filesystem::path a, b, c = "kept";
  top.read_path("a", a, "/etc/clearcert");
  top.read_path("b", b, "/etc/clearcert");
  top.read_path("c", c, "/etc/clearcert");
  EXPECT_EQ(a, "/etc/clearcert/rel/file.pem");
  EXPECT_EQ(b, "/abs/file.pem");
  EXPECT_EQ(c, "kept");
}

TEST(LogLevel, OnlySpdlogsNamesAreAccepted) {
  // spdlog turns any other name into "off", which silenced even the error stopping a service.
  for (const char* good :
       {"trace", "debug", "info", "warn", "warning", "error", "err", "critical", "off"})
    EXPECT_EQ(error_of([&] { validate_log_level(good, "log.level"); }), "") << good;
  EXPECT_EQ(error_of([] { validate_log_level("verbose", "log.level"); }),
            "log.level: must be one of trace, debug, info, warn, error, critical, off (not "
            "\"verbose\")");
  EXPECT_NE(error_of([] { validate_log_level("WARN", "log_level"); }), "");
  EXPECT_NE(error_of([] { validate_log_level("", "log_level"); }), "");
}

}  // namespace
}  // namespace clearcert::config
