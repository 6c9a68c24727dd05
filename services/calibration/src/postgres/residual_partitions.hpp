// The PostgreSQL store's raw windows in day partitions, for retention (docs/calibration-service.md,
// "Retention"; migration 3, and 4 for the table's name). `residual_windows` (migration 3:
// `residuals`) is partitioned by range on `day`: the UTC day (days since the epoch) the
// window's session was first stored on, kept in its summary row (session_summaries.first_day)
// and never moved, so a session's windows all sit in one partition and the primary key (which
// must hold the day) still makes a window unique. Retiring a day marks its sessions retired in
// session_summaries and drops its partition.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "clearcert/calibration/store.hpp"
#include "clearcert/calibration/types.hpp"
#include "postgres/connection.hpp"

namespace clearcert::calibration::postgres {

// Migration 3: session days and retirement in session_summaries, residuals partitioned by day
// (the existing rows moved into one partition per day of their sessions).
const std::vector<std::string_view>& residual_partition_migration();

// Creates the partition of `day` when it does not exist (under an advisory lock, so servers
// that race for it do not fail). Run in a transaction of its own: it locks the parent table.
void ensure_partition(Connection& c, std::int64_t day);

// Retires every session of a day before `first_kept_day` and drops those days' partitions, in
// one transaction of the caller's.
RetireResult retire_days_before(Connection& c, std::int64_t first_kept_day);

}  // namespace clearcert::calibration::postgres
