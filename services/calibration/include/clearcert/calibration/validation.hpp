// What the calibration service accepts. The service checks every request with these before
// anything is stored; a client may check its input with them before anything is sent. Each
// function throws clearcert::InvalidArgument naming the field (with the record index, e.g.
// "records[3].plan_time_margin") and returns the canonical form where there is one.
#pragma once

#include <map>
#include <span>
#include <string>
#include <vector>

#include "clearcert/calibration/types.hpp"

namespace clearcert::calibration {

// Non-empty, at most 128 printable ASCII characters without spaces.
void validate_fingerprint(const std::string& fingerprint, const std::string& field);
// A statistic_name() (e.g. "cvar0.3"); returns the canonical name ("cvar0.30").
std::string canonical_statistic(const std::string& name, const std::string& field);
// Canonical names of the statistic names seen so far (parse each distinct name once).
using StatisticNames = std::map<std::string, std::string, std::less<>>;
// Every field of the record; canonicalizes its statistic in place.
void validate_record(ResidualRecord& record, std::size_t index, StatisticNames& names);
// Non-empty, each in (0, 1), no repeats.
void validate_etas(std::span<const double> etas, const std::string& field);
// Non-empty explicit lists of valid session ids, tag keys "site"/"city", finite ranges.
void validate_selection(const SessionSelection& selection, const std::string& field);
// [a-z][a-z0-9_-]*, at most 64 characters; "latest" only when allowed (watching).
void validate_alias(const std::string& alias, const std::string& field, bool allow_latest);
// Human-readable description stored with a version ("all", "sessions(3)", "site=DR_USA", ...).
std::string describe(const SessionSelection& selection);

}  // namespace clearcert::calibration
