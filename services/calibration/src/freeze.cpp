#include "freeze.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <ctime>

#include "calibration.hpp"
#include "clearcert/calibration/validation.hpp"
#include "clearcert/error.hpp"

namespace clearcert::calibration {
namespace {

// CPU time of the calling thread: what a freeze costs, whatever else the machine runs.
double thread_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
}

}  // namespace

void require_listed_sessions_present(const SessionSelection& selection,
                                     const std::vector<std::string>& sessions,
                                     const std::string& field) {
  const auto* list = std::get_if<SessionList>(&selection);
  if (!list) return;
  for (std::size_t i = 0; i < list->sessions.size(); ++i) {
    require(std::binary_search(sessions.begin(), sessions.end(), list->sessions[i]),
            field + ".sessions[" + std::to_string(i) + "]",
            "no residuals stored for session \"" + list->sessions[i] +
                "\" with this fingerprint and statistic");
  }
}

VersionInfo freeze_version(ResidualStore& store, const FreezeRequest& request,
                           std::int64_t created_at_unix_ms, const std::string& selection_field) {
  const double t0 = thread_cpu_ms();
  // One summary per session, kept on ingest: the cost is in sessions, not windows.
  SessionSummaries sessions =
      store.list_session_summaries(request.fingerprint, request.statistic, request.selection);
  require_listed_sessions_present(request.selection, sessions.sessions, selection_field);
  const double t1 = thread_cpu_ms();
  if (sessions.sessions.empty()) {
    throw NothingToFreeze("no residuals stored for fingerprint " + request.fingerprint +
                          ", statistic " + request.statistic + " and selection " +
                          describe(request.selection));
  }
  VersionInfo v = compute_version(std::move(sessions), request.etas);
  const double t2 = thread_cpu_ms();
  v.fingerprint = request.fingerprint;
  v.statistic = request.statistic;
  v.created_at_unix_ms = created_at_unix_ms;
  v.note = request.note;
  v.selection = describe(request.selection);
  v.version = store.create_version(v);
  const double t3 = thread_cpu_ms();
  spdlog::info(
      "FreezeVersion: fingerprint {} version {} ({}, n = {}, {}); CPU: read {:.0f} ms, "
      "computed {:.0f} ms, stored {:.0f} ms",
      v.fingerprint, v.version, v.statistic, v.n, v.selection, t1 - t0, t2 - t1, t3 - t2);
  return v;
}

}  // namespace clearcert::calibration
