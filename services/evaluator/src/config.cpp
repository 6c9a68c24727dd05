#include "clearcert/evaluator/config.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <map>
#include <set>
#include <sstream>

#include "clearcert/calibration/address_list.hpp"
#include "clearcert/config/yaml_section.hpp"
#include "clearcert/conformal.hpp"
#include "clearcert/error.hpp"
#include "clearcert/evaluator/dds.hpp"
#include "clearcert/fingerprint.hpp"
#include "clearcert/risk.hpp"
#include "clearcert/selection.hpp"

namespace clearcert::evaluator {
namespace {

using config::present;
using Section = config::YamlSection;

std::string seconds_text(double seconds) {
  std::ostringstream s;
  s << seconds;
  return s.str();
}

// The service converts these to std::chrono durations: a bound keeps the conversion defined
// (1e12 s overflowed into a negative time) and a floor keeps a positive value from becoming 0.
void require_seconds(double value, double min, double max, const std::string& field) {
  require(std::isfinite(value) && value >= min && value <= max, field,
          "must be in [" + seconds_text(min) + ", " + seconds_text(max) + "] (seconds)");
}

// Runs `check`, naming what it throws `field`: the core names its own parameters (`eta`,
// `selector`), and yaml-cpp none at all.
template <typename Check>
void as_field(const std::string& field, Check check) {
  try {
    check();
  } catch (const InvalidArgument& e) {
    throw InvalidArgument(field, e.reason());
  } catch (const YAML::Exception&) {
    throw InvalidArgument(field, "must be a single value");
  }
}

void read_pipeline(Section s, PipelineSettings& out) {
  const YAML::Node statistics = s.lookup("statistics");
  if (present(statistics)) {
    require(statistics.IsSequence() && statistics.size() > 0, s.field("statistics"),
            "must be a non-empty list of statistic names");
    out.statistics.clear();
    for (std::size_t i = 0; i < statistics.size(); ++i) {
      as_field(s.field("statistics") + "[" + std::to_string(i) + "]",
               [&] { out.statistics.push_back(parse_statistic(statistics[i].as<std::string>())); });
    }
  }
  s.read("alpha", out.margin.alpha);
  Section padding = s.section("padding");
  padding.read("longitudinal", out.margin.padding.longitudinal);
  padding.read("lateral", out.margin.padding.lateral);
  padding.finish();
  Section selector = s.section("selector");
  std::string kind;
  selector.read("kind", kind);
  if (!kind.empty()) {
    as_field(selector.field("kind"), [&] { out.selector.kind = parse_selector(kind); });
  }
  selector.read("gate", out.selector.gate);
  selector.read("progress_tolerance", out.selector.progress_tolerance);
  selector.finish();
  s.finish();
}

}  // namespace

EvaluatorConfig load_config(const std::filesystem::path& file, Files files) {
  const YAML::Node root = config::load_yaml_file(file);
  const std::filesystem::path base = file.parent_path();
  EvaluatorConfig c;
  // The default files live beside the configuration, like the relative paths it names.
  c.dds.qos_file = base / "qos/clearcert.xml";
  c.spool.path = base / c.spool.path;
  Section top(root, "config");
  top.read("log_level", c.log_level);
  top.read("metrics_listen", c.metrics_listen);
  read_pipeline(top.section("pipeline"), c.pipeline);
  const YAML::Node planners = top.lookup("planners");
  if (present(planners)) {
    require(planners.IsSequence(), "config.planners", "must be a list of planner fingerprints");
    for (std::size_t i = 0; i < planners.size(); ++i) {
      try {
        c.planners.push_back(planners[i].as<std::string>());
      } catch (const YAML::Exception&) {
        throw InvalidArgument("config.planners[" + std::to_string(i) + "]", "has the wrong type");
      }
    }
  }

  Section dds = top.section("dds");
  dds.read("domain_id", c.dds.domain_id);
  dds.read_path("qos_file", c.dds.qos_file, base);
  dds.read("participant_profile", c.dds.participant_profile);
  Section sec = dds.section("security");
  sec.read("enabled", c.dds.security.enabled);
  sec.read_path("identity_ca", c.dds.security.identity_ca, base);
  sec.read_path("identity_certificate", c.dds.security.identity_certificate, base);
  sec.read_path("private_key", c.dds.security.private_key, base);
  sec.read_path("permissions_ca", c.dds.security.permissions_ca, base);
  sec.read_path("governance", c.dds.security.governance, base);
  sec.read_path("permissions", c.dds.security.permissions, base);
  sec.finish();
  dds.finish();

  Section limits = top.section("limits");
  limits.read("max_candidates", c.limits.max_candidates);
  limits.read("max_steps", c.limits.max_steps);
  limits.read("max_agents", c.limits.max_agents);
  limits.read("max_samples", c.limits.max_samples);
  limits.read("max_planners", c.limits.max_planners);
  limits.read("planner_idle_seconds", c.limits.planner_idle_seconds);
  limits.finish();

  Section cal = top.section("calibration");
  cal.read("enabled", c.calibration.enabled);
  cal.read("address", c.calibration.address);
  cal.read("insecure", c.calibration.insecure);
  cal.read_path("root_certificate", c.calibration.root_certificate, base);
  cal.read("token", c.calibration.token);
  cal.read("alias", c.calibration.alias);
  cal.read("eta", c.calibration.eta);
  cal.read("rho", c.calibration.rho);
  cal.read("stale_after_seconds", c.calibration.stale_after_seconds);
  cal.read("reconnect_seconds", c.calibration.reconnect_seconds);
  cal.finish();

  Section spool = top.section("spool");
  spool.read_path("path", c.spool.path, base);
  spool.read("batch_size", c.spool.batch_size);
  spool.read("linger_seconds", c.spool.linger_seconds);
  spool.read("retry_seconds", c.spool.retry_seconds);
  spool.read("keep_shipped", c.spool.keep_shipped);
  spool.finish();

  Section pending = top.section("pending");
  pending.read("capacity", c.pending.capacity);
  pending.read("ttl_seconds", c.pending.ttl_seconds);
  pending.finish();
  top.finish();

  validate(c, files);
  return c;
}

void validate(const EvaluatorConfig& c, Files files) {
  config::validate_log_level(c.log_level, "config.log_level");
  require(!c.pipeline.statistics.empty(), "config.pipeline.statistics", "must not be empty");
  std::set<std::string> names;
  for (const auto& s : c.pipeline.statistics) {
    validate(s);
    require(names.insert(statistic_name(s)).second, "config.pipeline.statistics",
            "lists " + statistic_name(s) + " twice");
  }
  try {
    validate(c.pipeline.margin);
  } catch (const InvalidArgument& e) {
    throw InvalidArgument("config.pipeline." + e.field(), e.reason());
  }
  try {
    validate(c.pipeline.selector);
  } catch (const InvalidArgument& e) {
    throw InvalidArgument("config.pipeline." + e.field(), e.reason());
  }
  std::set<std::string> planners;
  for (std::size_t i = 0; i < c.planners.size(); ++i) {
    const std::string field = "config.planners[" + std::to_string(i) + "]";
    validate_fingerprint(c.planners[i], field);
    require(planners.insert(c.planners[i]).second, field, "lists " + c.planners[i] + " twice");
  }
  require(c.limits.max_planners > 0, "config.limits.max_planners", "must be positive");
  require_seconds(c.limits.planner_idle_seconds, 0.001, 86400,
                  "config.limits.planner_idle_seconds");
  require(c.planners.size() <= c.limits.max_planners, "config.planners",
          "lists more planners than config.limits.max_planners");
  validate_domain_id(c.dds.domain_id, "config.dds.domain_id");
  // Every endpoint takes its QoS from the profiles; without them none can be made.
  require(!c.dds.qos_file.empty(), "config.dds.qos_file",
          "must name the Fast DDS XML profiles (deploy/qos/clearcert.xml)");
  require(files == Files::kUnchecked || std::filesystem::exists(c.dds.qos_file),
          "config.dds.qos_file", c.dds.qos_file.string() + " does not exist");
  // A profile the file does not hold stopped the participant later, exit 1 naming no key.
  if (files == Files::kChecked) {
    check_participant_profile(c.dds.qos_file, c.dds.participant_profile, "config.dds.qos_file",
                              "config.dds.participant_profile");
  }
  const auto& s = c.dds.security;
  if (s.enabled) {
    for (const auto& [name, p] : {std::pair{"identity_ca", s.identity_ca},
                                  {"identity_certificate", s.identity_certificate},
                                  {"private_key", s.private_key},
                                  {"permissions_ca", s.permissions_ca},
                                  {"governance", s.governance},
                                  {"permissions", s.permissions}}) {
      const std::string field = std::string("config.dds.security.") + name;
      require(!p.empty(), field, "is required when security is enabled");
      require(files == Files::kUnchecked || std::filesystem::exists(p), field,
              p.string() + " does not exist");
    }
  }
  require(c.limits.max_candidates > 0, "config.limits.max_candidates", "must be positive");
  require(c.limits.max_steps > 0, "config.limits.max_steps", "must be positive");
  require(c.limits.max_agents > 0, "config.limits.max_agents", "must be positive");
  require(c.limits.max_samples > 0, "config.limits.max_samples", "must be positive");
  as_field("config.calibration.eta", [&] { validate_eta(c.calibration.eta); });
  require(std::isfinite(c.calibration.rho) && c.calibration.rho >= 0, "config.calibration.rho",
          "must be finite and non-negative");
  require_seconds(c.calibration.stale_after_seconds, 0.001, 86400,
                  "config.calibration.stale_after_seconds");
  require_seconds(c.calibration.reconnect_seconds, 0.001, 3600,
                  "config.calibration.reconnect_seconds");
  require(!c.calibration.alias.empty(), "config.calibration.alias", "must not be empty");
  if (c.calibration.enabled) {
    calibration::grpc_target(c.calibration.address, "config.calibration.address");
    // The service reads it before it connects: a missing or unreadable file stopped it with
    // "cannot read …", exit 1, naming no key.
    const auto& root = c.calibration.root_certificate;
    if (files == Files::kChecked && !root.empty()) {
      require(std::filesystem::exists(root), "config.calibration.root_certificate",
              root.string() + " does not exist");
      require(std::ifstream(root).good(), "config.calibration.root_certificate",
              std::string("cannot read ").append(root.string()));
    }
  }
  require(!c.spool.path.empty(), "config.spool.path", "must not be empty");
  require(c.spool.batch_size > 0, "config.spool.batch_size", "must be positive");
  require_seconds(c.spool.linger_seconds, 0, 3600, "config.spool.linger_seconds");
  require_seconds(c.spool.retry_seconds, 0.001, 3600, "config.spool.retry_seconds");
  require(c.pending.capacity > 0, "config.pending.capacity", "must be positive");
  require_seconds(c.pending.ttl_seconds, 0.001, 86400, "config.pending.ttl_seconds");
  if (!c.metrics_listen.empty()) {
    calibration::check_listen_address(c.metrics_listen, "config.metrics_listen",
                                      /*allow_unix=*/false);
  }
}

}  // namespace clearcert::evaluator
