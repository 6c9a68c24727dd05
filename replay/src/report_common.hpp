// What the replay's writers share (internal): JSON pieces with the same keys in every
// results.json, the repeated-splits table, and the write-then-rename of every output file.
#pragma once

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "clearcert/replay/data_source.hpp"
#include "clearcert/replay/study.hpp"

namespace clearcert::replay {

using nlohmann::ordered_json;

// {"source": …} and, for simulated traffic, its SUMO version and seed: how every results.json
// says where its traffic came from.
ordered_json data_source_json(const DataSource& data);
// +∞ (no conformal rank) has no JSON number; it is written as null and flagged.
ordered_json number(double v);
// {"value", "successes", "trials", "interval", "ci95"}: the counts, and the 95 % interval with
// the name of its method (one over sessions adds their number, "sessions", and a bootstrap its
// "resamples"). Without an interval, the proportion's own Wilson interval.
ordered_json proportion(const Proportion& p, const RateInterval& interval = {});
// The "interval" and "ci95" keys alone, with "sessions" and "resamples" where they apply.
ordered_json interval_json(const Proportion& p, const RateInterval& interval);
// The rows of Table I: statistic, eta, q_hat, coverage, cert_rate, unit_fc, n_calibration, n_test
// and their details.
ordered_json table_json(const std::vector<TableRow>& rows);
ordered_json repeated_splits_json(std::span<const RepeatedSplits> rows);
std::string repeated_splits_markdown(std::span<const RepeatedSplits> rows);

// "Wilson", or "a percentile bootstrap over sessions (R resamples), …": an interval's method
// for report.md.
std::string interval_markdown(const RateInterval& interval);
// The methods of a set of rates over windows, and why, as sentences for report.md.
std::string intervals_markdown(std::span<const RateInterval> intervals);
// Which 95 % interval Table I's rates carry, as a paragraph for report.md.
std::string table_one_intervals_markdown(std::span<const TableRow> rows);
// Per row of Table I, whether the exact coverage meets 1 − η, falls short within its sampling
// error (the Wilson upper bound reaches 1 − η), or falls short beyond it.
std::string coverage_checks_markdown(std::span<const TableRow> rows);

// One output file: its name in the output directory and its bytes.
struct OutputFile {
  std::string name;
  std::string content;
};
// Writes `files` into `out_dir` as one set: into a staging directory inside it first, then
// renamed into place in the given order (results.json last). An earlier run's output that the
// new set lacks is removed when `is_stale` says the tool writes files of its name; nothing else
// in `out_dir` is touched. A failure before the renames leaves the previous set as it was.
void write_output_set(const std::filesystem::path& out_dir, const std::vector<OutputFile>& files,
                      const std::function<bool(const std::string&)>& is_stale = {});

}  // namespace clearcert::replay
