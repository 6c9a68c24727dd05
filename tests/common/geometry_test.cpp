// geometry.hpp: axis gaps, h_sat, h_c, its gradient and d*, by hand, as Lemma 1 over random
// pairs, and against two independent distance implementations (Boost.Geometry, Box2D).
#include "clearcert/geometry.hpp"

#include <box2d/b2_distance.h>
#include <box2d/b2_math.h>
#include <box2d/b2_polygon_shape.h>
#include <gtest/gtest.h>

#include <array>
#include <boost/geometry.hpp>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "test_util.hpp"

namespace clearcert {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kSqrt2 = std::numbers::sqrt2;
constexpr double kLn2 = std::numbers::ln2;
constexpr double kInf = std::numeric_limits<double>::infinity();
const Box kCar{4.0, 2.0};
const Box kSquare{2.0, 2.0};

// ---- hand-computed cases ------------------------------------------------------------------

TEST(AxisGaps, AxisAlignedBoxesAtKnownGaps) {
  // Agent 10 m ahead, 5 m to the left: h_s = 10 − 2 − 2, h_d = 5 − 1 − 1.
  const AxisGaps g = axis_gaps({0, 0, 0}, kCar, {10, 5, 0}, kCar);
  EXPECT_DOUBLE_EQ(g.s, 6.0);
  EXPECT_DOUBLE_EQ(g.d, 3.0);
  // Behind and to the right: the gaps use |Δpᵀe_r|.
  const AxisGaps back = axis_gaps({0, 0, 0}, kCar, {-10, -5, 0}, kCar);
  EXPECT_DOUBLE_EQ(back.s, 6.0);
  EXPECT_DOUBLE_EQ(back.d, 3.0);
}

TEST(AxisGaps, PaddingIsSubtractedPerAxis) {
  const AxisGaps g = axis_gaps({0, 0, 0}, kCar, {10, 5, 0}, kCar, {0.5, 0.25});
  EXPECT_DOUBLE_EQ(g.s, 5.5);
  EXPECT_DOUBLE_EQ(g.d, 2.75);
}

TEST(AxisGaps, AreMeasuredOnTheEgoAxes) {
  // Ego heading +y: the agent 10 m "ahead" sits at (0, 10).
  const AxisGaps g = axis_gaps({0, 0, kPi / 2}, kCar, {0, 10, kPi / 2}, kCar);
  EXPECT_NEAR(g.s, 6.0, 1e-12);
  EXPECT_NEAR(g.d, -2.0, 1e-12);
}

TEST(AxisGaps, RotatedAgentUsesItsProjectedHalfExtents) {
  // A 2 × 2 agent turned 45° reaches √2 along both ego axes.
  const AxisGaps g = axis_gaps({0, 0, 0}, kCar, {5, 0, kPi / 4}, kSquare);
  EXPECT_NEAR(g.s, 5 - 2 - kSqrt2, 1e-12);
  EXPECT_NEAR(g.d, -1 - kSqrt2, 1e-12);
  // A 4 × 2 agent turned 90° reaches W/2 along e_s and L/2 along e_d.
  const AxisGaps turned = axis_gaps({0, 0, 0}, kCar, {10, 0, kPi / 2}, kCar);
  EXPECT_NEAR(turned.s, 10 - 2 - 1, 1e-12);
  EXPECT_NEAR(turned.d, -1 - 2, 1e-12);
}

TEST(SatMargin, IsTheLargerGap) {
  EXPECT_DOUBLE_EQ(sat_margin({0, 0, 0}, kCar, {10, 5, 0}, kCar), 6.0);
  EXPECT_DOUBLE_EQ(sat_margin({0, 0, 0}, kCar, {1, 5, 0}, kCar), 3.0);
}

TEST(SignedDistance, VertexToVertex) {
  // Corners (2, 1) and (8, 4): Euclidean distance √(6² + 3²).
  EXPECT_NEAR(signed_distance({0, 0, 0}, kCar, {10, 5, 0}, kCar), std::hypot(6.0, 3.0), 1e-12);
}

TEST(SignedDistance, EdgeToEdgeAndVertexToEdge) {
  // Overlapping lateral extents: the gap between the facing edges.
  EXPECT_NEAR(signed_distance({0, 0, 0}, kCar, {10, 1, 0}, kCar), 6.0, 1e-12);
  // A diamond's vertex facing the ego's front edge.
  EXPECT_NEAR(signed_distance({0, 0, 0}, kCar, {5, 0, kPi / 4}, kSquare), 3 - kSqrt2, 1e-12);
  // The ego's corner (1, 1) facing an edge of the diamond centred at (3, 3): the distance to
  // the line x + y = 6 − √2 is 2√2 − 1, while the ego-axis margin is only 2 − √2.
  const Pose ego{0, 0, 0}, agent{3, 3, kPi / 4};
  EXPECT_NEAR(signed_distance(ego, kSquare, agent, kSquare), 2 * kSqrt2 - 1, 1e-12);
  EXPECT_NEAR(sat_margin(ego, kSquare, agent, kSquare), 2 - kSqrt2, 1e-12);
}

TEST(SignedDistance, TouchingIsZero) {
  EXPECT_EQ(signed_distance({0, 0, 0}, kCar, {4, 0, 0}, kCar), 0.0);  // edge on edge
  EXPECT_EQ(signed_distance({0, 0, 0}, kCar, {4, 2, 0}, kCar), 0.0);  // corner on corner
  EXPECT_EQ(signed_distance({0, 0, 0}, kCar, {0, 2, 0}, kCar), 0.0);  // side by side
  EXPECT_EQ(sat_margin({0, 0, 0}, kCar, {4, 0, 0}, kCar), 0.0);
}

TEST(SignedDistance, OverlapIsMinusThePenetrationDepth) {
  // Shallow: 0.1 m along e_s.
  EXPECT_NEAR(signed_distance({0, 0, 0}, kCar, {3.9, 0, 0}, kCar), -0.1, 1e-12);
  // Deep: the smallest overlap is 1.5 m along e_d (3 m along e_s).
  EXPECT_NEAR(signed_distance({0, 0, 0}, kCar, {1, 0.5, 0}, kCar), -1.5, 1e-12);
  // Identical boxes: the penetration depth is the full width.
  EXPECT_NEAR(signed_distance({3, -2, 0.7}, kCar, {3, -2, 0.7}, kCar), -2.0, 1e-12);
  // The agent's own face normals can give the shallower separation axis: a 45° diamond
  // overlapping the ego's corner.
  const double d = signed_distance({0, 0, 0}, kSquare, {1.6, 1.6, kPi / 4}, kSquare);
  EXPECT_NEAR(d, 1.6 * kSqrt2 - 1 - kSqrt2, 1e-12);  // along the diamond's normal
  EXPECT_NEAR(sat_margin({0, 0, 0}, kSquare, {1.6, 1.6, kPi / 4}, kSquare), 1.6 - 1 - kSqrt2,
              1e-12);
}

TEST(SmoothMargin, MatchesTheDefinitionForModerateAlpha) {
  for (const double alpha : {0.5, 1.0, 10.0}) {
    for (const auto& [a, b] : {std::pair{6.0, -2.0}, {1.0, 1.5}, {-0.3, -0.2}, {2.0, 2.0}}) {
      const double expected =
          std::log(std::exp(alpha * a) + std::exp(alpha * b)) / alpha - kLn2 / alpha;
      EXPECT_NEAR(smooth_margin(a, b, alpha), expected, 1e-13) << alpha << " " << a << " " << b;
    }
  }
}

TEST(SmoothMargin, EqualGapsGiveExactlyTheGap) {
  EXPECT_EQ(smooth_margin(1e3, 1e3, 1e6), 1e3);
  EXPECT_EQ(smooth_margin(-7.25, -7.25, 1e-9), -7.25);
}

TEST(SmoothMargin, HugeAlphaAndHugeGapsStayFiniteAndExact) {
  // e^{α h} = e^{±1e9}: a direct evaluation overflows to ∞ or collapses to log 0.
  const double alpha = 1e6;
  for (const auto& [a, b] : {std::pair{1e3, -1e3}, {-1e3, 1e3}, {-1e3, -999.0}, {1e3, 999.5}}) {
    const double h = smooth_margin(a, b, alpha);
    ASSERT_TRUE(std::isfinite(h));
    EXPECT_DOUBLE_EQ(h, std::max(a, b) - kLn2 / alpha);
  }
  EXPECT_EQ(smooth_margin(1e3, 1e3, alpha), 1e3);
}

TEST(SmoothMargin, TinyAlphaTendsToTheMeanWithoutCancellation) {
  // h_c = (a + b)/2 + log(cosh(α(a − b)/2))/α = 2 + α/2 + O(α³) for a − b = 2; the naive
  // log(e^{αa} + e^{αb})/α − log2/α loses every digit of the α/2 term.
  const double alpha = 1e-9;
  EXPECT_NEAR(smooth_margin(1.0, 3.0, alpha), 2.0 + alpha / 2, 1e-15);
  // Here the result is tiny next to the gaps: a few ulps of 5 m is the floor.
  EXPECT_NEAR(smooth_margin(-5.0, 5.0, 1e-12), 0.0 + 25e-12 / 2, 4e-15);
}

TEST(SmoothMargin, StaysWithinLog2OverAlphaBelowSat) {
  for (const double alpha : {1e-9, 1e-3, 1.0, 10.0, 1e6}) {
    for (const auto& [a, b] : {std::pair{6.0, -2.0}, {0.0, 0.0}, {-1e3, 1e3}, {1.0, 1.0 + 1e-9}}) {
      const double h = smooth_margin(a, b, alpha);
      EXPECT_LE(h, std::max(a, b));
      EXPECT_GE(h, std::max(a, b) - kLn2 / alpha);
    }
  }
}

TEST(CertifiedMargin, IsSmoothMarginOfTheAxisGaps) {
  const AxisGaps g = axis_gaps({1, 2, 0.3}, kCar, {9, 4, -0.2}, kSquare, {0.2, 0.1});
  EXPECT_EQ(certified_margin({1, 2, 0.3}, kCar, {9, 4, -0.2}, kSquare, {0.2, 0.1}, 10.0),
            smooth_margin(g.s, g.d, 10.0));
  // Axis-aligned case: h_s = 6 dominates h_d = −2 by 8 m, so h_c = 6 − log2/α.
  EXPECT_NEAR(certified_margin({0, 0, 0}, kCar, {10, 0, 0}, kCar, {}, 10.0), 6 - kLn2 / 10, 1e-15);
}

// ---- the gradient -------------------------------------------------------------------------

TEST(CertifiedMarginGradient, MatchesCentralDifferences) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> pos(-15, 15), yaw(-kPi, kPi), size(1.0, 6.0);
  std::uniform_real_distribution<double> log_alpha(-1, 1.5);
  int checked = 0;
  while (checked < 2000) {
    const Pose ego{pos(rng), pos(rng), yaw(rng)};
    const Pose agent{pos(rng), pos(rng), yaw(rng)};
    const Box ego_box{size(rng), size(rng)}, agent_box{size(rng), size(rng)};
    const Padding pad{0.1, 0.2};
    const double alpha = std::pow(10.0, log_alpha(rng));
    const MarginAndGradient mg =
        certified_margin_gradient(ego, ego_box, agent, agent_box, pad, alpha);
    EXPECT_EQ(mg.value, certified_margin(ego, ego_box, agent, agent_box, pad, alpha));
    const double h = 1e-6;
    const auto f = [&](double dx, double dy, double dyaw) {
      return certified_margin({ego.x + dx, ego.y + dy, ego.yaw + dyaw}, ego_box, agent, agent_box,
                              pad, alpha);
    };
    const double fd_x = (f(h, 0, 0) - f(-h, 0, 0)) / (2 * h);
    const double fd_y = (f(0, h, 0) - f(0, -h, 0)) / (2 * h);
    const double fd_yaw = (f(0, 0, h) - f(0, 0, -h)) / (2 * h);
    // A kink of |·| within h of the pose would make the difference quotient meaningless: the
    // two one-sided quotients then disagree, and the sample is skipped.
    const double right = (f(0, 0, h) - mg.value) / h, left = (mg.value - f(0, 0, -h)) / h;
    if (std::abs(right - left) > 1e-3) continue;
    const double tol = 1e-5 * (1 + std::abs(mg.gradient.yaw));
    EXPECT_NEAR(mg.gradient.x, fd_x, 1e-6);
    EXPECT_NEAR(mg.gradient.y, fd_y, 1e-6);
    EXPECT_NEAR(mg.gradient.yaw, fd_yaw, tol);
    ++checked;
  }
}

TEST(CertifiedMarginGradient, HandCaseAlongTheHeading) {
  // Agent straight ahead with h_s ≫ h_d: h_c ≈ h_s = x_B − x_A − 4, so ∂/∂x_A = −1.
  const MarginAndGradient mg =
      certified_margin_gradient({0, 0, 0}, kCar, {10, 0, 0}, kCar, {}, 10.0);
  EXPECT_NEAR(mg.gradient.x, -1.0, 1e-12);
  EXPECT_NEAR(mg.gradient.y, 0.0, 1e-12);
  EXPECT_TRUE(std::isfinite(mg.gradient.yaw));
  // Huge α: the logistic weights saturate without overflow.
  const MarginAndGradient sharp =
      certified_margin_gradient({0, 0, 0}, kCar, {1000, 3, 0}, kCar, {}, 1e6);
  EXPECT_NEAR(sharp.gradient.x, -1.0, 1e-12);
  EXPECT_TRUE(std::isfinite(sharp.gradient.yaw));
}

// ---- Lemma 1 over random pairs ------------------------------------------------------------

struct RandomPair {
  Pose ego, agent;
  Box ego_box, agent_box;
};

// Separated, overlapping and near-touching pairs (the last by sliding the agent along a ray
// until d* is about zero, then nudging it by up to ±1 µm).
std::vector<RandomPair> random_pairs(std::size_t count, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> yaw(-kPi, kPi), size(0.5, 12.0), unit(0, 1);
  std::uniform_real_distribution<double> nudge(-1e-6, 1e-6);
  std::vector<RandomPair> out;
  out.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    RandomPair p{{unit(rng) * 200 - 100, unit(rng) * 200 - 100, yaw(rng)},
                 {0, 0, yaw(rng)},
                 {size(rng), size(rng)},
                 {size(rng), size(rng)}};
    const double bearing = yaw(rng);
    const double reach = 0.5 * std::hypot(p.ego_box.length, p.ego_box.width) +
                         0.5 * std::hypot(p.agent_box.length, p.agent_box.width);
    double r = 0;
    switch (i % 3) {
      case 0:
        r = reach * (0.2 + 3 * unit(rng));
        break;  // mostly separated
      case 1:
        r = reach * 0.6 * unit(rng);
        break;  // overlapping
      case 2:
        r = reach;
        break;  // slid to contact below
    }
    const auto place = [&](double radius) {
      p.agent.x = p.ego.x + radius * std::cos(bearing);
      p.agent.y = p.ego.y + radius * std::sin(bearing);
    };
    place(r);
    if (i % 3 == 2) {
      for (int it = 0; it < 60; ++it) {
        const double d = signed_distance(p.ego, p.ego_box, p.agent, p.agent_box);
        if (std::abs(d) < 1e-12) break;
        r -= d;
        place(r);
      }
      place(r + nudge(rng));
    }
    out.push_back(p);
  }
  return out;
}

TEST(Lemma1, HoldsInFloatingPointForEveryRandomPair) {
  const std::vector<RandomPair> pairs = random_pairs(120000, 1);
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> log_alpha(-3, 6), pad(0, 0.5), unit(0, 1);
  std::size_t separated = 0, overlapping = 0, near_touching = 0, violations = 0;
  for (const RandomPair& p : pairs) {
    const Padding padding = unit(rng) < 0.5 ? Padding{} : Padding{pad(rng), pad(rng)};
    const double alpha = std::pow(10.0, log_alpha(rng));
    const double h_c = certified_margin(p.ego, p.ego_box, p.agent, p.agent_box, padding, alpha);
    const double h_sat = sat_margin(p.ego, p.ego_box, p.agent, p.agent_box, padding);
    const double d = signed_distance(p.ego, p.ego_box, p.agent, p.agent_box);
    if (!(h_c <= h_sat && h_sat <= d)) ++violations;
    if (std::abs(d) < 1e-5) {
      ++near_touching;
    } else {
      (d > 0 ? separated : overlapping) += 1;
    }
  }
  EXPECT_EQ(violations, 0u);
  EXPECT_GE(separated, 20000u);
  EXPECT_GE(overlapping, 20000u);
  EXPECT_GE(near_touching, 20000u);
}

// ---- d* against independent implementations ----------------------------------------------

std::array<std::array<double, 2>, 4> corners(const Pose& p, const Box& b) {
  const double c = std::cos(p.yaw), s = std::sin(p.yaw);
  std::array<std::array<double, 2>, 4> out;
  const double signs[4][2] = {{1, 1}, {1, -1}, {-1, -1}, {-1, 1}};  // clockwise
  for (int i = 0; i < 4; ++i) {
    const double lx = signs[i][0] * b.length / 2, ly = signs[i][1] * b.width / 2;
    out[i] = {p.x + lx * c - ly * s, p.y + lx * s + ly * c};
  }
  return out;
}

// Boost.Geometry's distance between the two rectangles, each placed by cos/sin of its own yaw
// (0 when they overlap).
double boost_distance(const Pose& ego, const Box& ego_box, const Pose& agent,
                      const Box& agent_box) {
  namespace bg = boost::geometry;
  using Point = bg::model::d2::point_xy<double>;
  using Polygon = bg::model::polygon<Point>;
  const auto polygon = [](const Pose& p, const Box& b) {
    Polygon poly;
    for (const auto& c : corners(p, b)) bg::append(poly.outer(), Point(c[0], c[1]));
    bg::correct(poly);
    return poly;
  };
  return bg::distance(polygon(ego, ego_box), polygon(agent, agent_box));
}

TEST(SignedDistance, MatchesBoostGeometryOnSeparatedPairs) {
  std::size_t compared = 0;
  for (const RandomPair& p : random_pairs(8000, 3)) {
    const double d = signed_distance(p.ego, p.ego_box, p.agent, p.agent_box);
    if (d <= 1e-6) continue;
    const double reference = boost_distance(p.ego, p.ego_box, p.agent, p.agent_box);
    EXPECT_NEAR(d, reference, 1e-9);
    ++compared;
  }
  EXPECT_GE(compared, 2000u);
}

// Audit3 D4: the scalar functions rotated by Δψ = ψ_B − ψ_A, rounded, while the boxes lie at
// their own yaws: from |ψ| ≈ 1e9 on, h_sat (and the d* built on it) exceeded the exact
// distance (by 0.12 m in the first pair below), and finite yaws of ±1.5e308 gave ∞ − ∞ = NaN.
TEST(Lemma1, HoldsAgainstTheExactDistanceForYawsFarFromZero) {
  const Pose ego{0, 0, 1000000000000040}, agent{5, 1, -333333333333373.31};
  const double exact = boost_distance(ego, kCar, agent, kCar);
  EXPECT_NEAR(exact, 2.351887367, 1e-9);  // the audit's __float128 reference
  EXPECT_LE(sat_margin(ego, kCar, agent, kCar), exact);
  EXPECT_NEAR(signed_distance(ego, kCar, agent, kCar), exact, 1e-9);

  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(-1, 1);
  std::size_t compared = 0;
  for (const double scale : {1e9, 1e12, 1e15, 1e17}) {
    for (RandomPair p : random_pairs(3000, 12)) {
      p.ego.yaw += scale * unit(rng);
      p.agent.yaw += scale * unit(rng);
      const double reference = boost_distance(p.ego, p.ego_box, p.agent, p.agent_box);
      if (reference <= 1e-3) continue;  // Boost gives 0 for overlapping boxes
      const double h_sat = sat_margin(p.ego, p.ego_box, p.agent, p.agent_box);
      EXPECT_LE(h_sat, reference + 1e-9) << "scale " << scale;
      EXPECT_NEAR(signed_distance(p.ego, p.ego_box, p.agent, p.agent_box), reference, 1e-9)
          << "scale " << scale;
      ++compared;
    }
  }
  EXPECT_GE(compared, 4000u);

  const Pose most_negative{0, 0, -1.5e308}, most_positive{10, 0, 1.5e308};
  EXPECT_TRUE(std::isfinite(sat_margin(most_negative, kCar, most_positive, kCar)));
  EXPECT_TRUE(std::isfinite(certified_margin(most_negative, kCar, most_positive, kCar, {}, 10)));
  EXPECT_TRUE(std::isfinite(signed_distance(most_negative, kCar, most_positive, kCar)));
}

TEST(SignedDistance, MatchesBox2DWithinSinglePrecision) {
  std::size_t compared = 0;
  for (const RandomPair& p : random_pairs(8000, 4)) {
    const double d = signed_distance(p.ego, p.ego_box, p.agent, p.agent_box);
    if (d <= 1e-3) continue;  // b2Distance reports 0 for any overlap
    // Box2D works in float: express the pair relative to the ego so that the coordinates are
    // small, as a physics engine would.
    b2PolygonShape a, b;
    a.SetAsBox(static_cast<float>(p.ego_box.length / 2), static_cast<float>(p.ego_box.width / 2));
    b.SetAsBox(static_cast<float>(p.agent_box.length / 2),
               static_cast<float>(p.agent_box.width / 2));
    b2DistanceInput input;
    input.proxyA.Set(&a, 0);
    input.proxyB.Set(&b, 0);
    input.transformA.Set(b2Vec2(0, 0), static_cast<float>(p.ego.yaw));
    input.transformB.Set(
        b2Vec2(static_cast<float>(p.agent.x - p.ego.x), static_cast<float>(p.agent.y - p.ego.y)),
        static_cast<float>(p.agent.yaw));
    input.useRadii = false;
    b2SimplexCache cache;
    cache.count = 0;
    b2DistanceOutput output;
    b2Distance(&output, &cache, &input);
    // Single precision: relative rounding of ~1e-7 on coordinates, angles and the distance
    // itself; observed deviations stay below 2e-6·(1 + d*) (5e-7·(1 + d*) is exceeded).
    EXPECT_NEAR(d, output.distance, 2e-6 * (1 + d)) << d;
    ++compared;
  }
  EXPECT_GE(compared, 2000u);
}

// The largest boxes accepted, at the largest coordinates: no sum of them overflows, so the
// bound holds, finite, near (overlap) and at the farthest distance (finding 7).
TEST(GeometryBounds, LemmaOneHoldsForTheLargestBoxesAtTheLargestCoordinates) {
  constexpr double kFar = kMaxCoordinate;
  const Box huge{kMaxBoxSize, kMaxBoxSize};
  for (const double yaw : {0.0, 0.3, 0.7853981633974483, 2.0}) {
    for (const Pose agent : {Pose{kFar, kFar, 1.0}, Pose{kFar, kFar - 1.5e6, yaw},
                             Pose{-kFar, -kFar, yaw}, Pose{-kFar, kFar, 0.0}}) {
      const Pose ego{kFar, kFar, yaw};
      const double h_c = certified_margin(ego, huge, agent, huge, {kMaxBoxSize, 0}, 1.0);
      const double h_sat = sat_margin(ego, huge, agent, huge, {kMaxBoxSize, 0});
      const double d = signed_distance(ego, huge, agent, huge);
      EXPECT_TRUE(std::isfinite(h_c) && std::isfinite(d)) << h_c << " " << d;
      EXPECT_LE(h_c, h_sat) << agent.x << " " << agent.y << " " << yaw;
      EXPECT_LE(h_sat, d) << agent.x << " " << agent.y << " " << yaw;
    }
  }
}

// ---- invalid arguments ----------------------------------------------------------------------

// Audit3 D5: below α ≈ 3.86e-309, log 2/α is +∞: h_c = max − shortfall/α is no number to
// compare, and the batched kernel's pruning test h_sat − log 2/α ≥ best became ∞ − ∞ = NaN for
// absent agents, which it then counted (trajectory_test.cpp). Such an α is an invalid argument.
TEST(GeometryValidation, AlphaWhoseLog2OverAlphaOverflowsIsRejected) {
  const Pose ego{0, 0, 0}, agent{10, 0, 0};
  EXPECT_INVALID(certified_margin(ego, kCar, agent, kCar, {}, 3.8e-309), "alpha");
  EXPECT_INVALID(certified_margin(ego, kCar, agent, kCar, {}, 1e-320), "alpha");
  EXPECT_INVALID(certified_margin_gradient(ego, kCar, agent, kCar, {}, 1e-309), "alpha");
  // log 2/4e-309 ≈ 1.7e308 is finite: accepted, and h_c tends to the mean of the gaps (6, −2).
  EXPECT_DOUBLE_EQ(certified_margin(ego, kCar, agent, kCar, {}, 4e-309), 2.0);
}

TEST(GeometryValidation, NamesTheOffendingField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Pose ok{0, 0, 0}, far{10, 0, 0};
  EXPECT_INVALID(axis_gaps({nan, 0, 0}, kCar, far, kCar), "ego.x");
  EXPECT_INVALID(sat_margin(ok, kCar, {10, kInf, 0}, kCar), "agent.y");
  EXPECT_INVALID(signed_distance(ok, kCar, {10, 0, -kInf}, kCar), "agent.yaw");
  EXPECT_INVALID(signed_distance(ok, {0, 2}, far, kCar), "ego_box.length");
  EXPECT_INVALID(signed_distance(ok, kCar, far, {4, -1}), "agent_box.width");
  EXPECT_INVALID(sat_margin(ok, kCar, far, {nan, 1}), "agent_box.length");
  EXPECT_INVALID(sat_margin(ok, {std::nextafter(kMaxBoxSize, kInf), 2}, far, kCar),
                 "ego_box.length");
  EXPECT_INVALID(certified_margin(ok, kCar, far, {4, kInf}, {}, 1.0), "agent_box.width");
  EXPECT_INVALID(axis_gaps(ok, kCar, far, kCar, {0, 1.5e6}), "padding.lateral");
  EXPECT_INVALID(sat_margin({std::nextafter(kMaxCoordinate, kInf), 0, 0}, kCar, far, kCar),
                 "ego.x");
  EXPECT_INVALID(signed_distance(ok, kCar, {0, -2e9, 0}, kCar), "agent.y");
  EXPECT_INVALID(axis_gaps(ok, kCar, far, kCar, {-0.1, 0}), "padding.longitudinal");
  EXPECT_INVALID(sat_margin(ok, kCar, far, kCar, {0, nan}), "padding.lateral");
  EXPECT_INVALID(certified_margin(ok, kCar, far, kCar, {}, 0.0), "alpha");
  EXPECT_INVALID(certified_margin(ok, kCar, far, kCar, {}, -1.0), "alpha");
  EXPECT_INVALID(certified_margin(ok, kCar, far, kCar, {}, kInf), "alpha");
  EXPECT_INVALID(certified_margin_gradient(ok, kCar, far, kCar, {}, nan), "alpha");
  EXPECT_INVALID(certified_margin_gradient({0, nan, 0}, kCar, far, kCar, {}, 1), "ego.y");
}

}  // namespace
}  // namespace clearcert
