#include "clearcert/evaluator/certifier.hpp"

#include <limits>

#include "clearcert/conformal.hpp"
#include "clearcert/error.hpp"

namespace clearcert::evaluator {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

v2::CertificateStatus wire_status(CalibrationStatus s) {
  switch (s) {
    case CalibrationStatus::kOk:
      return v2::OK;
    case CalibrationStatus::kStale:
      return v2::STALE_CALIBRATION;
    case CalibrationStatus::kNoCalibration:
      break;
  }
  return v2::NO_CALIBRATION;
}

}  // namespace

std::vector<std::size_t> requested_pipelines(const std::string& statistic,
                                             std::span<const Pipeline> pipelines) {
  std::vector<std::size_t> out;
  if (statistic.empty()) {
    for (std::size_t i = 0; i < pipelines.size(); ++i) out.push_back(i);
    return out;
  }
  std::string name;
  try {
    name = statistic_name(parse_statistic(statistic));
  } catch (const InvalidArgument& e) {
    // The core names its own struct's field (statistic.beta); the planner sent a string.
    throw InvalidArgument("statistic", "'" + statistic + "' is not a statistic: " +
                                           (e.field() == "statistic.beta" ? "its β " : "") +
                                           e.reason());
  }
  for (std::size_t i = 0; i < pipelines.size(); ++i) {
    if (pipelines[i].statistic_name == name) out.push_back(i);
  }
  require(!out.empty(), "statistic", "'" + statistic + "' is not a pipeline this evaluator runs");
  return out;
}

CertifiedQuery certify_query(const QueryView& query, std::span<const Pipeline> pipelines,
                             const CalibrationState& calibration,
                             const CalibrationSettings& settings, Clock::time_point now) {
  const std::vector<std::size_t> wanted = requested_pipelines(query.statistic, pipelines);
  // CVaR is a statistic of the sampled futures: a query without any cannot have it. Said here,
  // naming the message's field, before the core would name its own (predicted.futures).
  for (std::size_t index : wanted) {
    if (pipelines[index].statistic.kind == StatisticKind::kCvar && query.futures < 2) {
      throw InvalidArgument("sample_count", "is 0, but " + pipelines[index].statistic_name +
                                                " needs at least one sampled future");
    }
  }
  const PlanningProblem problem = query.problem();
  // Every pipeline of one evaluator shares α and μ, so one kernel call serves all of them. Its
  // first pass is the poses' validation; a bad pose is named as the message's field.
  CandidateMargins margins;
  try {
    margins = candidate_margins(problem, pipelines[wanted[0]].settings.margin);
  } catch (const InvalidArgument&) {
    if (auto named = invalid_pose_error(query)) throw *named;
    throw;
  }

  CertifiedQuery out;
  for (std::size_t index : wanted) {
    const Pipeline& p = pipelines[index];
    const QueryEvaluation e = select_from_margins(problem, margins, p.settings);
    const std::size_t selected = e.selection.index;
    const double m_hat = e.plan_time_margins[selected];
    const CalibrationView view = calibration.view(p.fingerprint, now);

    v2::Certificate c;
    c.vehicle_id(query.vehicle);
    c.planner_fingerprint(query.planner);
    c.session_id(query.session);
    c.window_id(query.window);
    c.plan_time(query.plan_time);
    c.statistic(p.statistic_name);
    c.fingerprint(p.fingerprint);
    c.selected_index(static_cast<std::uint32_t>(selected));
    c.fallback(e.selection.fallback);
    c.plan_time_margins(e.plan_time_margins);
    c.plan_time_margin(m_hat);
    c.eta(settings.eta);
    c.rho(settings.rho);
    c.calibration_alias(settings.alias);
    c.calibration_version(view.version == 0 ? -1 : static_cast<std::int64_t>(view.version));
    c.q_hat(view.q_hat);
    c.status(wire_status(view.status));
    c.reason(view.reason);
    // Without an OK calibration the bound is for information only, and nothing is certified.
    const Certificate cert = certify(m_hat, view.q_hat, settings.rho);
    c.lower_bound(cert.lower_bound);
    c.certified(view.status == CalibrationStatus::kOk && cert.certified);
    if (view.status == CalibrationStatus::kOk && m_hat == kInf) {
      c.reason(
          "plan_time_margin: is +inf: no predicted agent, and no calibration covers that window");
    }
    out.certificates.push_back(std::move(c));
    out.selections.push_back({index, selected, m_hat});
  }
  return out;
}

std::vector<v2::Certificate> rejected_query_certificates(const v2::PlanningQuery& message,
                                                         std::span<const Pipeline> pipelines,
                                                         const CalibrationSettings& settings,
                                                         v2::CertificateStatus status,
                                                         const std::string& reason) {
  v2::Certificate c;
  c.vehicle_id(message.vehicle_id());
  c.planner_fingerprint(message.planner_fingerprint());
  c.session_id(message.session_id());
  c.window_id(message.window_id());
  c.plan_time(message.plan_time());
  c.status(status);
  c.reason(reason);
  c.plan_time_margin(std::numeric_limits<double>::quiet_NaN());
  c.q_hat(kInf);
  c.eta(settings.eta);
  c.rho(settings.rho);
  c.calibration_alias(settings.alias);
  c.calibration_version(-1);
  c.lower_bound(-kInf);
  c.certified(false);

  std::vector<std::size_t> wanted;
  try {
    wanted = requested_pipelines(message.statistic(), pipelines);
  } catch (const InvalidArgument&) {
    c.statistic(message.statistic());  // the bad field itself, as sent
    return {c};
  }
  std::vector<v2::Certificate> out;
  for (std::size_t index : wanted) {
    c.statistic(pipelines[index].statistic_name);
    c.fingerprint(pipelines[index].fingerprint);
    out.push_back(c);
  }
  return out;
}

}  // namespace clearcert::evaluator
