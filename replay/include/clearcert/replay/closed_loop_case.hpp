// An illustrated case of the closed-loop study, as the paper's figures show one: the scene at
// one frame under both policies (their ego boxes, the agents logged at the frame, the closest
// agent and its logged motion after it) and both clearance traces over the rollout. Plain data,
// so a figure can be drawn from it alone (closed_loop_svg.hpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "clearcert/geometry.hpp"

namespace clearcert::replay {

// An illustrated case: the scene at one frame under both policies, and the clearance traces.
struct ClosedLoopCase {
  std::string kind;  // "intervention" / "minimum"
  std::string session;
  std::size_t frame = 0;  // index into the rollout
  Box ego_box{};
  std::vector<Pose> native_path, proposed_path;  // the whole executed rollouts
  std::vector<double> native_clearance, proposed_clearance;
  // Frames both policies drove, the only ones the diagnostic compares; the longer rollout's
  // trace goes on past them. 0: not given.
  std::size_t compared_frames = 0;
  std::vector<Pose> agent_poses;  // agents logged at the frame
  std::vector<Box> agent_boxes;
  std::vector<std::int64_t> agent_ids;
  std::int64_t closest_agent = -1;   // closest to the proposed ego at the frame
  std::vector<Pose> closest_future;  // its logged poses over the next horizon
  double score = 0;                  // what ranked it (see closed_loop.cpp)
};

}  // namespace clearcert::replay
