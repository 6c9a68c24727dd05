// The study's outputs in --out: results.json (every number of the report), report.md,
// residuals.csv (one row per window × statistic) and coverage.svg. The set is written into a
// staging directory inside --out and moved into place only once every file is complete, so a
// failed run leaves the previous set and no temporary file. Other files in --out are left alone.
// Nothing time- or machine-dependent is written: same data + config ⇒ byte-identical files.
#pragma once

#include <filesystem>
#include <string>

#include "clearcert/replay/config.hpp"
#include "clearcert/replay/study.hpp"

namespace clearcert::replay {

std::string results_json(const StudyResult& result, const ReplayConfig& config);
std::string report_markdown(const StudyResult& result, const ReplayConfig& config);
std::string residuals_csv(const StudyResult& result);
// Exact coverage against 1 − η, one series per statistic, Wilson 95 % bars, dashed diagonal.
std::string coverage_svg(const StudyResult& result);

void write_outputs(const StudyResult& result, const ReplayConfig& config,
                   const std::filesystem::path& out_dir);

// Refuses, before any work, an output directory the outputs cannot be written to (an existing
// file, a parent that is a file or not writable) or one inside the data directory, where the
// next run would read its CSV outputs as track files. Throws InvalidArgument("--out", why).
void check_output_dir(const std::filesystem::path& out_dir, const std::filesystem::path& data_dir);

}  // namespace clearcert::replay
