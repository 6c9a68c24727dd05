// The PostgreSQL store's per-session summaries (store.hpp, SessionSummary): the tables and
// their back-fill (migration 2), the tags' move onto the summary row (migration 6), and their
// reads. Their upkeep is part of the ingest (residual_windows.hpp): only the windows a batch
// actually stores are added, so a re-sent window changes nothing and a failed batch rolls its
// additions back with its rows.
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

// Migration 6: a session's tags move from session_tags onto its summary row, as the sorted
// distinct arrays `sites` and `cities`, so that a new session is one row, not three.
const std::vector<std::string_view>& session_tag_array_migration();

// The summaries of the sessions `selection` keeps, in byte order of their names.
SessionSummaries read_session_summaries(Connection& c, const std::string& fingerprint,
                                        const std::string& statistic,
                                        const SessionSelection& selection);

// ResidualStore::list_session_summaries_by_id: by the summaries' id (an identity column), so
// that the read costs the rows it returns.
NumberedSessionSummaries read_session_summaries_by_id(Connection& c, const std::string& fingerprint,
                                                      const std::string& statistic,
                                                      const TimeRange& range, std::uint64_t after,
                                                      std::span<const std::uint64_t> ids);

}  // namespace clearcert::calibration::postgres
