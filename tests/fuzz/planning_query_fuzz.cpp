// Fuzzes the evaluator's query path: a v2 PlanningQuery DDS sample, as a planner (or an
// attacker) may send it, built field by field from the input bytes — declared counts
// (candidate_count, steps, sample_count) that agree with the flat arrays or not, values that
// are finite or NaN, ±inf, huge or subnormal, absent agent poses that are often non-finite, a
// planner fingerprint that is well formed or not — then what EvaluatorService::handle_query
// does with it: view_query (small limits, so that they are reached), the pipelines of the
// query's planner identity (make_pipelines), certify_query, and on a rejection
// rejected_query_certificates.
//
// The oracle is the IDL's contract, checked independently of the evaluator: `problems` lists
// every field of the message that is wrong (shapes, limits, boxes, native index and scores,
// the planner fingerprint, the statistic, and the range of every pose that is read —
// every candidate value, agent poses only where `valid` is set). A query the path accepts
// must have none, and its Certificates must keep their promises (one per requested pipeline,
// one m̂ per candidate and never NaN, the selected index in range, the calibration applied
// as configured); a query it rejects must throw InvalidArgument naming one of them, spelled
// as the message's field ("candidates[12]", "futures[7]", "agents[2].box.width"). Anything
// else — a crash, another exception, a sanitizer report, a valid query rejected, an invalid
// one accepted, a field the message does not have — aborts, which libFuzzer reports.
#include <fuzzer/FuzzedDataProvider.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "clearcert/error.hpp"
#include "clearcert/evaluator/certifier.hpp"
#include "clearcert/evaluator/messages.hpp"
#include "clearcert/evaluator/pipeline.hpp"
#include "clearcert/geometry.hpp"

namespace {

namespace v2 = clearcert::v2;
namespace ev = clearcert::evaluator;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A planner identity with calibration versions (nominal: q̂ applied; cvar0.30: a version
// without q̂ for η; cvar0.10: a stale stream), and one the evaluator has never heard of.
constexpr const char* kCalibratedPlanner = "c0ffee0123456789";
constexpr const char* kOtherPlanner = "0123456789abcdef";
constexpr double kNominalQHat = 0.25;

[[noreturn]] void finding(const std::string& what) {
  std::fprintf(stderr, "planning_query_fuzz: %s\n", what.c_str());
  std::abort();
}

void expect(bool ok, const char* what) {
  if (!ok) finding(what);
}

// Exhausted input reads as 0 everywhere, which picks the typical case.
double value(FuzzedDataProvider& f, double typical_lo, double typical_hi) {
  switch (f.ConsumeIntegralInRange<int>(0, 15)) {
    case 8:
      return kNaN;
    case 9:
      return kInf;
    case 10:
      return -kInf;
    case 11:
      return f.ConsumeFloatingPoint<double>();  // anything, huge included
    case 12:
      return f.ConsumeFloatingPointInRange<double>(-1e9, 1e9);  // far: the float pass is off
    case 13:
      return f.ConsumeBool() ? -0.0 : 0.0;
    case 14:
      return f.ConsumeBool() ? std::numeric_limits<double>::denorm_min()
                             : -std::numeric_limits<double>::denorm_min();
    case 15:
      return -1.0;
    default:
      return f.ConsumeFloatingPointInRange<double>(typical_lo, typical_hi);
  }
}

// Mostly `n`, sometimes a few off or anything small: mismatched lengths are inputs too.
std::size_t length(FuzzedDataProvider& f, std::size_t n) {
  switch (f.ConsumeIntegralInRange<int>(0, 11)) {
    case 8:
      return n + 1;
    case 9:
      return n > 0 ? n - 1 : 0;
    case 10:
      return n >= 3 ? n - 3 : n + 3;  // one pose more or less
    case 11:
      return f.ConsumeIntegralInRange<std::size_t>(0, 40);
    default:
      return n;
  }
}

// A declared count: mostly in [1, typical_max], sometimes 0 or anything a uint32 holds.
std::uint32_t count(FuzzedDataProvider& f, std::uint32_t typical_max) {
  switch (f.ConsumeIntegralInRange<int>(0, 15)) {
    case 14:
      return 0;
    case 15:
      return f.ConsumeIntegral<std::uint32_t>();
    default:
      return f.ConsumeIntegralInRange<std::uint32_t>(1, typical_max);
  }
}

std::string hex16(FuzzedDataProvider& f) {
  static const char kHex[] = "0123456789abcdef";
  const auto bits = f.ConsumeIntegral<std::uint64_t>();
  std::string out(16, '0');
  for (std::size_t i = 0; i < 16; ++i) out[i] = kHex[(bits >> (4 * (15 - i))) & 0xf];
  return out;
}

std::string planner(FuzzedDataProvider& f) {
  switch (f.ConsumeIntegralInRange<int>(0, 9)) {
    case 3:
      return kOtherPlanner;
    case 4:
    case 5:
      return hex16(f);
    case 6: {  // one character that is not a lowercase hex digit
      std::string p = hex16(f);
      static const char kBad[] = {'A', 'F', 'g', 'x', ' ', '\0', '-', '\xff'};
      p[f.ConsumeIntegralInRange<std::size_t>(0, 15)] =
          kBad[f.ConsumeIntegralInRange<std::size_t>(0, sizeof kBad - 1)];
      return p;
    }
    case 7: {  // a digit short or long
      std::string p = hex16(f);
      return f.ConsumeBool() ? p + "0" : p.substr(0, 15);
    }
    case 8:
      return "";
    case 9:
      return f.ConsumeRandomLengthString(20);
    default:
      return kCalibratedPlanner;
  }
}

std::string statistic(FuzzedDataProvider& f) {
  static const char* kStatistics[] = {
      "",           "nominal",  "cvar0.30", "cvar0.10", "cvar0.3",    "cvar0.1",   "cvar1e-1",
      "cvar0.300",  "cvar3e-1", "cvar0.20", "cvar1",    "cvar1.5",    "cvar0",     "cvar",
      "cvarnan",    "cvarinf",  "median",   "cvar-0.2", "cvar1e-300", "cvar0.304", "cvar0.095",
      "cvar0.2999", "Nominal",  "nominal ", "cvar 0.3", "cvar+0.3",   "cvar0.3x"};
  constexpr std::size_t kKnown = std::size(kStatistics);
  const auto which = f.ConsumeIntegralInRange<std::size_t>(0, kKnown + 1);
  if (which < kKnown) return kStatistics[which];
  if (which == kKnown) {  // "cvar" and a decimal, a few digits or more than the names have
    char buf[40];
    std::snprintf(buf, sizeof buf, "cvar%.*f", f.ConsumeIntegralInRange<int>(0, 5),
                  f.ConsumeFloatingPointInRange<double>(0, 1.2));
    return buf;
  }
  return f.ConsumeRandomLengthString(10);
}

v2::BoxSize box(FuzzedDataProvider& f) {
  v2::BoxSize b;
  b.length(value(f, 0.5, 12));
  b.width(value(f, 0.5, 3));
  return b;
}

// `n` flat values x, y, yaw, x, ...; `absent(i)` says whether pose i is one that is never
// read, whose values are then often non-finite.
template <class Absent>
std::vector<double> flat_poses(FuzzedDataProvider& f, std::size_t n, Absent absent) {
  std::vector<double> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (absent(i / 3)) {
      switch (f.ConsumeIntegralInRange<int>(0, 3)) {
        case 1:
          out[i] = kNaN;
          continue;
        case 2:
          out[i] = f.ConsumeBool() ? kInf : -kInf;
          continue;
        default:
          break;
      }
    }
    out[i] = i % 3 == 2 ? value(f, -4, 4) : value(f, -50, 50);
  }
  return out;
}

// 3·a·b·c, or nullopt when a declared count is beyond anything the decoder builds.
std::optional<std::size_t> flat_size(std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  if (a > 64 || b > 64 || c > 64) return std::nullopt;
  return static_cast<std::size_t>(3 * a * b * c);
}

v2::PlanningQuery message(FuzzedDataProvider& f) {
  v2::PlanningQuery m;
  m.vehicle_id(f.ConsumeRandomLengthString(12));
  m.planner_fingerprint(planner(f));
  m.session_id(f.ConsumeRandomLengthString(12));
  m.window_id(f.ConsumeIntegral<std::uint32_t>());
  m.site(f.ConsumeRandomLengthString(8));
  m.plan_time(value(f, 0, 100));
  m.step_seconds(f.ConsumeBool() ? value(f, 0.01, 1) : 0.1);
  m.statistic(statistic(f));
  m.ego_box(box(f));
  m.steps(count(f, 18));
  m.candidate_count(count(f, 10));
  const auto none = [](std::size_t) { return false; };
  const auto candidate_values = flat_size(m.candidate_count(), m.steps(), 1);
  m.candidates(flat_poses(
      f, candidate_values ? length(f, *candidate_values) : f.ConsumeIntegralInRange(0, 60), none));
  m.has_native_index(f.ConsumeBool());
  m.native_index(f.ConsumeIntegralInRange<int>(0, 15) == 15
                     ? f.ConsumeIntegral<std::uint32_t>()
                     : f.ConsumeIntegralInRange<std::uint32_t>(0, 12));
  const std::size_t scores =
      f.ConsumeBool() ? length(f, std::min<std::size_t>(m.candidate_count(), 64)) : 0;
  for (std::size_t i = 0; i < scores; ++i) m.native_scores().push_back(value(f, 0, 1));
  m.sample_count(count(f, 6));
  const std::size_t J = f.ConsumeIntegralInRange<std::size_t>(0, 6);
  for (std::size_t j = 0; j < J; ++j) {
    v2::PredictedAgent a;
    a.id(f.ConsumeRandomLengthString(6));
    a.box(box(f));
    m.agents().push_back(std::move(a));
  }
  const auto mask_values = flat_size(J, m.steps(), 1);
  const std::size_t flags =
      mask_values ? length(f, *mask_values / 3) : f.ConsumeIntegralInRange(0, 40);
  for (std::size_t i = 0; i < flags; ++i) {
    m.valid().push_back(f.ConsumeIntegralInRange(0, 3) != 3);
  }
  const auto future_values =
      m.sample_count() < 64 ? flat_size(1 + m.sample_count(), J, m.steps()) : std::nullopt;
  const std::size_t per_future = J * m.steps();
  const auto absent = [&](std::size_t pose) {
    if (per_future == 0 || m.valid().size() != per_future) return false;
    return !m.valid()[pose % per_future];
  };
  m.futures(flat_poses(
      f, future_values ? length(f, *future_values) : f.ConsumeIntegralInRange(0, 60), absent));
  return m;
}

// --- The oracle: what is wrong with a message, independently of the evaluator. ---

bool positive_finite(double v) { return std::isfinite(v) && v > 0; }
bool box_side(double v) { return positive_finite(v) && v <= clearcert::kMaxBoxSize; }
// A pose's flat component i (x, y, yaw, x, ...): a coordinate within ±kMaxCoordinate, a
// finite yaw.
bool pose_component(double v, std::size_t i) {
  return std::isfinite(v) && (i % 3 == 2 || std::abs(v) <= clearcert::kMaxCoordinate);
}

bool is_fingerprint(const std::string& s) {
  if (s.size() != 16) return false;
  return std::all_of(s.begin(), s.end(),
                     [](char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); });
}

std::optional<double> decimal(const std::string& text) {
  double v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return v;
}

// The statistic a query names, as a value: "nominal", or "cvar" and a decimal β.
struct Named {
  bool cvar = false;
  double beta = 1.0;
};
std::optional<Named> named_statistic(const std::string& s) {
  if (s == "nominal") return Named{};
  if (s.rfind("cvar", 0) != 0) return std::nullopt;
  const auto beta = decimal(s.substr(4));
  if (!beta || !std::isfinite(*beta)) return std::nullopt;
  return Named{true, *beta};
}

// The pipelines a statistic asks for: every one for an empty statistic, else those whose
// name (statistic_name, "cvar0.30") means the same value — "cvar0.3" does, "cvar0.304" not.
std::vector<std::size_t> asked_pipelines(const std::string& s,
                                         const std::vector<ev::Pipeline>& pipelines) {
  std::vector<std::size_t> out;
  const auto asked = named_statistic(s);
  for (std::size_t i = 0; i < pipelines.size(); ++i) {
    const auto served = named_statistic(pipelines[i].statistic_name);
    if (!served) finding("a pipeline name that is no statistic: " + pipelines[i].statistic_name);
    if (s.empty() || (asked && asked->cvar == served->cvar && asked->beta == served->beta)) {
      out.push_back(i);
    }
  }
  return out;
}

std::string at(const char* field, std::size_t i) {
  return std::string(field) + "[" + std::to_string(i) + "]";
}

// Every field of `m` that is wrong, spelled as a rejection must name it. A field is only
// judged once what it depends on is right (the poses once every shape is), because the path
// cannot name what it cannot read.
std::vector<std::string> problems(const v2::PlanningQuery& m, const ev::QueryLimits& limits,
                                  const std::vector<ev::Pipeline>& pipelines) {
  std::vector<std::string> out;
  const auto wrong = [&](bool bad, std::string field) {
    if (bad) out.push_back(std::move(field));
    return bad;
  };
  wrong(m.vehicle_id().empty(), "vehicle_id");
  wrong(!is_fingerprint(m.planner_fingerprint()), "planner_fingerprint");
  wrong(m.session_id().empty(), "session_id");
  wrong(!std::isfinite(m.plan_time()), "plan_time");
  wrong(!positive_finite(m.step_seconds()), "step_seconds");
  wrong(!box_side(m.ego_box().length()), "ego_box.length");
  wrong(!box_side(m.ego_box().width()), "ego_box.width");

  const std::uint64_t C = m.candidate_count(), K = m.steps(), N = m.sample_count();
  const std::uint64_t J = m.agents().size();
  const bool c_ok = !wrong(C == 0 || C > limits.max_candidates, "candidate_count");
  const bool k_ok = !wrong(K == 0 || K > limits.max_steps, "steps");
  const bool candidates_ok =
      c_ok && k_ok && !wrong(m.candidates().size() != 3 * C * K, "candidates");
  if (m.has_native_index()) wrong(m.native_index() >= C, "native_index");
  const auto& scores = m.native_scores();
  if (!wrong(!scores.empty() && scores.size() != C, "native_scores")) {
    for (std::size_t c = 0; c < scores.size(); ++c) {
      wrong(!std::isfinite(scores[c]), at("native_scores", c));
    }
  }
  const bool j_ok = !wrong(J > limits.max_agents, "agents");
  const bool n_ok = !wrong(N > limits.max_samples, "sample_count");
  for (std::size_t j = 0; j < J; ++j) {
    const v2::BoxSize& b = m.agents()[j].box();
    wrong(!box_side(b.length()), at("agents", j) + ".box.length");
    wrong(!box_side(b.width()), at("agents", j) + ".box.width");
  }
  const bool valid_ok = j_ok && k_ok && !wrong(m.valid().size() != J * K, "valid");
  const bool futures_ok =
      j_ok && k_ok && n_ok && !wrong(m.futures().size() != 3 * (1 + N) * J * K, "futures");

  const auto wanted = asked_pipelines(m.statistic(), pipelines);
  if (!wrong(wanted.empty(), "statistic")) {
    for (std::size_t i : wanted) {
      wrong(pipelines[i].statistic.kind == clearcert::StatisticKind::kCvar && N == 0,
            "sample_count");
    }
  }

  if (candidates_ok) {
    for (std::size_t i = 0; i < m.candidates().size(); ++i) {
      wrong(!pose_component(m.candidates()[i], i), at("candidates", i));
    }
  }
  if (valid_ok && futures_ok) {
    const std::size_t per_future = J * K;
    for (std::size_t i = 0; i < m.futures().size(); ++i) {
      if (!m.valid()[(i / 3) % per_future]) continue;  // absent: never read
      wrong(!pose_component(m.futures()[i], i), at("futures", i));
    }
  }
  return out;
}

// The message's own fields (idl/clearcert/v2/query.idl), as reasons must name them.
bool names_a_message_field(const std::string& field) {
  static const char* kFields[] = {"vehicle_id",
                                  "planner_fingerprint",
                                  "session_id",
                                  "window_id",
                                  "site",
                                  "plan_time",
                                  "step_seconds",
                                  "statistic",
                                  "ego_box",
                                  "candidate_count",
                                  "steps",
                                  "candidates",
                                  "has_native_index",
                                  "native_index",
                                  "native_scores",
                                  "sample_count",
                                  "agents",
                                  "valid",
                                  "futures"};
  const std::string head = field.substr(0, field.find_first_of(".["));
  return std::find(std::begin(kFields), std::end(kFields), head) != std::end(kFields);
}

// --- The evaluator's side, as EvaluatorService sets it up. ---

struct Evaluator {
  ev::PipelineSettings settings;
  ev::CalibrationSettings calibration_settings;
  std::vector<ev::Pipeline> calibrated = ev::make_pipelines(kCalibratedPlanner, settings);
  std::vector<ev::Pipeline> unbound = ev::make_pipelines("", settings);
  ev::CalibrationState calibration{[&] {
                                     std::map<std::string, std::string> out;
                                     for (const auto& p : calibrated) {
                                       out[p.fingerprint] = p.statistic_name;
                                     }
                                     return out;
                                   }(),
                                   std::chrono::seconds(60), calibration_settings.eta};
  std::map<std::string, std::shared_ptr<const std::vector<ev::Pipeline>>> planners;

  Evaluator() {
    expect(calibrated.size() == 3 && calibrated[0].statistic_name == "nominal" &&
               calibrated[1].statistic_name == "cvar0.30" &&
               calibrated[2].statistic_name == "cvar0.10",
           "the default pipelines are not nominal, cvar0.30, cvar0.10");
    const auto& fp = [&](std::size_t i) { return calibrated[i].fingerprint; };
    calibration.stream_up(fp(0));
    expect(calibration.apply(fp(0), {fp(0), "nominal", 7, kNominalQHat}), "apply nominal");
    calibration.stream_up(fp(1));
    expect(calibration.apply(fp(1), {fp(1), "cvar0.30", 8, std::nullopt}), "apply cvar0.30");
    calibration.stream_up(fp(2));
    expect(calibration.apply(fp(2), {fp(2), "cvar0.10", 9, 0.5}), "apply cvar0.10");
    calibration.stream_lost(fp(2), ev::Clock::now() - std::chrono::hours(1));
  }

  // PlannerRegistry::pipelines_of without its limit (every identity is served here).
  const std::vector<ev::Pipeline>& pipelines_of(const std::string& planner) {
    if (planner == kCalibratedPlanner) return calibrated;
    auto it = planners.find(planner);
    if (it == planners.end()) {
      if (planners.size() >= 256) planners.clear();
      it = planners
               .emplace(planner, std::make_shared<const std::vector<ev::Pipeline>>(
                                     ev::make_pipelines(planner, settings)))
               .first;
    }
    return *it->second;
  }
};

// What the Certificates of an accepted query must hold.
void check_certificates(const v2::PlanningQuery& m, const ev::CertifiedQuery& result,
                        const std::vector<ev::Pipeline>& pipelines,
                        const ev::CalibrationSettings& settings) {
  const auto wanted = asked_pipelines(m.statistic(), pipelines);
  expect(result.certificates.size() == wanted.size() && result.selections.size() == wanted.size(),
         "not one Certificate per requested pipeline");
  const std::size_t C = m.candidate_count();
  bool any_present = false;
  for (bool v : m.valid()) any_present = any_present || v;
  for (std::size_t i = 0; i < wanted.size(); ++i) {
    const v2::Certificate& c = result.certificates[i];
    const ev::Pipeline& p = pipelines[wanted[i]];
    expect(result.selections[i].pipeline == wanted[i], "selection of another pipeline");
    expect(c.vehicle_id() == m.vehicle_id() && c.planner_fingerprint() == m.planner_fingerprint() &&
               c.session_id() == m.session_id() && c.window_id() == m.window_id() &&
               c.plan_time() == m.plan_time(),
           "keys not echoed");
    expect(c.statistic() == p.statistic_name && c.fingerprint() == p.fingerprint &&
               !c.fingerprint().empty(),
           "statistic or fingerprint not the pipeline's");
    expect(c.plan_time_margins().size() == C, "not one m̂ per candidate");
    bool all_below_gate = true;
    for (const double margin : c.plan_time_margins()) {
      expect(!std::isnan(margin), "an m̂ is NaN");
      expect(any_present || margin == kInf, "an m̂ without any agent pose is not +inf");
      all_below_gate = all_below_gate && margin < p.settings.selector.gate;
    }
    expect(c.selected_index() < C && result.selections[i].selected == c.selected_index(),
           "selected index out of range");
    expect(c.plan_time_margin() == c.plan_time_margins()[c.selected_index()] &&
               result.selections[i].plan_time_margin == c.plan_time_margin(),
           "plan_time_margin is not the selected candidate's");
    if (p.settings.selector.kind == clearcert::SelectorKind::kSafetyGate) {
      expect(c.fallback() == all_below_gate, "fallback although a candidate passed the gate");
    }
    // The calibration as configured in Evaluator: only the calibrated planner's nominal
    // pipeline applies a q̂.
    const bool calibrated = m.planner_fingerprint() == kCalibratedPlanner;
    const v2::CertificateStatus status = !calibrated || p.statistic_name == "cvar0.30"
                                             ? v2::NO_CALIBRATION
                                         : p.statistic_name == "cvar0.10" ? v2::STALE_CALIBRATION
                                                                          : v2::OK;
    expect(c.status() == status, "unexpected calibration status");
    // m̂ = +∞ (no predicted agent) is never certified, and an OK certificate says why.
    const bool finite_margin = std::isfinite(c.plan_time_margin());
    expect((status == v2::OK && finite_margin) == c.reason().empty(),
           "reason empty iff OK with a finite m̂");
    if (status == v2::OK) {
      expect(c.q_hat() == kNominalQHat && c.calibration_version() == 7, "q̂ not applied");
      expect(
          c.certified() == (finite_margin && c.plan_time_margin() >= kNominalQHat + settings.rho),
          "certified although m̂ < q̂ + ρ or m̂ = +inf, or not although m̂ ≥ q̂ + ρ");
    } else {
      expect(!c.certified(), "certified without a calibration");
    }
    if (c.q_hat() == kInf) expect(c.lower_bound() == -kInf, "a lower bound without q̂");
    if (!finite_margin) expect(c.lower_bound() == -kInf, "a lower bound for m̂ = +inf");
  }
}

// view_query(to_message(q)) holds exactly q's values (planners build their messages so).
void check_round_trip(const ev::QueryView& q, const ev::QueryLimits& limits) {
  ev::QueryData d;
  d.vehicle = q.vehicle;
  d.planner = q.planner;
  d.session = q.session;
  d.window = q.window;
  d.site = q.site;
  d.plan_time = q.plan_time;
  d.statistic = q.statistic;
  d.step_seconds = q.step_seconds;
  d.ego_box = q.ego_box;
  d.candidate_count = q.candidate_count;
  d.steps = q.steps;
  d.candidates.assign(q.candidates.begin(), q.candidates.end());
  d.agent_count = q.agent_count;
  d.futures = q.futures;
  d.agent_boxes = q.agent_boxes;
  d.predicted.assign(q.predicted.begin(), q.predicted.end());
  d.valid = q.valid;
  d.native_index = q.native_index;
  d.native_scores.assign(q.native_scores.begin(), q.native_scores.end());
  const v2::PlanningQuery message = ev::to_message(d);
  const ev::QueryView back = ev::view_query(message, limits);
  const auto same_bytes = [](auto a, auto b) {
    return a.size() == b.size() &&
           (a.empty() || std::memcmp(a.data(), b.data(), a.size_bytes()) == 0);
  };
  const auto same_box = [](const clearcert::Box& a, const clearcert::Box& b) {
    return a.length == b.length && a.width == b.width;
  };
  bool boxes = back.agent_boxes.size() == q.agent_boxes.size();
  for (std::size_t j = 0; boxes && j < q.agent_boxes.size(); ++j) {
    boxes = same_box(back.agent_boxes[j], q.agent_boxes[j]);
  }
  expect(back.vehicle == q.vehicle && back.planner == q.planner && back.session == q.session &&
             back.window == q.window && back.site == q.site && back.plan_time == q.plan_time &&
             back.statistic == q.statistic && back.step_seconds == q.step_seconds &&
             same_box(back.ego_box, q.ego_box) && back.candidate_count == q.candidate_count &&
             back.steps == q.steps && back.agent_count == q.agent_count &&
             back.futures == q.futures && boxes && back.valid == q.valid &&
             back.native_index == q.native_index && same_bytes(back.candidates, q.candidates) &&
             same_bytes(back.predicted, q.predicted) &&
             same_bytes(back.native_scores, q.native_scores),
         "view_query(to_message(q)) differs from q");
}

// The answer to a rejected query, as handle_query sends it.
void check_rejection(const v2::PlanningQuery& m, const std::vector<ev::Pipeline>* pipelines,
                     const std::vector<ev::Pipeline>& unbound,
                     const ev::CalibrationSettings& settings, const clearcert::InvalidArgument& e) {
  const auto certificates = ev::rejected_query_certificates(m, pipelines ? *pipelines : unbound,
                                                            settings, v2::INVALID_QUERY, e.what());
  expect(!certificates.empty(), "a rejected query answered with no Certificate");
  for (const auto& c : certificates) {
    expect(c.status() == v2::INVALID_QUERY && c.reason() == e.what() && !c.certified() &&
               std::isnan(c.plan_time_margin()) && c.plan_time_margins().empty() &&
               c.q_hat() == kInf && c.calibration_version() == -1,
           "a rejection's Certificate holds more than the rejection");
    expect(!c.statistic().empty(), "a rejection's Certificate without a statistic");
    expect(c.fingerprint().empty() == (pipelines == nullptr || e.field() == "statistic"),
           "a rejection's fingerprint present or missing");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Evaluator evaluator;
  FuzzedDataProvider f(data, size);
  const v2::PlanningQuery m = message(f);
  // Small limits, so that the limit checks are reached too.
  ev::QueryLimits limits;
  limits.max_candidates = 8;
  limits.max_steps = 16;
  limits.max_agents = 4;
  limits.max_samples = 4;
  const std::vector<ev::Pipeline>* pipelines = nullptr;
  // Every planner identity has the same statistics: the unbound pipelines name them.
  const std::vector<std::string> wrong = problems(m, limits, evaluator.unbound);
  try {
    const ev::QueryView q = ev::view_query(m, limits);
    pipelines = &evaluator.pipelines_of(q.planner);
    const ev::CertifiedQuery result = ev::certify_query(
        q, *pipelines, evaluator.calibration, evaluator.calibration_settings, ev::Clock::now());
    if (!wrong.empty()) finding("accepted a query whose " + wrong.front() + " is wrong");
    expect(!ev::invalid_pose_error(q).has_value(),
           "invalid_pose_error names a pose of a valid query");
    check_certificates(m, result, *pipelines, evaluator.calibration_settings);
    check_round_trip(q, limits);
  } catch (const clearcert::InvalidArgument& e) {
    if (!names_a_message_field(e.field())) {
      finding(std::string("a reason that names no field of the message: ") + e.what());
    }
    if (std::find(wrong.begin(), wrong.end(), e.field()) == wrong.end()) {
      finding(std::string("rejected naming a field that is not wrong: ") + e.what() +
              (wrong.empty() ? " (nothing is wrong)" : " (wrong: " + wrong.front() + ", ...)"));
    }
    check_rejection(m, pipelines, evaluator.unbound, evaluator.calibration_settings, e);
  } catch (const std::exception& e) {
    finding(std::string("an exception other than InvalidArgument: ") + e.what());
  }
  return 0;
}
