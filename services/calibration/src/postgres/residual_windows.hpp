// The PostgreSQL store's raw windows keyed by integers (migration 4), and the batch ingest over
// them. A session's summary row (session_summaries) carries its integer id, its day and its
// retirement; `residual_windows` is keyed by (session_id, window_index, day), partitioned by
// day, and the view `residuals` shows the rows with their names, as before the migration.
//
// One batch, in the caller's transaction, at most five statements whatever its size:
//   1. the batch's sessions that are new get their summary row, final values and tags
//      included (migration 6), with today's day (INSERT ... RETURNING id): a new session's
//      windows are all stored, so its summary is known before they go in;
//   2. the others are read with their rows locked in key order (FOR NO KEY UPDATE);
//   3. of their windows at or below the highest one stored (session_summaries.last_window),
//      those already stored are looked up by key (first write wins); windows mostly arrive
//      in order, so a batch usually has none to look up;
//   4. the windows to store go in by one COPY (binary), with no ON CONFLICT: every session of
//      the batch is held by this transaction from 1./2. to the commit (a new row blocks a
//      concurrent insert of the same key until the commit; the lock blocks other batches and
//      retirement), so no other transaction can add a window of these sessions meanwhile;
//   5. the existing sessions' summaries take the new windows and any new tag.
// Step 1 runs only when some session may be new, 2 and 3 only when some session is not new, 5
// only when a window of such a session was stored.
//
// Which sessions are new is learnt one of two ways (SessionLookup). By the replica's hint
// (known_sessions.hpp): the sessions it does not know are taken as new and made by a plain
// INSERT, and only the others are locked, so a batch of a session in progress skips step 1.
// When the hint is wrong, the INSERT fails on the unique key or the lock finds fewer rows, and
// append_windows throws HintMissed: the caller rolls back and runs the batch again, checked:
// every session goes to INSERT ... ON CONFLICT DO NOTHING, whose speculative insertion costs
// the server about a quarter of that statement (docs/benchmarks.md, "New sessions by a hint"),
// and those it did not make are locked.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "clearcert/calibration/store.hpp"
#include "clearcert/calibration/types.hpp"
#include "postgres/connection.hpp"
#include "postgres/known_sessions.hpp"

namespace clearcert::calibration::postgres {

// Migration 4: session ids on session_summaries, residual_windows keyed by them (the rows of
// `residuals` moved over, partition by partition), the `residuals` view.
const std::vector<std::string_view>& residual_window_migration();

enum class SessionLookup {
  kByHint,   // new are the sessions `known` does not know; may throw HintMissed
  kChecked,  // any session may be stored
};

// The hint was wrong for this batch: the caller's transaction is to be rolled back, and the
// batch run again with SessionLookup::kChecked. The batch's sessions are forgotten by the hint.
class HintMissed : public StoreError {
 public:
  using StoreError::StoreError;
};

// Stores `records` (rows received at `now`; new sessions belong to `today`, whose partition
// must exist) and upkeeps the summaries and tags, inside the caller's transaction. The last
// statement, the summaries' UPDATE, is deferred: it runs with the caller's COMMIT. The batch's
// sessions are added to `known` before that commit, whatever `lookup` is.
SubmitResult append_windows(Connection& c, std::span<const ResidualRecord> records,
                            std::int64_t today, std::int64_t now, KnownSessions& known,
                            SessionLookup lookup);

}  // namespace clearcert::calibration::postgres
