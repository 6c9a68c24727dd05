// The figure of one illustrated closed-loop case (closed_loop_case.hpp), drawn by hand as a
// standalone SVG: no plotting dependency, a fixed 900×720 layout and fixed-decimal numbers, so
// the same case always gives the same bytes.
//
// Top: two panels, "Native" left and "Intervention (proposed)" right, over the same square
// world window (metres, equal aspect, +y up, a 10 m scale bar) fitted around both egos and the
// closest agent at `frame` with a 25 m margin. Each shows the agents logged at the frame (grey
// rotated boxes), the closest one in red with its logged future as a solid red line, and that
// panel's ego box (blue native, orange proposed) with its executed path faint before the frame
// and dashed after it; the caption gives the exact clearance d* at the frame.
// Bottom: both clearance traces against time (frame i at i·frame_seconds s). The y axis spans
// [min(−0.5, min d*), min(max d*, 15)] over the finite values, widened to at least 2 m so the
// 1 m threshold stays visible; values above 15 m are drawn at 15 m and the figure says
// "clipped at 15 m". Dashed lines mark contact at 0 m and the 1 m threshold, a vertical line
// the illustrated frame.
//
// Missing data is drawn as missing, never as text: a +inf clearance (no agent present) or a
// non-finite pose breaks its line, a frame past the end of a path draws no ego box, and a
// caption without a finite clearance says "no agent". closest_agent = −1 or an id not among
// agent_ids draws no red agent. Only frame_seconds is validated: it must be finite and > 0
// (InvalidArgument "frame_seconds"). The title reads "<Kind> case — <session>", both
// XML-escaped.
#pragma once

#include <string>

#include "clearcert/replay/closed_loop_case.hpp"

namespace clearcert::replay {

std::string closed_loop_case_svg(const ClosedLoopCase& c, double frame_seconds = 0.1);

}  // namespace clearcert::replay
