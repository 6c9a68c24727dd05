#include "clearcert/calibration/residuals_csv.hpp"

#include <charconv>
#include <map>
#include <optional>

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
  require(ec == std::errc() && ptr == cell.data() + cell.size(), field,
          "not a number: \"" + cell + "\"");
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
  std::map<std::string, std::size_t> column;
  const std::vector<std::string> header = split(line);
  for (std::size_t i = 0; i < header.size(); ++i) column.emplace(header[i], i);
  auto required = [&](const char* name) {
    const auto it = column.find(name);
    require(it != column.end(), "line 1", std::string("missing column \"") + name + "\"");
    return it->second;
  };
  auto optional = [&](const char* name) -> std::optional<std::size_t> {
    const auto it = column.find(name);
    if (it == column.end()) return std::nullopt;
    return it->second;
  };
  const std::size_t fingerprint = required("fingerprint"), statistic = required("statistic"),
                    session = required("session"), window = required("window"),
                    m_hat = required("m_hat"), realized_hc = required("realized_hc"),
                    d_star = required("d_star");
  const auto site = optional("site"), city = optional("city"), vehicle = optional("vehicle"),
             plan_time = optional("plan_time"), split_column = optional("split");

  ResidualsCsv out;
  for (std::size_t number = 2; std::getline(in, line); ++number) {
    if (line.empty() || line == "\r") continue;
    const std::vector<std::string> cells = split(line);
    const std::string at = "line " + std::to_string(number) + ".";
    require(cells.size() == header.size(), at.substr(0, at.size() - 1),
            "has " + std::to_string(cells.size()) + " cells, the header " +
                std::to_string(header.size()));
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
  }
  return out;
}

}  // namespace clearcert::calibration
