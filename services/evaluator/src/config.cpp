#include "clearcert/evaluator/config.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <initializer_list>
#include <map>
#include <set>

#include "clearcert/calibration/address_list.hpp"
#include "clearcert/config/yaml_section.hpp"
#include "clearcert/conformal.hpp"
#include "clearcert/error.hpp"
#include "clearcert/fingerprint.hpp"
#include "clearcert/risk.hpp"
#include "clearcert/selection.hpp"

namespace clearcert::evaluator {
namespace {

using config::present;
using Section = config::YamlSection;

void read_pipeline(Section s, PipelineSettings& out) {
  const YAML::Node statistics = s.lookup("statistics");
  if (present(statistics)) {
    require(statistics.IsSequence() && statistics.size() > 0, s.field("statistics"),
            "must be a non-empty list of statistic names");
    out.statistics.clear();
    for (std::size_t i = 0; i < statistics.size(); ++i) {
      try {
        out.statistics.push_back(parse_statistic(statistics[i].as<std::string>()));
      } catch (const InvalidArgument& e) {
        throw InvalidArgument(s.field("statistics") + "[" + std::to_string(i) + "]", e.reason());
      }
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
  if (!kind.empty()) out.selector.kind = parse_selector(kind);
  selector.read("gate", out.selector.gate);
  selector.read("progress_tolerance", out.selector.progress_tolerance);
  selector.finish();
  s.finish();
}

}  // namespace

EvaluatorConfig load_config(const std::filesystem::path& file) {
  const YAML::Node root = config::load_yaml_file(file);
  const std::filesystem::path base = file.parent_path();
  EvaluatorConfig c;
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

  validate(c);
  return c;
}

void validate(const EvaluatorConfig& c) {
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
  require(c.planners.size() <= c.limits.max_planners, "config.planners",
          "lists more planners than config.limits.max_planners");
  require(c.dds.domain_id >= 0 && c.dds.domain_id <= 232, "config.dds.domain_id",
          "must be in [0, 232]");
  const auto& s = c.dds.security;
  if (s.enabled) {
    for (const auto& [name, p] : {std::pair{"identity_ca", s.identity_ca},
                                  {"identity_certificate", s.identity_certificate},
                                  {"private_key", s.private_key},
                                  {"permissions_ca", s.permissions_ca},
                                  {"governance", s.governance},
                                  {"permissions", s.permissions}}) {
      require(!p.empty(), std::string("config.dds.security.") + name,
              "is required when security is enabled");
    }
  }
  require(c.limits.max_candidates > 0, "config.limits.max_candidates", "must be positive");
  require(c.limits.max_steps > 0, "config.limits.max_steps", "must be positive");
  validate_eta(c.calibration.eta);
  require(std::isfinite(c.calibration.rho) && c.calibration.rho >= 0, "config.calibration.rho",
          "must be finite and non-negative");
  require(c.calibration.stale_after_seconds > 0, "config.calibration.stale_after_seconds",
          "must be positive");
  require(c.calibration.reconnect_seconds > 0, "config.calibration.reconnect_seconds",
          "must be positive");
  require(!c.calibration.alias.empty(), "config.calibration.alias", "must not be empty");
  if (c.calibration.enabled) {
    calibration::grpc_target(c.calibration.address, "config.calibration.address");
  }
  require(!c.spool.path.empty(), "config.spool.path", "must not be empty");
  require(c.spool.batch_size > 0, "config.spool.batch_size", "must be positive");
  require(std::isfinite(c.spool.linger_seconds) && c.spool.linger_seconds >= 0 &&
              c.spool.linger_seconds <= 3600,
          "config.spool.linger_seconds", "must be in [0, 3600]");
  require(c.spool.retry_seconds > 0, "config.spool.retry_seconds", "must be positive");
  require(c.pending.capacity > 0, "config.pending.capacity", "must be positive");
  require(c.pending.ttl_seconds > 0, "config.pending.ttl_seconds", "must be positive");
  if (!c.metrics_listen.empty()) {
    calibration::check_listen_address(c.metrics_listen, "config.metrics_listen",
                                      /*allow_unix=*/false);
  }
}

}  // namespace clearcert::evaluator
