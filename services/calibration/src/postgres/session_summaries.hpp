// The PostgreSQL store's per-session summaries (store.hpp, SessionSummary): the tables and
// their back-fill (migration 2), their upkeep in the transaction of append_residuals, and
// their reads. Only the windows the INSERT reported back (RETURNING: those it actually
// inserted, not the conflicting ones) are added, so a re-sent window changes nothing and a
// failed batch rolls its additions back with its rows.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "clearcert/calibration/store.hpp"
#include "clearcert/calibration/types.hpp"
#include "postgres/connection.hpp"

namespace clearcert::calibration::postgres {

// Creates session_summaries and session_tags and fills them from residuals.
const std::vector<std::string_view>& session_summary_migration();
// The fill part of it: over every fingerprint, or (only_listed_fingerprints) over those in the
// statements' parameter $1 (text[]), for a copy that brings residuals in without append_residuals.
const std::vector<std::string>& session_summary_fill(bool only_listed_fingerprints);

// What the residual INSERT must return for add_session_summaries, in this order.
inline constexpr std::string_view kInsertedKeys =
    " RETURNING fingerprint, statistic, session, window_index";

// Adds the windows of `records` that `inserted` (the INSERT's RETURNING rows) names to their
// sessions' summaries and tags: two statements, rows in key order, inside the caller's
// transaction.
void add_session_summaries(Connection& c, std::span<const ResidualRecord> records,
                           const Result& inserted);

// The summaries of the sessions `selection` keeps, in byte order of their names.
SessionSummaries read_session_summaries(Connection& c, const std::string& fingerprint,
                                        const std::string& statistic,
                                        const SessionSelection& selection);

}  // namespace clearcert::calibration::postgres
