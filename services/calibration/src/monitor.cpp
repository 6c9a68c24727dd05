#include "monitor.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

#include "calibration.hpp"
#include "freeze.hpp"

namespace clearcert::calibration {
namespace {

std::int64_t system_unix_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// How long a session may stay invisible after a session with a larger id became visible:
// the longest an ingest transaction takes to commit, with room to spare (store.hpp,
// list_session_summaries_by_id). A pass re-reads the sessions with ids above what it had read
// this long ago; a session that commits later than this is never monitored.
constexpr std::int64_t kLateCommitMarginMs = 60'000;

bool contains(const std::vector<std::string>& sorted, const std::string& s) {
  return std::binary_search(sorted.begin(), sorted.end(), s);
}

std::string source_of(const std::string& fingerprint, const std::string& alias,
                      std::uint64_t version) {
  return "monitor of " + fingerprint + " alias " + alias + " version " + std::to_string(version);
}

// A new record's state: the version's quantiles and the configured test, nothing taken yet.
MonitorState start_state(const VersionInfo& v, std::size_t calibration_units,
                         const MonitorConfig& config) {
  MonitorState s;
  s.statistic = v.statistic;
  s.frozen_at_unix_ms = v.created_at_unix_ms;
  s.calibration_units = calibration_units;
  s.delta = config.delta;
  s.jump_rate = config.jump_rate;
  s.rho = config.rho;
  for (const Quantile& q : v.quantiles) s.etas.push_back({q.eta, q.q_hat, 0, {}, 0});
  s.capital.shares.fill(1.0 / static_cast<double>(s.capital.shares.size()));
  return s;
}

}  // namespace

std::optional<MonitorView> read_monitor(ResidualStore& store, const std::string& fingerprint,
                                        const std::string& alias) {
  const std::optional<std::uint64_t> version = store.get_alias(fingerprint, alias);
  if (!version) return std::nullopt;
  const std::optional<MonitorRecord> r =
      store.load_monitor(fingerprint, alias, *version, /*with_units=*/false);
  if (!r) return std::nullopt;
  return MonitorView{*version, r->revision, r->updated_at_unix_ms,
                     decode_monitor_state(r->state, source_of(fingerprint, alias, *version))};
}

MonitorReport report_of(const std::string& fingerprint, const std::string& alias,
                        const MonitorView& view) {
  const MonitorState& s = view.state;
  MonitorReport r;
  r.fingerprint = fingerprint;
  r.alias = alias;
  r.version = view.version;
  r.statistic = s.statistic;
  r.calibration_units = s.calibration_units;
  r.units = s.units;
  r.windows = s.windows;
  r.rho = s.rho;
  for (const MonitorEtaCounts& e : s.etas) {
    // The sessions' sums give the rate over windows its session-aware interval; a state kept
    // before them has only the counts, and Wilson's interval over the windows.
    const Proportion certified = s.session_sums
                                     ? window_proportion(linearized_window_rate(e.certified))
                                     : wilson_proportion(e.certified.successes, s.windows);
    r.etas.push_back({e.eta, e.q_hat, wilson_proportion(e.covered_units, s.units), certified,
                      wilson_proportion(e.falsely_certified_units, s.units)});
  }
  r.martingale = std::exp(s.capital.log_value);
  r.max_martingale = std::exp(s.max_log_value);
  r.delta = s.delta;
  r.alarm = s.alarm;
  r.alarm_unit = s.alarm_unit;
  r.alarm_session = s.alarm_session;
  r.alarm_at_unix_ms = s.alarm_at_unix_ms;
  r.canary_version = s.canary_version;
  r.updated_at_unix_ms = view.updated_at_unix_ms;
  r.revision = view.revision;
  return r;
}

double tie_breaker(const std::string& fingerprint, const std::string& alias, std::uint64_t version,
                   const std::string& session) {
  // FNV-1a over the unit's identity, then SplitMix64's finalizer to spread it.
  std::uint64_t h = 0xcbf29ce484222325ull;
  auto mix = [&](std::string_view bytes) {
    for (const unsigned char c : bytes) h = (h ^ c) * 0x100000001b3ull;
    h = (h ^ 0xff) * 0x100000001b3ull;  // a separator no UTF-8 text contains
  };
  mix(fingerprint);
  mix(alias);
  mix(std::to_string(version));
  mix(session);
  h ^= h >> 30;
  h *= 0xbf58476d1ce4e5b9ull;
  h ^= h >> 27;
  h *= 0x94d049bb133111ebull;
  h ^= h >> 31;
  // 53 bits, offset by half a step: strictly inside (0, 1).
  return (static_cast<double>(h >> 11) + 0.5) * 0x1p-53;
}

CoverageMonitor::CoverageMonitor(ResidualStore& store, MonitorConfig config, Clock clock,
                                 OnUpdate on_update, OnCanary on_canary)
    : store_(store),
      config_(std::move(config)),
      clock_(clock ? std::move(clock) : system_unix_ms),
      on_update_(std::move(on_update)),
      on_canary_(std::move(on_canary)) {}

std::size_t CoverageMonitor::run_pass() {
  std::size_t taken = 0;
  sessions_read_ = 0;
  for (const std::string& alias : config_.aliases) {
    for (const auto& [fingerprint, version] : store_.alias_targets(alias)) {
      taken += follow(fingerprint, alias, version);
      const Follower& f = followers_[{fingerprint, alias}];
      if (on_update_ && f.martingale) {
        on_update_(fingerprint, alias,
                   MonitorView{f.version, f.record.revision, f.record.updated_at_unix_ms, f.state});
      }
    }
  }
  return taken;
}

std::size_t CoverageMonitor::sessions_held() const {
  std::size_t held = 0;
  for (const auto& [key, f] : followers_) held += f.taken_before_load.size() + f.taken_ids.size();
  return held;
}

bool CoverageMonitor::load(Follower& f, const std::string& fingerprint, const std::string& alias,
                           std::uint64_t version) {
  f = Follower{};
  f.version = version;
  const std::optional<VersionInfo> v = store_.get_version(fingerprint, version);
  if (!v) return false;
  f.calibration_sessions = store_.version_sessions(fingerprint, version);
  std::sort(f.calibration_sessions.begin(), f.calibration_sessions.end());
  const std::string source = source_of(fingerprint, alias, version);
  std::optional<MonitorRecord> record = store_.load_monitor(fingerprint, alias, version, true);
  if (!record) {
    // The calibration scores as the version's sessions score now; kept in the record, so a
    // window that arrives later for one of them does not change the test's reference.
    const SessionSummaries calibration = store_.list_session_summaries(
        fingerprint, v->statistic, SessionList{f.calibration_sessions});
    std::vector<double> scores;
    scores.reserve(calibration.summaries.size());
    for (const SessionSummary& s : calibration.summaries) scores.push_back(s.unit_score);
    MonitorRecord fresh;
    fresh.fingerprint = fingerprint;
    fresh.alias = alias;
    fresh.version = version;
    fresh.calibration = encode_scores(scores);
    fresh.state = encode_monitor_state(start_state(*v, scores.size(), config_));
    store_.save_monitor(fresh, {});  // false: another replica started it first; read theirs
    record = store_.load_monitor(fingerprint, alias, version, true);
    if (!record) return false;
    spdlog::info(
        "coverage monitor: following fingerprint {} alias {} version {} ({} "
        "calibration units)",
        fingerprint, alias, version, scores.size());
  }
  f.state = decode_monitor_state(record->state, source);
  f.martingale.emplace(decode_scores(record->calibration, source), f.state.jump_rate);
  std::vector<double> added;
  added.reserve(record->units.size());
  for (const MonitorUnit& u : record->units) {
    added.push_back(u.unit_score);
    f.taken_before_load.push_back(u.session);
  }
  f.martingale->restore(added, f.state.capital);
  std::sort(f.taken_before_load.begin(), f.taken_before_load.end());
  const std::size_t keep = std::min<std::size_t>(record->units.size(), config_.canary_sessions);
  f.recent.assign(record->units.end() - static_cast<std::ptrdiff_t>(keep), record->units.end());
  record->units.clear();
  f.record = std::move(*record);
  return true;
}

std::size_t CoverageMonitor::follow(const std::string& fingerprint, const std::string& alias,
                                    std::uint64_t version) {
  Follower& f = followers_[{fingerprint, alias}];
  if (!f.martingale || f.version != version) {
    if (!load(f, fingerprint, alias, version)) return 0;
  }
  const std::int64_t now = clock_();
  // The newest mark at least the margin old: every session with a smaller id is visible now.
  while (f.marks.size() >= 2 && f.marks[1].first <= now - kLateCommitMarginMs) {
    f.marks.pop_front();
  }
  const std::uint64_t after = !f.marks.empty() && f.marks.front().first <= now - kLateCommitMarginMs
                                  ? f.marks.front().second
                                  : 0;
  if (after > 0) {
    // Every session taken before the load existed at the mark's pass, after the load.
    std::vector<std::string>().swap(f.taken_before_load);
    f.taken_ids.erase(f.taken_ids.begin(), f.taken_ids.upper_bound(after));
  }
  std::vector<std::uint64_t> pending_ids;
  pending_ids.reserve(f.pending.size());
  for (const auto& [id, p] : f.pending) pending_ids.push_back(id);
  // Sessions whose every window has a plan time after the freeze (plan times are Unix
  // seconds on vehicles): the new ones, and the pending ones again.
  const NumberedSessionSummaries read = store_.list_session_summaries_by_id(
      fingerprint, f.state.statistic,
      TimeRange{static_cast<double>(f.state.frozen_at_unix_ms) / 1000,
                std::numeric_limits<double>::infinity()},
      after, pending_ids);
  sessions_read_ += read.ids.size();
  f.marks.emplace_back(now, std::max(read.newest, f.marks.empty() ? 0 : f.marks.back().second));

  // A pending session not read again has left the range (a window before the freeze).
  std::map<std::uint64_t, Follower::Pending> pending;
  for (std::size_t i = 0; i < read.ids.size(); ++i) {
    const std::string& session = read.sessions[i];
    if (f.taken_ids.contains(read.ids[i]) || contains(f.taken_before_load, session) ||
        contains(f.calibration_sessions, session)) {
      continue;
    }
    const SessionSummary& summary = read.summaries[i];
    const auto was = f.pending.find(read.ids[i]);
    const bool changed = was == f.pending.end() || was->second.summary.windows != summary.windows;
    pending.emplace(read.ids[i],
                    Follower::Pending{session, summary, changed ? now : was->second.since});
  }
  f.pending = std::move(pending);

  const auto quiet_ms = static_cast<std::int64_t>(config_.quiet_seconds * 1000);
  std::vector<std::pair<std::uint64_t, const Follower::Pending*>> settled;  // (id, session)
  for (const auto& [id, p] : f.pending) {
    if (now - p.since >= quiet_ms) settled.emplace_back(id, &p);
  }
  if (settled.empty()) return 0;
  std::sort(settled.begin(), settled.end(), [](const auto& a, const auto& b) {
    return std::tie(a.second->since, a.second->session) <
           std::tie(b.second->since, b.second->session);
  });

  SessionList listed;
  for (const auto& [id, p] : settled) listed.sessions.push_back(p->session);
  const WindowSet windows = store_.list_windows(fingerprint, f.state.statistic, listed);
  // windows.sessions is ascending and each unit's windows are contiguous: count them per unit.
  std::vector<std::size_t> window_count(windows.sessions.size(), 0);
  for (const StoredWindow& w : windows.windows) ++window_count[w.unit];

  MonitorState next = f.state;
  ConformalTestMartingale martingale = *f.martingale;
  std::vector<MonitorUnit> units;
  bool newly_alarmed = false;
  const double log_threshold = std::log(alarm_threshold(next.delta));
  std::vector<std::uint64_t> unit_ids, retired;
  for (const auto& [id, p] : settled) {
    const std::string& session = p->session;
    const auto at = std::lower_bound(windows.sessions.begin(), windows.sessions.end(), session);
    if (at == windows.sessions.end() || *at != session) {
      retired.push_back(id);  // its windows are gone: never a unit
      continue;
    }
    const double score = p->summary.unit_score;
    martingale.update(score, tie_breaker(fingerprint, alias, version, session));
    ++next.units;
    next.windows += window_count[static_cast<std::size_t>(at - windows.sessions.begin())];
    next.max_log_value = std::max(next.max_log_value, martingale.log_value());
    if (!next.alarm && martingale.log_value() >= log_threshold) {
      next.alarm = true;
      next.alarm_unit = next.units;
      next.alarm_session = session;
      next.alarm_at_unix_ms = now;
      newly_alarmed = true;
    }
    units.push_back({session, score});
    unit_ids.push_back(id);
  }
  // Every count is a sum over units, so one evaluation of the pass's windows adds them all.
  for (MonitorEtaCounts& e : next.etas) {
    for (const UnitCertificates& u : certify_stored_units(windows.windows, e.q_hat, next.rho)) {
      e.covered_units += u.covered ? 1 : 0;
      e.certified.add(u.certified, u.windows);
      e.falsely_certified_units += u.falsely_certified ? 1 : 0;
    }
  }
  for (const std::uint64_t id : retired) f.pending.erase(id);
  if (units.empty()) return 0;
  next.capital = martingale.capital();

  MonitorRecord saved = f.record;
  saved.state = encode_monitor_state(next);
  if (!store_.save_monitor(saved, units)) {
    f.martingale.reset();  // another replica took these units: read its record next pass
    return 0;
  }
  saved.revision += 1;
  saved.updated_at_unix_ms = now;
  f.record = std::move(saved);
  f.state = std::move(next);
  *f.martingale = std::move(martingale);
  for (const MonitorUnit& u : units) f.recent.push_back(u);
  for (const std::uint64_t id : unit_ids) {
    f.pending.erase(id);
    f.taken_ids.insert(id);
  }
  if (f.recent.size() > config_.canary_sessions) {
    f.recent.erase(f.recent.begin(),
                   f.recent.end() - static_cast<std::ptrdiff_t>(config_.canary_sessions));
  }
  if (newly_alarmed) {
    spdlog::warn(
        "coverage alarm: fingerprint {} alias {} version {}: the test martingale crossed "
        "1/delta = {:.3g} at session {} ({}), and its largest value so far is {:.3g}; the "
        "certificate may no longer cover what the fleet drives",
        fingerprint, alias, version, 1 / f.state.delta, f.state.alarm_unit, f.state.alarm_session,
        std::exp(f.state.max_log_value));
    if (config_.canary_sessions > 0) freeze_canary(f, fingerprint, alias);
  }
  return units.size();
}

void CoverageMonitor::freeze_canary(Follower& f, const std::string& fingerprint,
                                    const std::string& alias) {
  FreezeRequest request;
  request.fingerprint = fingerprint;
  request.statistic = f.state.statistic;
  for (const MonitorEtaCounts& e : f.state.etas) request.etas.push_back(e.eta);
  SessionList recent;
  for (const MonitorUnit& u : f.recent) recent.sessions.push_back(u.session);
  request.selection = std::move(recent);
  request.note = "candidate after the coverage alarm on " + alias + " (version " +
                 std::to_string(f.version) + "): its latest " + std::to_string(f.recent.size()) +
                 " monitored sessions";
  try {
    const VersionInfo v = freeze_version(store_, request, clock_(), "monitor.canary_sessions");
    store_.set_alias(fingerprint, "canary", v.version);
    MonitorState next = f.state;
    next.canary_version = v.version;
    MonitorRecord saved = f.record;
    saved.state = encode_monitor_state(next);
    if (store_.save_monitor(saved, {})) {
      saved.revision += 1;
      f.record = std::move(saved);
      f.state = std::move(next);
    } else {
      f.martingale.reset();
    }
    spdlog::warn(
        "coverage alarm: froze candidate version {} of fingerprint {} from {} sessions "
        "and pointed alias canary at it ({} is unchanged)",
        v.version, fingerprint, f.recent.size(), alias);
    if (on_canary_) on_canary_();
  } catch (const std::exception& e) {
    spdlog::error("coverage alarm: could not freeze a candidate version of fingerprint {}: {}",
                  fingerprint, e.what());
  }
}

}  // namespace clearcert::calibration
