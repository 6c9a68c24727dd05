// The PostgreSQL store's coverage-monitor records (store.hpp, MonitorRecord): the tables
// (migration 5) and their reads and compare-and-set writes, inside the caller's transaction.
// Two replicas saving the same revision: the second UPDATE waits for the first's row lock,
// re-reads the row (READ COMMITTED) and matches nothing, so exactly one pass is applied.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "clearcert/calibration/store.hpp"
#include "postgres/connection.hpp"

namespace clearcert::calibration::postgres {

const std::vector<std::string_view>& monitor_migration();

std::optional<MonitorRecord> load_monitor(Connection& c, const std::string& fingerprint,
                                          const std::string& alias, std::uint64_t version,
                                          bool with_units);

bool save_monitor(Connection& c, const MonitorRecord& record,
                  std::span<const MonitorUnit> new_units, std::int64_t now_unix_ms);

std::vector<std::pair<std::string, std::uint64_t>> alias_targets(Connection& c,
                                                                 const std::string& alias);

}  // namespace clearcert::calibration::postgres
