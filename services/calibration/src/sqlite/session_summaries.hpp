// The SQLite store's per-session summaries (store.hpp, SessionSummary): the tables and their
// back-fill (migration 3), their upkeep inside the writer's transaction, and their reads.
// A summary row only ever grows by windows the same transaction inserted, so a re-sent window
// (ON CONFLICT DO NOTHING, no change) and a rolled-back batch leave it as it was.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "clearcert/calibration/store.hpp"
#include "clearcert/calibration/types.hpp"
#include "session_summary.hpp"
#include "sqlite/connection.hpp"

namespace clearcert::calibration::sqlite {

// Creates session_summaries and session_tags and fills them from residual_windows.
const std::vector<std::string_view>& session_summary_migration();

// Moves session_tags onto the summary row: columns `sites` and `cities`, each a tag list
// (below), and drops the table. A new session then costs one row instead of three.
const std::vector<std::string_view>& tags_on_summary_migration();

// A tag list (the columns `sites`, `cities`): the distinct values in byte order, each followed
// by '\n' ("" is no tag, "\n" the empty tag). Tags are printable ASCII (validation.hpp), so
// '\n' never occurs in one; a selection matches with instr('\n' || list, '\n' || value || '\n').

// The windows of one run of a batch (consecutive records of one session) that were actually
// inserted; flush() adds them to the session's summary row, whose tag lists were `sites` and
// `cities` when the run started (empty for a session without a summary).
class SessionRun {
 public:
  void start(std::int64_t partition, std::int64_t session, std::string_view sites,
             std::string_view cities);
  void add(const ResidualRecord& r);
  void flush(Connection& writer);

 private:
  std::int64_t partition_ = 0;
  std::int64_t session_ = 0;
  SessionAccumulator windows_;
  std::string stored_sites_, stored_cities_;      // tag lists
  std::vector<std::string_view> sites_, cities_;  // the run's, distinct
};

// The summaries of the partition's sessions that `selection` keeps, in name order.
SessionSummaries read_session_summaries(Connection& c, std::int64_t partition,
                                        const SessionSelection& selection);

// ResidualStore::list_session_summaries_by_id: a range of the summaries' primary key and one
// lookup per listed id, so that the read costs the rows it returns.
NumberedSessionSummaries read_session_summaries_by_id(Connection& c, std::int64_t partition,
                                                      const TimeRange& range, std::uint64_t after,
                                                      std::span<const std::uint64_t> ids);

}  // namespace clearcert::calibration::sqlite
