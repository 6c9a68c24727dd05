#include "clearcert/geometry.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "clearcert/error.hpp"

namespace clearcert {
namespace {

struct Vec2 {
  double x;
  double y;
};

// Projections of Δp on the ego axes and the agent's half-extents on them: the shared core of
// every margin here, so that h_sat and the ego-axis terms of d* round identically. Both are
// kept out of line: inlined copies could be contracted into FMAs differently (e.g. when built
// with -march=native), and Lemma 1 in floating point needs the very same rounding.
struct Projection {
  double u_s, u_d;          // Δpᵀe_s, Δpᵀe_d
  double cos_rel, sin_rel;  // cos Δψ, sin Δψ
  double reach_s, reach_d;  // R_B,s, R_B,d
};

// The relative rotation is formed from each pose's own cos/sin, as the batched kernel and
// corners() do, not as cos(ψ_B − ψ_A): that difference rounds (by ~0.1 rad at |ψ| ≈ 1e15), so
// h_sat measured other boxes than those at the poses and could exceed their exact d*; and for
// finite yaws of ±1.5e308 it is ∞ − ∞.
[[gnu::noinline]] Projection project(const Pose& ego, const Pose& agent, const Box& agent_box) {
  const double c = std::cos(ego.yaw);
  const double s = std::sin(ego.yaw);
  const double c_b = std::cos(agent.yaw);
  const double s_b = std::sin(agent.yaw);
  const double dx = agent.x - ego.x;
  const double dy = agent.y - ego.y;
  Projection p;
  p.u_s = dx * c + dy * s;
  p.u_d = -dx * s + dy * c;
  p.cos_rel = c_b * c + s_b * s;  // cos(ψ_B − ψ_A)
  p.sin_rel = s_b * c - c_b * s;  // sin(ψ_B − ψ_A)
  const double half_l = 0.5 * agent_box.length;
  const double half_w = 0.5 * agent_box.width;
  p.reach_s = half_l * std::abs(p.cos_rel) + half_w * std::abs(p.sin_rel);
  p.reach_d = half_l * std::abs(p.sin_rel) + half_w * std::abs(p.cos_rel);
  return p;
}

[[gnu::noinline]] AxisGaps gaps_of(const Projection& p, const Box& ego_box,
                                   const Padding& padding) {
  return {std::abs(p.u_s) - 0.5 * ego_box.length - p.reach_s - padding.longitudinal,
          std::abs(p.u_d) - 0.5 * ego_box.width - p.reach_d - padding.lateral};
}

void validate_pair(const Pose& ego, const Box& ego_box, const Pose& agent, const Box& agent_box) {
  validate_pose(ego, "ego");
  validate_box(ego_box, "ego_box");
  validate_pose(agent, "agent");
  validate_box(agent_box, "agent_box");
}

std::array<Vec2, 4> corners(const Pose& pose, const Box& box) {
  const double c = std::cos(pose.yaw);
  const double s = std::sin(pose.yaw);
  const double hl = 0.5 * box.length;
  const double hw = 0.5 * box.width;
  std::array<Vec2, 4> out;
  const double signs[4][2] = {{1, 1}, {-1, 1}, {-1, -1}, {1, -1}};
  for (int i = 0; i < 4; ++i) {
    const double lx = signs[i][0] * hl;
    const double ly = signs[i][1] * hw;
    out[i] = {pose.x + lx * c - ly * s, pose.y + lx * s + ly * c};
  }
  return out;
}

double point_segment_distance_squared(Vec2 p, Vec2 a, Vec2 b) {
  const double ex = b.x - a.x;
  const double ey = b.y - a.y;
  const double len2 = ex * ex + ey * ey;
  double t = len2 > 0 ? ((p.x - a.x) * ex + (p.y - a.y) * ey) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  const double dx = p.x - (a.x + t * ex);
  const double dy = p.y - (a.y + t * ey);
  return dx * dx + dy * dy;
}

// Distance between the boundaries of two disjoint convex quadrilaterals: for disjoint convex
// polygons the closest pair always involves a vertex of one of them. Squared distances are
// compared and one square root taken at the end (lengths in metres cannot overflow).
double boundary_distance(const std::array<Vec2, 4>& a, const std::array<Vec2, 4>& b) {
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      best = std::min(best, point_segment_distance_squared(a[i], b[j], b[(j + 1) % 4]));
      best = std::min(best, point_segment_distance_squared(b[i], a[j], a[(j + 1) % 4]));
    }
  }
  return std::sqrt(best);
}

double sign_of(double v) { return v < 0 ? -1.0 : 1.0; }

bool in_reach(double coordinate) { return std::abs(coordinate) <= kMaxCoordinate; }  // no NaN

}  // namespace

bool is_valid(const Pose& pose) noexcept {
  return in_reach(pose.x) && in_reach(pose.y) && std::isfinite(pose.yaw);
}

void validate_pose(const Pose& pose, std::string_view field) {
  if (is_valid(pose)) return;
  const std::string f(field);
  require(in_reach(pose.x), f + ".x", kCoordinateRequirement);
  require(in_reach(pose.y), f + ".y", kCoordinateRequirement);
  require_finite(pose.yaw, f + ".yaw");
}

void validate_box(const Box& box, std::string_view field) {
  const auto good = [](double v) { return v > 0 && v <= kMaxBoxSize; };  // false for NaN
  if (good(box.length) && good(box.width)) return;
  const std::string f(field);
  require(good(box.length), f + ".length", "must be > 0 and <= 1e6 (metres)");
  require(good(box.width), f + ".width", "must be > 0 and <= 1e6 (metres)");
}

void validate_padding(const Padding& padding) {
  const auto good = [](double v) { return v >= 0 && v <= kMaxBoxSize; };
  require(good(padding.longitudinal), "padding.longitudinal", "must be >= 0 and <= 1e6 (metres)");
  require(good(padding.lateral), "padding.lateral", "must be >= 0 and <= 1e6 (metres)");
}

void validate_alpha(double alpha) {
  require(std::isfinite(alpha) && alpha > 0, "alpha", "must be finite and > 0");
  // log 2/α bounds h_sat − h_c, and the kernel prunes with h_sat − log 2/α: for α below
  // ≈ 3.86e-309 it is +∞, and an absent pair's +∞ − ∞ is NaN, which no pruning test rejects.
  require(std::isfinite(std::numbers::ln2 / alpha), "alpha",
          "must be finite and > 0, with log(2)/alpha finite (alpha of about 3.86e-309 or more)");
}

AxisGaps axis_gaps(const Pose& ego, const Box& ego_box, const Pose& agent, const Box& agent_box,
                   const Padding& padding) {
  validate_pair(ego, ego_box, agent, agent_box);
  validate_padding(padding);
  return gaps_of(project(ego, agent, agent_box), ego_box, padding);
}

double sat_margin(const Pose& ego, const Box& ego_box, const Pose& agent, const Box& agent_box,
                  const Padding& padding) {
  const AxisGaps g = axis_gaps(ego, ego_box, agent, agent_box, padding);
  return std::max(g.s, g.d);
}

double smooth_margin(double h_s, double h_d, double alpha) noexcept {
  // log(e^{αa} + e^{αb})/α − log2/α = max − shortfall/α with t = α|a − b| and
  // shortfall = log 2 − log1p(e^{−t}) = −log1p(expm1(−t)/2) ∈ [0, log 2]: accurate for small t
  // (tiny α), finite for any t (huge α, huge gaps). Clamping to [0, log 2] keeps both halves
  // of h_sat − log2/α ≤ h_c ≤ h_sat true after rounding, which the batched kernel's pruning
  // relies on. Beyond t = 50, e^{−t} < 2^−72 vanishes next to 1 and the result is exact.
  const double m = std::max(h_s, h_d);
  const double t = alpha * std::abs(h_s - h_d);
  const double shortfall =
      !(t <= 50) ? std::numbers::ln2  // also for an absent pair, where a gap is +∞
                 : std::clamp(-std::log1p(0.5 * std::expm1(-t)), 0.0, std::numbers::ln2);
  return m - shortfall / alpha;
}

double certified_margin(const Pose& ego, const Box& ego_box, const Pose& agent,
                        const Box& agent_box, const Padding& padding, double alpha) {
  validate_alpha(alpha);
  const AxisGaps g = axis_gaps(ego, ego_box, agent, agent_box, padding);
  return smooth_margin(g.s, g.d, alpha);
}

MarginAndGradient certified_margin_gradient(const Pose& ego, const Box& ego_box, const Pose& agent,
                                            const Box& agent_box, const Padding& padding,
                                            double alpha) {
  validate_pair(ego, ego_box, agent, agent_box);
  validate_padding(padding);
  validate_alpha(alpha);
  const Projection p = project(ego, agent, agent_box);
  const AxisGaps g = gaps_of(p, ego_box, padding);

  // ∂h_c/∂h_s = e^{αh_s}/(e^{αh_s} + e^{αh_d}): a logistic weight, computed without overflow.
  const double w_s = 1.0 / (1.0 + std::exp(-alpha * (g.s - g.d)));
  const double w_d = 1.0 - w_s;

  const double c = std::cos(ego.yaw);
  const double s = std::sin(ego.yaw);
  const double sg_s = sign_of(p.u_s);
  const double sg_d = sign_of(p.u_d);
  // Derivatives of u_s, u_d with respect to (x_A, y_A, ψ_A).
  const PoseGradient du_s{-c, -s, p.u_d};
  const PoseGradient du_d{s, -c, -p.u_s};
  // R_B depends on Δψ = ψ_B − ψ_A, so ∂/∂ψ_A = −∂/∂Δψ.
  const double half_l = 0.5 * agent_box.length;
  const double half_w = 0.5 * agent_box.width;
  const double sg_c = sign_of(p.cos_rel);
  const double sg_sn = sign_of(p.sin_rel);
  const double dreach_s = half_l * sg_c * (-p.sin_rel) + half_w * sg_sn * p.cos_rel;
  const double dreach_d = half_l * sg_sn * p.cos_rel + half_w * sg_c * (-p.sin_rel);

  const PoseGradient dh_s{sg_s * du_s.x, sg_s * du_s.y, sg_s * du_s.yaw + dreach_s};
  const PoseGradient dh_d{sg_d * du_d.x, sg_d * du_d.y, sg_d * du_d.yaw + dreach_d};
  return {
      smooth_margin(g.s, g.d, alpha),
      {w_s * dh_s.x + w_d * dh_d.x, w_s * dh_s.y + w_d * dh_d.y, w_s * dh_s.yaw + w_d * dh_d.yaw}};
}

double signed_distance(const Pose& ego, const Box& ego_box, const Pose& agent,
                       const Box& agent_box) {
  validate_pair(ego, ego_box, agent, agent_box);
  const AxisGaps on_ego = gaps_of(project(ego, agent, agent_box), ego_box, {});
  const AxisGaps on_agent = gaps_of(project(agent, ego, ego_box), agent_box, {});
  const double largest_gap = std::max({on_ego.s, on_ego.d, on_agent.s, on_agent.d});
  if (largest_gap <= 0) return largest_gap;  // overlapping or touching: −penetration depth
  // Disjoint: the Euclidean distance, which is never below a projection gap; the max only
  // guards that ordering against rounding.
  return std::max(boundary_distance(corners(ego, ego_box), corners(agent, agent_box)), largest_gap);
}

}  // namespace clearcert
