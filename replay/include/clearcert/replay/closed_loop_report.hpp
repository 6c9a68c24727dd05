// The closed-loop study's outputs in --out (docs/closed-loop.md states the schema):
// results.json, report.md (the paper's closed-loop table and the closed-loop certificate),
// windows.csv (one row per replanning window of the intervention rollouts) and one figure per
// illustrated case (case-intervention.svg, case-minimum.svg). Rendered completely before
// anything is written, each file written to a temporary name and renamed into place; nothing
// time- or machine-dependent, so the same data and config give byte-identical files.
#pragma once

#include <filesystem>
#include <string>

#include "clearcert/replay/closed_loop.hpp"

namespace clearcert::replay {

std::string closed_loop_results_json(const ClosedLoopResult& result,
                                     const ClosedLoopConfig& config);
std::string closed_loop_report_markdown(const ClosedLoopResult& result,
                                        const ClosedLoopConfig& config);
std::string closed_loop_windows_csv(const ClosedLoopResult& result, const ClosedLoopConfig& config);
// The paper's closed-loop table: metric, native, proposed, difference [95 % CI].
std::string format_closed_loop_table(const ClosedLoopResult& result);

void write_closed_loop_outputs(const ClosedLoopResult& result, const ClosedLoopConfig& config,
                               const std::filesystem::path& out_dir);

}  // namespace clearcert::replay
