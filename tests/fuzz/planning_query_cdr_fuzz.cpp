// Fuzzes what the evaluator receives from the network: any bytes as the serialized payload of
// a clearcert/v2/query sample, decoded by the type support the evaluator registers
// (SafeDecoding over fastddsgen's), then view_query and certify_query as in
// EvaluatorService::handle_query. planning_query_fuzz builds well-formed samples field by
// field; this target is the layer below it: encapsulation, sequence lengths, string lengths,
// boolean bytes, alignment, truncation, both endiannesses.
//
// The oracle: decoding either fails (false) or yields a sample; a sample is either rejected
// with InvalidArgument naming a field, or answered with one Certificate per requested
// pipeline and one m̂ per candidate, never NaN. An exception of any other type, a crash or a
// sanitizer report aborts, which libFuzzer reports.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>

#include "clearcert/error.hpp"
#include "clearcert/evaluator/certifier.hpp"
#include "clearcert/evaluator/messages.hpp"
#include "clearcert/evaluator/pipeline.hpp"
#include "clearcert/evaluator/type_support.hpp"
#include "clearcert/v2/queryPubSubTypes.h"

namespace {

namespace ev = clearcert::evaluator;

[[noreturn]] void finding(const char* what) {
  std::fprintf(stderr, "planning_query_cdr_fuzz: %s\n", what);
  std::abort();
}

// Small limits, so that they are reached by inputs of a few kilobytes.
ev::QueryLimits limits() {
  ev::QueryLimits l;
  l.max_candidates = 8;
  l.max_steps = 16;
  l.max_agents = 4;
  l.max_samples = 8;
  return l;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static ev::SafeDecoding<clearcert::v2::PlanningQueryPubSubType> type;
  static const ev::CalibrationState state({}, std::chrono::seconds(60), 0.1);
  static const ev::CalibrationSettings settings;
  static const ev::QueryLimits kLimits = limits();
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(size));
  if (size > 0) std::memcpy(payload.data, data, size);
  payload.length = static_cast<std::uint32_t>(size);
  clearcert::v2::PlanningQuery message;
  try {
    if (!type.deserialize(&payload, &message)) return 0;
  } catch (...) {
    finding("the registered type support threw while decoding");
  }
  try {
    const ev::QueryView query = ev::view_query(message, kLimits);
    const auto pipelines = ev::make_pipelines(query.planner, ev::PipelineSettings{});
    const ev::CertifiedQuery result =
        ev::certify_query(query, pipelines, state, settings, ev::Clock::now());
    if (result.certificates.empty()) finding("an accepted query got no certificate");
    for (const auto& c : result.certificates) {
      if (c.plan_time_margins().size() != query.candidate_count) {
        finding("a certificate without one m̂ per candidate");
      }
      for (double m : c.plan_time_margins()) {
        if (std::isnan(m)) finding("a NaN m̂");
      }
      if (c.selected_index() >= query.candidate_count) finding("a selection out of range");
    }
  } catch (const clearcert::InvalidArgument& e) {
    if (e.field().empty()) finding("a rejection naming no field");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    finding("an exception other than InvalidArgument");
  }
  return 0;
}
