// Oriented-box geometry of the paper's section III.
//
// The ego box A and an agent box B are rectangles centred on their poses, length along the
// heading. axis_gaps are the signed projection gaps h_s, h_d on the ego axes (eq. 1);
// sat_margin is h_sat = max(h_s, h_d); certified_margin is the smooth lower bound
// h_c = log(e^{αh_s} + e^{αh_d})/α − log 2/α; signed_distance is the exact signed distance d*.
// Lemma 1, h_c ≤ h_sat ≤ d*, holds for every valid pair between the values these functions
// return, after rounding: smooth_margin clamps its shortfall to [0, log 2] (h_c ≤ h_sat), and
// signed_distance takes its ego-axis gaps from the computation sat_margin uses and never returns
// less than the largest gap (h_sat ≤ d*). Nothing rounds toward the exact distance of the two
// boxes, though: h_sat can exceed it by a few ulps of the coordinates (~1e-14 m near the origin,
// ~1e-9 m at ±1e9 m).
//
// All lengths in metres, angles in radians. Every function validates its arguments and
// throws InvalidArgument (error.hpp): a pose whose x or y is not in [−kMaxCoordinate,
// kMaxCoordinate] or whose yaw is not finite, a size not in (0, kMaxBoxSize], a padding not in
// [0, kMaxBoxSize], α ≤ 0 or non-finite, or an α so small that log 2/α overflows (≈ 3.86e-309).
#pragma once

#include <string_view>

namespace clearcert {

struct Pose {
  double x;
  double y;
  double yaw;
};

// The largest |x| and |y| of a pose accepted, in metres (10⁶ km; map, UTM and Earth-fixed
// frames stay below 10⁷ m). Beyond it a coordinate is a unit error; and centres whose
// difference overflows a double have projections of ∞ − ∞, which are no distance at all.
inline constexpr double kMaxCoordinate = 1e9;
// The reason an InvalidArgument gives for an x or y that is_valid refuses.
inline constexpr std::string_view kCoordinateRequirement =
    "must be finite and within ±1e9 (metres)";

struct Box {
  double length;
  double width;
};

// The largest box side and padding accepted, in metres (1 000 km). Beyond it a size is a unit
// error; and boxes whose reach R_A + R_B overflows a double have gaps of ∞ − ∞, so that no
// margin of theirs would be a lower bound. With bounded sizes no gap is ∞ − ∞.
inline constexpr double kMaxBoxSize = 1e6;

// Safety padding μ_s (along the ego heading) and μ_d (lateral), both ≥ 0.
struct Padding {
  double longitudinal = 0;
  double lateral = 0;
};

// Signed projection gaps on the ego's longitudinal (s) and lateral (d) axes.
struct AxisGaps {
  double s;
  double d;
};

AxisGaps axis_gaps(const Pose& ego, const Box& ego_box, const Pose& agent, const Box& agent_box,
                   const Padding& padding = {});

double sat_margin(const Pose& ego, const Box& ego_box, const Pose& agent, const Box& agent_box,
                  const Padding& padding = {});

double certified_margin(const Pose& ego, const Box& ego_box, const Pose& agent,
                        const Box& agent_box, const Padding& padding, double alpha);

// h_c from already computed gaps; exact and finite for any finite gaps and α > 0
// (no overflow: the log-sum-exp is shifted by max(h_s, h_d)). Not validated: hot path.
double smooth_margin(double h_s, double h_d, double alpha) noexcept;

// Gradient of certified_margin with respect to the ego pose (x, y, yaw). Where a gap or a
// projection is exactly zero the one-sided derivative with positive sign is taken.
struct PoseGradient {
  double x;
  double y;
  double yaw;
};

struct MarginAndGradient {
  double value;
  PoseGradient gradient;
};

MarginAndGradient certified_margin_gradient(const Pose& ego, const Box& ego_box, const Pose& agent,
                                            const Box& agent_box, const Padding& padding,
                                            double alpha);

// Exact signed distance d* between the two rectangles: the Euclidean distance when they are
// disjoint, 0 when they touch, minus the penetration depth (the largest signed gap over all
// four face normals) when they overlap.
double signed_distance(const Pose& ego, const Box& ego_box, const Pose& agent,
                       const Box& agent_box);

// Argument checks shared by every entry point that takes poses and boxes; `field` names the
// argument in the error ("ego", "agents[2].box", ...). Loops over many poses test is_valid
// first, so that an indexed field name is only built for the error.
bool is_valid(const Pose& pose) noexcept;  // |x|, |y| <= kMaxCoordinate, yaw finite
void validate_pose(const Pose& pose, std::string_view field);
void validate_box(const Box& box, std::string_view field);
void validate_padding(const Padding& padding);
void validate_alpha(double alpha);

}  // namespace clearcert
