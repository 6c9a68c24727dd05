#include "validation.hpp"

#include <algorithm>
#include <cmath>
#include <string_view>

#include "clearcert/error.hpp"
#include "clearcert/risk.hpp"

namespace clearcert::calibration {
namespace {

constexpr std::size_t kMaxIdLength = 128;

// Printable ASCII without spaces: ids travel in CSV, logs and the session-set encoding.
bool is_id(std::string_view s) {
  return !s.empty() && s.size() <= kMaxIdLength &&
         std::all_of(s.begin(), s.end(), [](char c) { return c > ' ' && c < 127; });
}

bool is_tag(std::string_view s) {
  return s.size() <= kMaxIdLength &&
         std::all_of(s.begin(), s.end(), [](char c) { return c >= ' ' && c < 127; });
}

void validate_id(const std::string& value, const std::string& field) {
  require(!value.empty(), field, "must not be empty");
  require(is_id(value), field, "must be at most 128 printable ASCII characters without spaces");
}

// Every check of validate_record but the statistic's, without naming a field: the common case
// costs no string (a field name per check was 9 strings and about 6 allocations per record).
bool plainly_valid(const ResidualRecord& r) {
  return is_id(r.fingerprint) && is_id(r.vehicle) && is_id(r.session) &&
         std::isfinite(r.plan_time_margin) && std::isfinite(r.realized_certified_margin) &&
         std::isfinite(r.realized_distance) && std::isfinite(r.plan_time) && is_tag(r.site) &&
         is_tag(r.city);
}

}  // namespace

void validate_fingerprint(const std::string& fingerprint, const std::string& field) {
  validate_id(fingerprint, field);
}

std::string canonical_statistic(const std::string& name, const std::string& field) {
  try {
    return statistic_name(parse_statistic(name));
  } catch (const InvalidArgument& e) {
    throw InvalidArgument(field, e.reason());
  }
}

void validate_record(ResidualRecord& r, std::size_t index, StatisticNames& names) {
  if (plainly_valid(r)) {
    if (const auto known = names.find(r.statistic); known != names.end()) {
      if (r.statistic != known->second) r.statistic = known->second;
      return;
    }
  }
  // Something to refuse, or a statistic seen first: the checks again, with field names.
  const std::string at = "records[" + std::to_string(index) + "].";
  validate_fingerprint(r.fingerprint, at + "fingerprint");
  auto known = names.find(r.statistic);
  if (known == names.end()) {
    known = names.emplace(r.statistic, canonical_statistic(r.statistic, at + "statistic")).first;
  }
  r.statistic = known->second;
  validate_id(r.vehicle, at + "vehicle");
  validate_id(r.session, at + "session");
  require_finite(r.plan_time_margin, at + "plan_time_margin");
  require_finite(r.realized_certified_margin, at + "realized_certified_margin");
  require_finite(r.realized_distance, at + "realized_distance");
  require_finite(r.plan_time, at + "plan_time");
  require(is_tag(r.site), at + "site", "must be at most 128 printable ASCII characters");
  require(is_tag(r.city), at + "city", "must be at most 128 printable ASCII characters");
}

void validate_etas(std::span<const double> etas, const std::string& field) {
  require(!etas.empty(), field, "must name at least one eta");
  for (std::size_t i = 0; i < etas.size(); ++i) {
    const std::string at = field + "[" + std::to_string(i) + "]";
    require(std::isfinite(etas[i]) && etas[i] > 0 && etas[i] < 1, at, "must be in (0, 1)");
    require(std::find(etas.begin(), etas.begin() + static_cast<std::ptrdiff_t>(i), etas[i]) ==
                etas.begin() + static_cast<std::ptrdiff_t>(i),
            at, "repeats an earlier eta");
  }
}

void validate_selection(const SessionSelection& selection, const std::string& field) {
  if (const auto* list = std::get_if<SessionList>(&selection)) {
    require(!list->sessions.empty(), field + ".sessions", "must not be empty");
    for (std::size_t i = 0; i < list->sessions.size(); ++i) {
      validate_id(list->sessions[i], field + ".sessions[" + std::to_string(i) + "]");
    }
  } else if (const auto* tag = std::get_if<TagSelection>(&selection)) {
    require(tag->key == "site" || tag->key == "city", field + ".tag.key",
            "must be \"site\" or \"city\"");
    require(is_tag(tag->value), field + ".tag.value",
            "must be at most 128 printable ASCII characters");
  } else if (const auto* range = std::get_if<TimeRange>(&selection)) {
    require_finite(range->start, field + ".time_range.start");
    require_finite(range->end, field + ".time_range.end");
    require(range->start < range->end, field + ".time_range.end", "must be after start");
  }
}

void validate_alias(const std::string& alias, const std::string& field, bool allow_latest) {
  require(!alias.empty(), field, "must not be empty");
  const bool ok = alias.size() <= 64 && alias[0] >= 'a' && alias[0] <= 'z' &&
                  std::all_of(alias.begin(), alias.end(), [](char c) {
                    return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
                  });
  require(ok, field, "must match [a-z][a-z0-9_-]* (at most 64 characters)");
  require(allow_latest || alias != "latest", field,
          "\"latest\" is reserved: it always names the newest version");
}

std::string describe(const SessionSelection& selection) {
  if (const auto* list = std::get_if<SessionList>(&selection)) {
    return "sessions(" + std::to_string(list->sessions.size()) + ")";
  }
  if (const auto* tag = std::get_if<TagSelection>(&selection)) return tag->key + "=" + tag->value;
  if (const auto* range = std::get_if<TimeRange>(&selection)) {
    return "plan_time in [" + std::to_string(range->start) + ", " + std::to_string(range->end) +
           ")";
  }
  return "all";
}

}  // namespace clearcert::calibration
