#include "report_common.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

#include "clearcert/error.hpp"
#include "format.hpp"

namespace clearcert::replay {

ordered_json data_source_json(const DataSource& data) {
  ordered_json j = {{"source", data.source}};
  if (data.simulated()) {
    j["sumo_version"] = data.sumo_version;
    j["seed"] = data.seed ? ordered_json(*data.seed) : ordered_json();
  }
  return j;
}

ordered_json number(double v) { return std::isfinite(v) ? ordered_json(v) : ordered_json(nullptr); }

ordered_json interval_json(const Proportion& p, const RateInterval& interval) {
  ordered_json j = {{"interval", interval_name(interval.kind)}};
  if (interval.kind != IntervalKind::kWilson) j["sessions"] = interval.sessions;
  if (interval.kind == IntervalKind::kSessionBootstrap) j["resamples"] = interval.resamples;
  j["ci95"] = {p.lower, p.upper};
  return j;
}

ordered_json proportion(const Proportion& p, const RateInterval& interval) {
  ordered_json j = {{"value", p.value}, {"successes", p.successes}, {"trials", p.trials}};
  j.update(interval_json(p, interval));
  return j;
}

ordered_json table_json(const std::vector<TableRow>& rows) {
  ordered_json out = ordered_json::array();
  for (const auto& r : rows) {
    const ordered_json cert_rate = proportion(r.metrics.certificate_rate, r.cert_rate_interval);
    out.push_back({{"statistic", r.statistic},
                   {"eta", r.eta},
                   {"q_hat", number(r.q_hat)},
                   {"q_hat_infinite", std::isinf(r.q_hat)},
                   // ≥ 1 − η, or below it by no more than its sampling error (Wilson 95 %).
                   {"coverage_at_target", r.metrics.coverage.value >= 1.0 - r.eta},
                   {"coverage_within_sampling_error", r.metrics.coverage.upper >= 1.0 - r.eta},
                   {"coverage", r.metrics.coverage.value},
                   {"cert_rate", r.metrics.certificate_rate.value},
                   {"unit_fc", r.metrics.false_certification.value},
                   {"n_calibration", r.n_calibration},
                   {"n_test", r.n_test},
                   {"test_windows", r.test_windows},
                   {"coverage_detail", proportion(r.metrics.coverage)},
                   {"cert_rate_detail", cert_rate},
                   {"unit_fc_detail", proportion(r.metrics.false_certification)}});
  }
  return out;
}

namespace {

// Removes a directory tree on scope exit unless released.
struct TreeGuard {
  std::filesystem::path path;
  ~TreeGuard() {
    std::error_code ec;
    if (!path.empty()) std::filesystem::remove_all(path, ec);
  }
};

std::string cannot(const char* what, const std::filesystem::path& path, const std::string& why) {
  return std::string("cannot ") + what + " " + path.string() + ": " + why;
}

// The deepest part of `path` that exists (`path` itself when it does).
std::filesystem::path existing_ancestor(std::filesystem::path path) {
  std::error_code ec;
  while (!std::filesystem::exists(path, ec) && path.has_relative_path()) path = path.parent_path();
  return path;
}

bool inside(const std::filesystem::path& path, const std::filesystem::path& dir) {
  const auto [d, p] = std::mismatch(dir.begin(), dir.end(), path.begin(), path.end());
  return d == dir.end();
}

// Absolute, without "." and "..", without a trailing separator; symbolic links resolved where
// the path exists.
std::filesystem::path normal(const std::filesystem::path& path) {
  std::error_code ec;
  auto out = std::filesystem::weakly_canonical(std::filesystem::absolute(path), ec);
  if (ec) out = std::filesystem::absolute(path).lexically_normal();
  if (!out.has_filename() && out.has_relative_path()) out = out.parent_path();
  return out;
}

}  // namespace

void check_output_dir(const std::filesystem::path& out_dir, const std::filesystem::path& data_dir) {
  require(!out_dir.empty(), "--out", "must name a directory");
  const auto out = normal(out_dir);
  const auto data = normal(data_dir);
  require(!inside(out, data), "--out",
          out_dir.string() + " lies inside --data " + data_dir.string() +
              ": the next run would read its outputs as track files");
  const auto ancestor = existing_ancestor(out);
  std::error_code ec;
  if (ancestor == out) {
    require(std::filesystem::is_directory(out, ec), "--out",
            out_dir.string() + " exists and is not a directory");
  } else {
    require(std::filesystem::is_directory(ancestor, ec), "--out",
            cannot("create directory", out_dir, ancestor.string() + " is not a directory"));
  }
  require(::access(ancestor.c_str(), W_OK | X_OK) == 0, "--out",
          cannot(ancestor == out ? "write to" : "create directory", out_dir,
                 std::string("no permission to write in ") + ancestor.string()));
}

void write_output_set(const std::filesystem::path& out_dir, const std::vector<OutputFile>& files,
                      const std::function<bool(const std::string&)>& is_stale) {
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  require(!ec && std::filesystem::is_directory(out_dir), "--out",
          cannot("create directory", out_dir, ec ? ec.message() : "not a directory"));
  // One staging directory per output directory: a run killed while writing leaves it behind,
  // and the next run removes it here.
  const auto staging = out_dir / ".clearcert-staging";
  std::filesystem::remove_all(staging, ec);
  TreeGuard guard{staging};
  std::filesystem::create_directory(staging, ec);
  require(!ec, "--out", cannot("create directory", staging, ec.message()));
  for (const OutputFile& f : files) {
    std::ofstream out(staging / f.name, std::ios::binary | std::ios::trunc);
    out << f.content;
    out.close();
    require(!out.fail(), "--out", cannot("write", out_dir / f.name, std::strerror(errno)));
  }
  // A name taken by something that is not a file would fail its rename after others were done.
  for (const OutputFile& f : files) {
    const auto target = out_dir / f.name;
    require(!std::filesystem::exists(target, ec) || std::filesystem::is_regular_file(target, ec),
            "--out", cannot("write", target, "it exists and is not a file"));
  }
  std::set<std::string> names;
  for (const OutputFile& f : files) names.insert(f.name);
  for (const auto& entry : std::filesystem::directory_iterator(out_dir)) {
    const std::string name = entry.path().filename().string();
    if (is_stale && entry.is_regular_file() && is_stale(name) && !names.count(name)) {
      std::filesystem::remove(entry.path());
    }
  }
  for (const OutputFile& f : files) {
    std::filesystem::rename(staging / f.name, out_dir / f.name, ec);
    require(!ec, "--out", cannot("write", out_dir / f.name, ec.message()));
  }
}

ordered_json repeated_splits_json(std::span<const RepeatedSplits> rows) {
  ordered_json rep = ordered_json::array();
  for (const auto& s : rows) {
    rep.push_back({{"statistic", s.statistic},
                   {"eta", s.eta},
                   {"splits", s.splits},
                   {"mean_coverage", s.mean_coverage},
                   {"sd_coverage", s.sd_coverage},
                   {"min_coverage", s.min_coverage},
                   {"max_coverage", s.max_coverage},
                   {"share_below_target", s.below_target},
                   {"bounds", {s.lower_bound, s.upper_bound}},
                   {"mean_q_hat", number(s.mean_q_hat)}});
  }
  return rep;
}

std::string repeated_splits_markdown(std::span<const RepeatedSplits> rows) {
  std::ostringstream o;
  o << "| Statistic | η | Mean cov. | SD | Min | Max | Share < 1 − η | Bounds | Mean q̂ [m] |\n";
  o << "|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& s : rows) {
    o << "| " << s.statistic << " | " << format::fixed(s.eta, 2) << " | "
      << format::fixed(s.mean_coverage, 4) << " | " << format::fixed(s.sd_coverage, 4) << " | "
      << format::fixed(s.min_coverage, 3) << " | " << format::fixed(s.max_coverage, 3) << " | "
      << format::fixed(s.below_target, 3) << " | [" << format::fixed(s.lower_bound, 4) << ", "
      << format::fixed(s.upper_bound, 4) << "] | " << format::fixed(s.mean_q_hat, 3) << " |\n";
  }

  return o.str();
}

std::string interval_markdown(const RateInterval& interval) {
  switch (interval.kind) {
    case IntervalKind::kWilson:
      return "Wilson";
    case IntervalKind::kSessionBootstrap:
      return "a percentile bootstrap over sessions (" + std::to_string(interval.resamples) +
             " resamples), each session with all its windows";
    case IntervalKind::kWilsonOverSessions:
      return "Wilson over the sessions, each one trial (resampled sessions could not vary)";
    case IntervalKind::kSessionLinearized:  // the calibration monitor's; no report has it
      return "a normal interval with the cluster-robust variance over sessions";
  }
  return {};
}

std::string intervals_markdown(std::span<const RateInterval> intervals) {
  const RateInterval* bootstrap = nullptr;
  bool over_sessions = false;
  for (const RateInterval& i : intervals) {
    if (i.kind == IntervalKind::kSessionBootstrap && !bootstrap) bootstrap = &i;
    over_sessions |= i.kind == IntervalKind::kWilsonOverSessions;
  }
  if (!bootstrap && !over_sessions) return "Wilson, as each session has one window.";
  std::string out = bootstrap ? interval_markdown(*bootstrap) : "";
  if (over_sessions) {
    out += bootstrap ? "; where no window counts, or every one does, " : "";
    out += interval_markdown({IntervalKind::kWilsonOverSessions});
  }
  return out.append(
      ". A session's windows share its traffic and its ego: they are not "
      "independent trials, and Wilson's interval over windows would be too narrow.");
}

std::string table_one_intervals_markdown(std::span<const TableRow> rows) {
  std::vector<RateInterval> intervals;
  for (const TableRow& r : rows) intervals.push_back(r.cert_rate_interval);
  return "Intervals are 95 %. Exact coverage and unit FC count test sessions: Wilson. The "
         "certificate rate counts windows: " +
         intervals_markdown(intervals) + "\n";
}

std::string coverage_checks_markdown(std::span<const TableRow> rows) {
  std::ostringstream o;
  for (const auto& row : rows) {
    const bool ok = row.metrics.coverage.upper >= 1.0 - row.eta;
    o << "- " << row.statistic << ", η = " << format::fixed(row.eta, 2) << ": exact coverage "
      << format::fixed(row.metrics.coverage.value, 3)
      << (row.metrics.coverage.value >= 1.0 - row.eta
              ? " ≥ 1 − η"
              : (ok ? " < 1 − η but within its sampling error (Wilson upper bound ≥ 1 − η)"
                    : " BELOW 1 − η beyond its sampling error"))
      << ".\n";
  }
  return o.str();
}

}  // namespace clearcert::replay
