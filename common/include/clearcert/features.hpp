// What the selectors need beyond m̂, computed from a candidate's poses alone, so that the
// offline replay and the on-vehicle evaluator select with the same numbers.
#pragma once

#include <span>

#include "clearcert/geometry.hpp"

namespace clearcert {

struct CandidateFeatures {
  double progress;  // path length travelled over the horizon [m]
  double effort;    // mean squared acceleration, longitudinal and lateral [m²/s⁴]
};

// `poses` are K ≥ 1 poses `step_seconds` apart. Throws InvalidArgument for an invalid pose
// (is_valid, geometry.hpp) or a non-positive step. Both features are finite: at most the
// largest double.
CandidateFeatures candidate_features(std::span<const Pose> poses, double step_seconds);

}  // namespace clearcert
