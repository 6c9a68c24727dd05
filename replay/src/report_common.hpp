// What the replay's writers share (internal): JSON pieces with the same keys in every
// results.json, the repeated-splits table, and the write-then-rename of every output file.
#pragma once

#include <filesystem>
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
ordered_json proportion(const Proportion& p);
// The rows of Table I: statistic, eta, q_hat, coverage, cert_rate, unit_fc, n_calibration, n_test
// and their details.
ordered_json table_json(const std::vector<TableRow>& rows);
ordered_json repeated_splits_json(std::span<const RepeatedSplits> rows);
std::string repeated_splits_markdown(std::span<const RepeatedSplits> rows);

// Writes to a hidden temporary beside `path`, then renames it into place.
void write_atomically(const std::filesystem::path& path, const std::string& content);

}  // namespace clearcert::replay
