#include "clearcert/calibration/validation.hpp"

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

constexpr std::string_view kIdReason =
    "must be at most 128 printable ASCII characters without spaces";
constexpr std::string_view kTagReason = "must be at most 128 printable ASCII characters";

// One check of a record's field: the field's name is made into a string only when it fails, so
// a valid record costs no allocation (naming every field was about 6 allocations a record).
struct FieldCheck {
  bool ok;
  std::string_view field;
  std::string_view reason;
};

FieldCheck id_check(const std::string& value, std::string_view field) {
  return {is_id(value), field, value.empty() ? "must not be empty" : kIdReason};
}

FieldCheck finite_check(double value, std::string_view field) {
  return {std::isfinite(value), field, "must be finite"};
}

void validate_id(const std::string& value, const std::string& field) {
  const FieldCheck c = id_check(value, field);
  require(c.ok, field, c.reason);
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
  const auto field_name = [&](std::string_view field) {
    return "records[" + std::to_string(index) + "]." + std::string(field);
  };
  const auto check = [&](const FieldCheck& c) {
    if (!c.ok) throw InvalidArgument(field_name(c.field), std::string(c.reason));
  };
  check(id_check(r.fingerprint, "fingerprint"));
  auto known = names.find(r.statistic);
  if (known == names.end()) {  // a batch has one or a few statistics: each is parsed once
    known =
        names.emplace(r.statistic, canonical_statistic(r.statistic, field_name("statistic"))).first;
  }
  if (r.statistic != known->second) r.statistic = known->second;
  for (const FieldCheck& c :
       {id_check(r.vehicle, "vehicle"), id_check(r.session, "session"),
        finite_check(r.plan_time_margin, "plan_time_margin"),
        finite_check(r.realized_certified_margin, "realized_certified_margin"),
        finite_check(r.realized_distance, "realized_distance"),
        finite_check(r.plan_time, "plan_time"), FieldCheck{is_tag(r.site), "site", kTagReason},
        FieldCheck{is_tag(r.city), "city", kTagReason}}) {
    check(c);
  }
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
