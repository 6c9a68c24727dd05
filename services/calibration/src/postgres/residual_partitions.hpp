// The PostgreSQL store's raw windows in day partitions, for retention (docs/calibration-service.md,
// "Retention"; migration 3). `residuals` is partitioned by range on `day`: the UTC day (days
// since the epoch) the window's session was first stored on, kept in its summary row
// (session_summaries.first_day) and never moved, so a session's windows all sit in one
// partition and the primary key (which must hold the day) still makes a window unique.
// Retiring a day marks its sessions retired in session_summaries and drops its partition.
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
// that race for it do not fail). Run in a transaction of its own: it locks `residuals`.
void ensure_partition(Connection& c, std::int64_t day);

// Inside the ingest transaction, before the windows go in: gives every new session of the
// batch the day `today` (a summary row with no windows yet, which the INSERT of its windows
// fills), then reads each batch session's day and whether it is retired, locking the summary
// rows in key order, so that retirement waits for this batch (or this batch for it). The lock
// is the one the summaries' upsert takes anyway (FOR NO KEY UPDATE): a weaker one taken first
// would let two batches of one session share it and deadlock upgrading it. Returns, per
// record, its session's day, or -1 when the session is retired (its windows are not stored).
std::vector<std::int64_t> session_days(Connection& c, std::span<const ResidualRecord> records,
                                       std::int64_t today);

// Retires every session of a day before `first_kept_day` and drops those days' partitions, in
// one transaction of the caller's.
RetireResult retire_days_before(Connection& c, std::int64_t first_kept_day);

}  // namespace clearcert::calibration::postgres
