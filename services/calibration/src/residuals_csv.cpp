#include "clearcert/calibration/residuals_csv.hpp"

#include <charconv>
#include <cmath>
#include <map>
#include <optional>
#include <set>

#include "clearcert/calibration/validation.hpp"
#include "clearcert/error.hpp"

namespace clearcert::calibration {
namespace {

// Plain comma separation: the replay writes no quoted fields (ids have no commas).
std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    out.push_back(line.substr(start, comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (!out.empty() && !out.back().empty() && out.back().back() == '\r') out.back().pop_back();
  return out;
}

double to_double(const std::string& cell, const std::string& field) {
  double v = 0;
  const auto [ptr, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), v);
  const bool whole = ptr == cell.data() + cell.size();
  require(!(ec == std::errc::result_out_of_range && whole), field,
          "out of the range of a double: \"" + cell + "\"");
  require(ec == std::errc() && whole, field, "not a number: \"" + cell + "\"");
  return v;
}

std::uint32_t to_window(const std::string& cell, const std::string& field) {
  std::uint32_t v = 0;
  const auto [ptr, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), v);
  require(ec == std::errc() && ptr == cell.data() + cell.size(), field,
          "not a window index: \"" + cell + "\"");
  return v;
}

}  // namespace

ResidualsCsv read_residuals_csv(std::istream& in, const CsvDefaults& defaults) {
  std::string line;
  require(static_cast<bool>(std::getline(in, line)), "line 1", "missing header");
  // A spreadsheet's UTF-8 byte order mark would make the first column's name unknown.
  if (line.starts_with("\xEF\xBB\xBF")) line.erase(0, 3);
  std::map<std::string, std::size_t> column;
  std::set<std::string> repeated;
  const std::vector<std::string> header = split(line);
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (!column.emplace(header[i], i).second) repeated.insert(header[i]);
  }
  // A column that is read must be there once; others (ignored) may repeat, empty ones too.
  auto optional = [&](const char* name) -> std::optional<std::size_t> {
    const auto it = column.find(name);
    if (it == column.end()) return std::nullopt;
    require(repeated.count(name) == 0, "line 1", "column \"" + it->first + "\" appears twice");
    return it->second;
  };
  auto required = [&](const char* name) {
    const std::optional<std::size_t> at = optional(name);
    require(at.has_value(), "line 1", std::string("missing column \"") + name + "\"");
    return *at;
  };
  const std::size_t fingerprint = required("fingerprint"), statistic = required("statistic"),
                    session = required("session"), window = required("window"),
                    m_hat = required("m_hat"), realized_hc = required("realized_hc"),
                    d_star = required("d_star");
  const auto site = optional("site"), city = optional("city"), vehicle = optional("vehicle"),
             plan_time = optional("plan_time"), split_column = optional("split");

  ResidualsCsv out;
  out.has_vehicle = vehicle.has_value();
  out.has_city = city.has_value();
  out.has_split = split_column.has_value();
  for (std::size_t number = 2; std::getline(in, line); ++number) {
    if (line.empty() || line == "\r") continue;
    const std::vector<std::string> cells = split(line);
    const std::string at = "line " + std::to_string(number) + ".";
    require(cells.size() == header.size(), at.substr(0, at.size() - 1),
            "has " + std::to_string(cells.size()) + " cells, the header " +
                std::to_string(header.size()));
    for (std::size_t i = 0; i < cells.size(); ++i) {
      require(cells[i].find('"') == std::string::npos, at + header[i],
              "has a quote: cells are plain comma-separated text (the replay writes no quotes)");
    }
    ResidualRecord r;
    r.fingerprint = cells[fingerprint];
    r.statistic = cells[statistic];
    r.session = cells[session];
    r.window = to_window(cells[window], at + "window");
    r.plan_time_margin = to_double(cells[m_hat], at + "m_hat");
    r.realized_certified_margin = to_double(cells[realized_hc], at + "realized_hc");
    r.realized_distance = to_double(cells[d_star], at + "d_star");
    r.plan_time = plan_time ? to_double(cells[*plan_time], at + "plan_time") : 0.0;
    r.site = site ? cells[*site] : "";
    r.city = city ? cells[*city] : defaults.city;
    r.vehicle = vehicle ? cells[*vehicle] : defaults.vehicle;
    out.records.push_back(std::move(r));
    out.splits.push_back(split_column ? cells[*split_column] : "");
    out.lines.push_back(number);
  }
  return out;
}

std::size_t erase_non_finite(ResidualsCsv& csv) {
  std::size_t kept = 0;
  for (std::size_t i = 0; i < csv.records.size(); ++i) {
    const ResidualRecord& r = csv.records[i];
    if (!std::isfinite(r.plan_time_margin) || !std::isfinite(r.realized_certified_margin) ||
        !std::isfinite(r.realized_distance)) {
      continue;
    }
    if (kept != i) {  // a self-move would empty the record's strings
      csv.records[kept] = std::move(csv.records[i]);
      csv.splits[kept] = std::move(csv.splits[i]);
      csv.lines[kept] = csv.lines[i];
    }
    ++kept;
  }
  const std::size_t erased = csv.records.size() - kept;
  csv.records.resize(kept);
  csv.splits.resize(kept);
  csv.lines.resize(kept);
  return erased;
}

void validate_for_submit(ResidualsCsv& csv) {
  require(!csv.records.empty(), "residuals", "the file holds no record");
  // The record's field as the file names it.
  static const std::map<std::string, std::string, std::less<>> kColumn = {
      {"plan_time_margin", "m_hat"},
      {"realized_certified_margin", "realized_hc"},
      {"realized_distance", "d_star"}};
  StatisticNames names;
  for (std::size_t i = 0; i < csv.records.size(); ++i) {
    try {
      validate_record(csv.records[i], i, names);
    } catch (const InvalidArgument& e) {
      std::string field = e.field().substr(e.field().find('.') + 1);  // after "records[i]."
      if (const auto it = kColumn.find(field); it != kColumn.end()) field = it->second;
      if ((field == "vehicle" && !csv.has_vehicle) || (field == "city" && !csv.has_city)) {
        throw InvalidArgument(
            field, e.reason() + " (the default for a file without a " + field + " column)");
      }
      throw InvalidArgument("line " + std::to_string(csv.lines[i]) + "." + field, e.reason());
    }
  }
}

}  // namespace clearcert::calibration
