#include "wire.hpp"

namespace clearcert::calibration::wire {

void to_proto(const ResidualRecord& in, v1::ResidualRecord* out) {
  out->set_fingerprint(in.fingerprint);
  out->set_statistic(in.statistic);
  out->set_vehicle(in.vehicle);
  out->set_session(in.session);
  out->set_window(in.window);
  out->set_plan_time_margin(in.plan_time_margin);
  out->set_realized_certified_margin(in.realized_certified_margin);
  out->set_realized_distance(in.realized_distance);
  out->set_plan_time(in.plan_time);
  out->set_site(in.site);
  out->set_city(in.city);
}

ResidualRecord from_proto(const v1::ResidualRecord& in) {
  return {in.fingerprint(),
          in.statistic(),
          in.vehicle(),
          in.session(),
          in.window(),
          in.plan_time_margin(),
          in.realized_certified_margin(),
          in.realized_distance(),
          in.plan_time(),
          in.site(),
          in.city()};
}

void swap_from_proto(v1::ResidualRecord& in, ResidualRecord& out) {
  out.fingerprint.swap(*in.mutable_fingerprint());
  out.statistic.swap(*in.mutable_statistic());
  out.vehicle.swap(*in.mutable_vehicle());
  out.session.swap(*in.mutable_session());
  out.window = in.window();
  out.plan_time_margin = in.plan_time_margin();
  out.realized_certified_margin = in.realized_certified_margin();
  out.realized_distance = in.realized_distance();
  out.plan_time = in.plan_time();
  out.site.swap(*in.mutable_site());
  out.city.swap(*in.mutable_city());
}

namespace {
struct SelectionToProto {
  v1::SessionSelection* out;
  void operator()(const AllSessions&) const { out->set_all(true); }
  void operator()(const SessionList& s) const {
    for (const std::string& id : s.sessions) out->mutable_sessions()->add_sessions(id);
    out->mutable_sessions();  // an empty list is still a list
  }
  void operator()(const TagSelection& t) const {
    out->mutable_tag()->set_key(t.key);
    out->mutable_tag()->set_value(t.value);
  }
  void operator()(const TimeRange& r) const {
    out->mutable_time_range()->set_start(r.start);
    out->mutable_time_range()->set_end(r.end);
  }
};
}  // namespace

void to_proto(const SessionSelection& in, v1::SessionSelection* out) {
  std::visit(SelectionToProto{out}, in);
}

std::optional<SessionSelection> from_proto(const v1::SessionSelection& in) {
  switch (in.selection_case()) {
    case v1::SessionSelection::kAll:
      return AllSessions{};
    case v1::SessionSelection::kSessions:
      return SessionList{{in.sessions().sessions().begin(), in.sessions().sessions().end()}};
    case v1::SessionSelection::kTag:
      return TagSelection{in.tag().key(), in.tag().value()};
    case v1::SessionSelection::kTimeRange:
      return TimeRange{in.time_range().start(), in.time_range().end()};
    case v1::SessionSelection::SELECTION_NOT_SET:
      break;
  }
  return std::nullopt;
}

void to_proto(const VersionInfo& in, v1::CalibrationVersion* out) {
  out->set_fingerprint(in.fingerprint);
  out->set_version(in.version);
  out->set_statistic(in.statistic);
  out->set_n(in.n);
  out->set_windows(in.windows);
  for (const Quantile& q : in.quantiles) {
    v1::Quantile* p = out->add_quantiles();
    p->set_eta(q.eta);
    p->set_k(q.k.value_or(0));
    p->set_q_hat(q.q_hat);
  }
  out->set_created_at_unix_ms(in.created_at_unix_ms);
  out->set_note(in.note);
  out->set_selection(in.selection);
  for (const std::string& s : in.sessions) out->add_sessions(s);
}

VersionInfo from_proto(const v1::CalibrationVersion& in) {
  VersionInfo v;
  v.fingerprint = in.fingerprint();
  v.version = in.version();
  v.statistic = in.statistic();
  v.n = in.n();
  v.windows = in.windows();
  for (const v1::Quantile& q : in.quantiles()) {
    v.quantiles.push_back(
        {q.eta(), q.k() == 0 ? std::nullopt : std::optional<std::uint64_t>(q.k()), q.q_hat()});
  }
  v.created_at_unix_ms = in.created_at_unix_ms();
  v.note = in.note();
  v.selection = in.selection();
  v.sessions.assign(in.sessions().begin(), in.sessions().end());
  return v;
}

namespace {

v1::IntervalKind to_proto(IntervalKind kind) {
  switch (kind) {
    case IntervalKind::kWilson:
      return v1::INTERVAL_WILSON;
    case IntervalKind::kSessionBootstrap:
      return v1::INTERVAL_SESSION_BOOTSTRAP;
    case IntervalKind::kWilsonOverSessions:
      return v1::INTERVAL_WILSON_OVER_SESSIONS;
    case IntervalKind::kSessionLinearized:
      return v1::INTERVAL_SESSION_LINEARIZED;
  }
  return v1::INTERVAL_WILSON;
}

// Unset (a server before the field) and values of a newer server: Wilson's over the trials,
// the only interval an older server gave.
IntervalKind from_proto(v1::IntervalKind kind) {
  switch (kind) {
    case v1::INTERVAL_SESSION_BOOTSTRAP:
      return IntervalKind::kSessionBootstrap;
    case v1::INTERVAL_WILSON_OVER_SESSIONS:
      return IntervalKind::kWilsonOverSessions;
    case v1::INTERVAL_SESSION_LINEARIZED:
      return IntervalKind::kSessionLinearized;
    default:
      return IntervalKind::kWilson;
  }
}

}  // namespace

void to_proto(const Proportion& in, v1::Proportion* out) {
  out->set_successes(in.successes);
  out->set_trials(in.trials);
  out->set_value(in.value);
  out->set_lower(in.lower);
  out->set_upper(in.upper);
  out->set_interval(to_proto(in.interval.kind));
  out->set_interval_sessions(in.interval.sessions);
  out->set_resamples(in.interval.resamples);
}

Proportion from_proto(const v1::Proportion& in) {
  return {in.successes(), in.trials(),
          in.value(),     in.lower(),
          in.upper(),     {from_proto(in.interval()), in.interval_sessions(), in.resamples()}};
}

void to_proto(const MonitorReport& in, v1::MonitorReport* out) {
  out->set_fingerprint(in.fingerprint);
  out->set_alias(in.alias);
  out->set_version(in.version);
  out->set_statistic(in.statistic);
  out->set_calibration_units(in.calibration_units);
  out->set_units(in.units);
  out->set_windows(in.windows);
  out->set_rho(in.rho);
  for (const MonitorEtaReport& e : in.etas) {
    v1::MonitorEta* m = out->add_etas();
    m->set_eta(e.eta);
    m->set_q_hat(e.q_hat);
    to_proto(e.coverage, m->mutable_coverage());
    to_proto(e.certificate_rate, m->mutable_certificate_rate());
    to_proto(e.false_certification, m->mutable_false_certification());
  }
  out->set_martingale(in.martingale);
  out->set_max_martingale(in.max_martingale);
  out->set_delta(in.delta);
  out->set_alarm(in.alarm);
  out->set_alarm_unit(in.alarm_unit);
  out->set_alarm_session(in.alarm_session);
  out->set_alarm_at_unix_ms(in.alarm_at_unix_ms);
  out->set_canary_version(in.canary_version);
  out->set_updated_at_unix_ms(in.updated_at_unix_ms);
  out->set_revision(in.revision);
}

MonitorReport from_proto(const v1::MonitorReport& in) {
  MonitorReport out;
  out.fingerprint = in.fingerprint();
  out.alias = in.alias();
  out.version = in.version();
  out.statistic = in.statistic();
  out.calibration_units = in.calibration_units();
  out.units = in.units();
  out.windows = in.windows();
  out.rho = in.rho();
  for (const v1::MonitorEta& m : in.etas()) {
    out.etas.push_back({m.eta(), m.q_hat(), from_proto(m.coverage()),
                        from_proto(m.certificate_rate()), from_proto(m.false_certification())});
  }
  out.martingale = in.martingale();
  out.max_martingale = in.max_martingale();
  out.delta = in.delta();
  out.alarm = in.alarm();
  out.alarm_unit = in.alarm_unit();
  out.alarm_session = in.alarm_session();
  out.alarm_at_unix_ms = in.alarm_at_unix_ms();
  out.canary_version = in.canary_version();
  out.updated_at_unix_ms = in.updated_at_unix_ms();
  out.revision = in.revision();
  return out;
}

}  // namespace clearcert::calibration::wire
