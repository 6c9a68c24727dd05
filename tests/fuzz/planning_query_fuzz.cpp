// Fuzzes the evaluator's query path: a PlanningQuery DDS sample, as a planner (or an attacker)
// may send it, built field by field from the input bytes — sizes that agree or not, values
// that are finite or NaN, ±inf, huge, subnormal — then what the service does with it:
// query_from_message (small limits) and certify_query for the default pipelines (nominal,
// CVaR 0.30, CVaR 0.10), exactly as EvaluatorService::handle_query. A query is either
// rejected with InvalidArgument naming a field of the message, or certified: one Certificate
// per requested pipeline, one m̂ per candidate (never NaN), a selected index in range. Anything
// else — a crash, another exception, a sanitizer report, an invalid query accepted (the core
// rejecting what the boundary let through), a reason naming no field of the message — aborts,
// which libFuzzer reports.
#include <fuzzer/FuzzedDataProvider.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "clearcert/error.hpp"
#include "clearcert/evaluator/certifier.hpp"
#include "clearcert/evaluator/messages.hpp"
#include "clearcert/evaluator/pipeline.hpp"

namespace {

namespace v1 = clearcert::v1;

double value(FuzzedDataProvider& f, double typical_lo, double typical_hi) {
  switch (f.ConsumeIntegralInRange<int>(0, 15)) {
    case 0:
      return std::numeric_limits<double>::quiet_NaN();
    case 1:
      return std::numeric_limits<double>::infinity();
    case 2:
      return -std::numeric_limits<double>::infinity();
    case 3:
      return f.ConsumeFloatingPoint<double>();  // anything, huge included
    case 4:
      return 0.0;
    case 5:
      return -0.0;
    case 6:
      return std::numeric_limits<double>::denorm_min();
    case 7:
      return -1.0;
    default:
      return f.ConsumeFloatingPointInRange<double>(typical_lo, typical_hi);
  }
}

// Mostly `k`, sometimes one off or anything small: mismatched lengths are inputs too.
std::size_t length(FuzzedDataProvider& f, std::size_t k) {
  switch (f.ConsumeIntegralInRange<int>(0, 7)) {
    case 0:
      return k + 1;
    case 1:
      return k > 0 ? k - 1 : 0;
    case 2:
      return f.ConsumeIntegralInRange<std::size_t>(0, 20);
    default:
      return k;
  }
}

v1::PoseSequence poses(FuzzedDataProvider& f, std::size_t k) {
  v1::PoseSequence s;
  for (std::size_t i = 0; i < k; ++i) {
    v1::Pose2D p;
    p.x(value(f, -50, 50));
    p.y(value(f, -50, 50));
    p.yaw(value(f, -4, 4));
    s.poses().push_back(p);
  }
  return s;
}

v1::BoxSize box(FuzzedDataProvider& f) {
  v1::BoxSize b;
  b.length(value(f, 0.5, 12));
  b.width(value(f, 0.5, 3));
  return b;
}

v1::PlanningQuery message(FuzzedDataProvider& f) {
  v1::PlanningQuery m;
  m.vehicle_id(f.ConsumeRandomLengthString(12));
  m.session_id(f.ConsumeRandomLengthString(12));
  m.window_id(f.ConsumeIntegral<std::uint32_t>());
  m.site(f.ConsumeRandomLengthString(8));
  m.plan_time(value(f, 0, 100));
  m.step_seconds(f.ConsumeBool() ? 0.1 : value(f, 0.01, 1));
  static const char* kStatistics[] = {"",        "nominal",  "cvar0.30",  "cvar0.1",
                                      "cvar1.5", "cvar0",    "cvar",      "cvarnan",
                                      "median",  "cvar-0.2", "cvar1e-300"};
  const auto which = f.ConsumeIntegralInRange<std::size_t>(0, std::size(kStatistics));
  m.statistic(which < std::size(kStatistics) ? std::string(kStatistics[which])
                                             : f.ConsumeRandomLengthString(10));
  m.ego_box(box(f));
  const std::size_t K = f.ConsumeIntegralInRange<std::size_t>(0, 18);
  const std::size_t C = f.ConsumeIntegralInRange<std::size_t>(0, 10);
  for (std::size_t c = 0; c < C; ++c) m.candidates().push_back(poses(f, length(f, K)));
  m.has_native_index(f.ConsumeBool());
  m.native_index(f.ConsumeIntegralInRange<std::uint32_t>(0, 12));
  const std::size_t scores = f.ConsumeBool() ? 0 : length(f, C);
  for (std::size_t i = 0; i < scores; ++i) m.native_scores().push_back(value(f, 0, 1));
  const std::size_t J = f.ConsumeIntegralInRange<std::size_t>(0, 6);
  const std::size_t N = f.ConsumeIntegralInRange<std::size_t>(0, 6);
  for (std::size_t j = 0; j < J; ++j) {
    v1::QueryAgent a;
    a.id(f.ConsumeRandomLengthString(6));
    a.box(box(f));
    a.nominal(poses(f, length(f, K)).poses());
    const std::size_t valid = length(f, K);
    for (std::size_t k = 0; k < valid; ++k)
      a.valid().push_back(f.ConsumeIntegralInRange(0, 3) != 0);
    const std::size_t n = f.ConsumeIntegralInRange(0, 5) == 0 ? length(f, N) : N;
    for (std::size_t i = 0; i < n; ++i) a.samples().push_back(poses(f, length(f, K)));
    m.agents().push_back(a);
  }
  return m;
}

}  // namespace

// The message's own fields, as reasons must name them (first path component).
bool names_a_message_field(const std::string& field) {
  static const char* kFields[] = {"vehicle_id", "session_id",       "window_id",    "site",
                                  "plan_time",  "step_seconds",     "statistic",    "ego_box",
                                  "candidates", "has_native_index", "native_index", "native_scores",
                                  "agents"};
  const std::string head = field.substr(0, field.find_first_of(".["));
  for (const char* f : kFields) {
    if (head == f) return true;
  }
  return false;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace clearcert;
  static const std::vector<evaluator::Pipeline> pipelines =
      evaluator::make_pipelines(replay::ReplayConfig{});
  static const evaluator::CalibrationState calibration(
      [] {
        std::map<std::string, std::string> out;
        for (const auto& p : pipelines) out[p.fingerprint] = p.statistic_name;
        return out;
      }(),
      std::chrono::seconds(60), 0.1);
  FuzzedDataProvider f(data, size);
  const v1::PlanningQuery m = message(f);
  // Small limits, so that the limit checks are reached too.
  evaluator::QueryLimits limits;
  limits.max_candidates = 8;
  limits.max_steps = 16;
  limits.max_agents = 4;
  limits.max_samples = 4;
  const evaluator::CalibrationSettings settings;
  evaluator::QueryData q;
  try {
    q = evaluator::query_from_message(m, limits);
    const evaluator::CertifiedQuery result =
        evaluator::certify_query(q, pipelines, calibration, settings, evaluator::Clock::now());
    const std::size_t wanted = evaluator::requested_pipelines(q.statistic, pipelines).size();
    if (result.certificates.size() != wanted) std::abort();
    for (const auto& c : result.certificates) {
      if (c.plan_time_margins().size() != q.candidate_count) std::abort();
      for (const double margin : c.plan_time_margins()) {
        if (std::isnan(margin)) std::abort();
      }
      if (c.selected_index() >= q.candidate_count || c.certified()) std::abort();
    }
  } catch (const InvalidArgument& e) {
    if (!names_a_message_field(e.field())) {
      std::fprintf(stderr, "a reason that names no field of the message: %s\n", e.what());
      std::abort();
    }
    return 0;
  }
  // And it travels back unchanged (planners build their messages with to_message).
  const evaluator::QueryData back = evaluator::query_from_message(evaluator::to_message(q), limits);
  if (back.candidates.size() != q.candidates.size() ||
      back.predicted.size() != q.predicted.size() || back.valid != q.valid ||
      back.native_index != q.native_index) {
    std::abort();
  }
  return 0;
}
