// The study's outputs in --out: results.json (every number of the report), report.md,
// residuals.csv (one row per window × statistic) and coverage.svg. Each file is written to a
// temporary name and renamed into place, so a failed run leaves no half-written file.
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

}  // namespace clearcert::replay
