#include "monitor_state.hpp"

#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <utility>

#include "clearcert/calibration/store.hpp"
#include "clearcert/error.hpp"

namespace clearcert::calibration {
namespace {

using nlohmann::json;

// Doubles as C99 hexadecimal floats: exact, and infinities (q̂ = +∞) included.
std::string hex(double x) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%a", x);
  return buffer;
}

double unhex(const std::string& text, const std::string& source) {
  char* end = nullptr;
  const double x = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size()) {
    throw StoreError(source + ": monitor state holds \"" + text + "\", not a number");
  }
  return x;
}

}  // namespace

std::string encode_monitor_state(const MonitorState& s) {
  json etas = json::array();
  for (const MonitorEtaCounts& e : s.etas) {
    json eta = {{"eta", hex(e.eta)},
                {"q_hat", hex(e.q_hat)},
                {"covered_units", e.covered_units},
                {"certified_windows", e.certified.successes},
                {"falsely_certified_units", e.falsely_certified_units}};
    if (s.session_sums) {
      eta["certified_squared"] = e.certified.successes_squared;
      eta["certified_by_windows"] = e.certified.successes_windows;
      eta["windows_squared"] = e.certified.windows_squared;
    }
    etas.push_back(std::move(eta));
  }
  json shares = json::array();
  for (double share : s.capital.shares) shares.push_back(hex(share));
  const json out = {{"format", 1},
                    {"statistic", s.statistic},
                    {"frozen_at_unix_ms", s.frozen_at_unix_ms},
                    {"calibration_units", s.calibration_units},
                    {"delta", hex(s.delta)},
                    {"jump_rate", hex(s.jump_rate)},
                    {"rho", hex(s.rho)},
                    {"units", s.units},
                    {"windows", s.windows},
                    {"etas", etas},
                    {"log_value", hex(s.capital.log_value)},
                    {"shares", shares},
                    {"max_log_value", hex(s.max_log_value)},
                    {"alarm", s.alarm},
                    {"alarm_unit", s.alarm_unit},
                    {"alarm_session", s.alarm_session},
                    {"alarm_at_unix_ms", s.alarm_at_unix_ms},
                    {"canary_version", s.canary_version}};
  return out.dump();
}

MonitorState decode_monitor_state(const std::string& text, const std::string& source) {
  try {
    const json in = json::parse(text);
    if (in.at("format").get<int>() != 1) {
      throw StoreError(source + ": monitor state format " + in.at("format").dump() +
                       " is not one this build reads");
    }
    auto real = [&](const json& j) { return unhex(j.get<std::string>(), source); };
    MonitorState s;
    s.statistic = in.at("statistic").get<std::string>();
    s.frozen_at_unix_ms = in.at("frozen_at_unix_ms").get<std::int64_t>();
    s.calibration_units = in.at("calibration_units").get<std::uint64_t>();
    s.delta = real(in.at("delta"));
    s.jump_rate = real(in.at("jump_rate"));
    s.rho = real(in.at("rho"));
    s.units = in.at("units").get<std::uint64_t>();
    s.windows = in.at("windows").get<std::uint64_t>();
    for (const json& e : in.at("etas")) {
      MonitorEtaCounts counts;
      counts.eta = real(e.at("eta"));
      counts.q_hat = real(e.at("q_hat"));
      counts.covered_units = e.at("covered_units").get<std::uint64_t>();
      counts.certified.sessions = s.units;
      counts.certified.windows = s.windows;
      counts.certified.successes = e.at("certified_windows").get<std::uint64_t>();
      counts.falsely_certified_units = e.at("falsely_certified_units").get<std::uint64_t>();
      // Absent in a state of a build before the sums (docs/calibration-service.md).
      if (e.contains("certified_squared")) {
        counts.certified.successes_squared = e.at("certified_squared").get<std::uint64_t>();
        counts.certified.successes_windows = e.at("certified_by_windows").get<std::uint64_t>();
        counts.certified.windows_squared = e.at("windows_squared").get<std::uint64_t>();
        try {
          linearized_window_rate(counts.certified);  // sums that sessions can give
        } catch (const InvalidArgument& bad) {
          throw StoreError(
              source + ": monitor state's certificate-rate sums are not sessions': " + bad.what());
        }
      } else {
        s.session_sums = false;
      }
      s.etas.push_back(counts);
    }
    s.capital.log_value = real(in.at("log_value"));
    const json& shares = in.at("shares");
    if (shares.size() != s.capital.shares.size()) {
      throw StoreError(source + ": monitor state has " + std::to_string(shares.size()) +
                       " betting shares, this build bets with " +
                       std::to_string(s.capital.shares.size()));
    }
    for (std::size_t k = 0; k < shares.size(); ++k) s.capital.shares[k] = real(shares[k]);
    s.max_log_value = real(in.at("max_log_value"));
    s.alarm = in.at("alarm").get<bool>();
    s.alarm_unit = in.at("alarm_unit").get<std::uint64_t>();
    s.alarm_session = in.at("alarm_session").get<std::string>();
    s.alarm_at_unix_ms = in.at("alarm_at_unix_ms").get<std::int64_t>();
    s.canary_version = in.at("canary_version").get<std::uint64_t>();
    return s;
  } catch (const json::exception& e) {
    throw StoreError(source + ": unreadable monitor state: " + e.what());
  }
}

std::string encode_scores(const std::vector<double>& scores) {
  std::string out;
  for (double s : scores) out.append(out.empty() ? "" : " ").append(hex(s));
  return out;
}

std::vector<double> decode_scores(const std::string& text, const std::string& source) {
  std::vector<double> out;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find(' ', start);
    if (end == std::string::npos) end = text.size();
    out.push_back(unhex(text.substr(start, end - start), source));
    start = end + 1;
  }
  return out;
}

}  // namespace clearcert::calibration
