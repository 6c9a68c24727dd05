// trajectory.hpp: trajectory minima, and the batched kernel against the scalar definition.
#include "clearcert/trajectory.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "test_util.hpp"

namespace clearcert {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const Box kCar{4.0, 2.0};

// Owns the arrays that EgoCandidates / AgentFutures view.
struct Scene {
  std::size_t candidates, futures, agents, steps;
  std::vector<Pose> ego_poses, agent_poses;
  std::vector<Box> boxes;
  std::vector<std::uint8_t> valid;  // empty: all present
  Box ego_box = kCar;

  EgoCandidates ego() const { return {candidates, steps, ego_poses, ego_box}; }
  AgentFutures futures_view() const { return {futures, agents, steps, agent_poses, boxes, valid}; }
  bool present(std::size_t j, std::size_t k) const {
    return valid.empty() || valid[j * steps + k] != 0;
  }
  const Pose& agent_pose(std::size_t f, std::size_t j, std::size_t k) const {
    return agent_poses[(f * agents + j) * steps + k];
  }
};

// Random traffic around the ego: agents 1–40 m away (some overlapping the ego), any heading,
// appearing and disappearing; absent poses hold NaN, which must never be read.
Scene random_scene(std::uint64_t seed, std::size_t C, std::size_t F, std::size_t J, std::size_t K) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1), yaw(-std::numbers::pi, std::numbers::pi);
  Scene s{C, F, J, K, {}, {}, {}, {}, kCar};
  for (std::size_t c = 0; c < C; ++c) {
    const double speed = 2 + 12 * unit(rng), heading = 0.3 * (unit(rng) - 0.5);
    for (std::size_t k = 0; k < K; ++k) {
      const double t = 0.1 * static_cast<double>(k);
      s.ego_poses.push_back({500 + speed * t * std::cos(heading),
                             -300 + speed * t * std::sin(heading), heading + 0.01 * t});
    }
  }
  for (std::size_t j = 0; j < J; ++j) s.boxes.push_back({1 + 10 * unit(rng), 1 + 2 * unit(rng)});
  s.valid.assign(J * K, 1);
  for (std::size_t j = 0; j < J; ++j) {
    const double u = unit(rng);
    const std::size_t cut = static_cast<std::size_t>(unit(rng) * static_cast<double>(K));
    for (std::size_t k = 0; k < K; ++k) {
      if (u < 0.2 && k >= cut) s.valid[j * K + k] = 0;  // leaves
      if (u > 0.8 && k < cut) s.valid[j * K + k] = 0;   // appears
      if (u > 0.45 && u < 0.5) s.valid[j * K + k] = 0;  // never present
    }
  }
  for (std::size_t f = 0; f < F; ++f) {
    for (std::size_t j = 0; j < J; ++j) {
      const double r = 1 + 39 * unit(rng), bearing = yaw(rng), v = 15 * unit(rng);
      const double psi = yaw(rng), turn = unit(rng) - 0.5;
      for (std::size_t k = 0; k < K; ++k) {
        const double t = 0.1 * static_cast<double>(k);
        Pose p{500 + r * std::cos(bearing) + v * t * std::cos(psi),
               -300 + r * std::sin(bearing) + v * t * std::sin(psi), psi + turn * t};
        if (!s.valid[j * K + k]) p = {kNaN, kNaN, kNaN};
        s.agent_poses.push_back(p);
      }
    }
  }
  return s;
}

// The scalar definition: min over valid (j, k) of certified_margin.
double brute_force(const Scene& s, std::size_t c, std::size_t f, const MarginParams& m) {
  double best = kInf;
  for (std::size_t j = 0; j < s.agents; ++j) {
    for (std::size_t k = 0; k < s.steps; ++k) {
      if (!s.present(j, k)) continue;
      best =
          std::min(best, certified_margin(s.ego_poses[c * s.steps + k], s.ego_box,
                                          s.agent_pose(f, j, k), s.boxes[j], m.padding, m.alpha));
    }
  }
  return best;
}

void expect_kernel_matches_definition(const Scene& s, const MarginParams& m,
                                      double tolerance = 1e-12) {
  std::vector<double> out(s.candidates * s.futures);
  certified_margins(s.ego(), s.futures_view(), m, out);
  for (std::size_t c = 0; c < s.candidates; ++c) {
    for (std::size_t f = 0; f < s.futures; ++f) {
      const double expected = brute_force(s, c, f, m);
      const double got = out[c * s.futures + f];
      if (expected == kInf) {
        EXPECT_EQ(got, kInf);
      } else {
        EXPECT_NEAR(got, expected, tolerance * std::max(1.0, std::abs(expected)))
            << "c=" << c << " f=" << f << " alpha=" << m.alpha;
      }
    }
  }
}

TEST(CertifiedMargins, EqualsTheScalarMinimumOverValidPairs) {
  // Step counts around the pack widths (2, 4, 8) and the paper's 41.
  const std::size_t steps[] = {1, 3, 7, 8, 9, 13, 41};
  for (std::size_t i = 0; i < std::size(steps); ++i) {
    for (const double alpha : {1e-3, 0.5, 10.0, 100.0, 1e6}) {
      const Scene s = random_scene(100 + i, 3, 5, 7, steps[i]);
      expect_kernel_matches_definition(s, {{}, alpha});
      expect_kernel_matches_definition(s, {{0.4, 0.2}, alpha});
    }
  }
}

TEST(CertifiedMargins, ManyRandomScenesAtPaperShape) {
  for (std::uint64_t seed = 0; seed < 6; ++seed) {
    expect_kernel_matches_definition(random_scene(seed, 15, 9, 12, 41), {{}, 10.0});
  }
}

TEST(CertifiedMargins, NoValidPairIsInfinite) {
  Scene s = random_scene(5, 2, 3, 4, 9);
  s.valid.assign(s.agents * s.steps, 0);
  std::vector<double> out(6, 0.0);
  certified_margins(s.ego(), s.futures_view(), {}, out);
  for (double v : out) EXPECT_EQ(v, kInf);
  // No agents at all: the scratch arrays are empty (the fuzzer found a null pointer offset
  // here under clang's UBSan, which GCC's does not report; tests/fuzz keeps that input).
  Scene empty = random_scene(6, 2, 1, 0, 5);
  std::vector<double> none(2, 0.0);
  certified_margins(empty.ego(), empty.futures_view(), {}, none);
  EXPECT_EQ(none[0], kInf);
  EXPECT_EQ(none[1], kInf);
}

TEST(CertifiedMargins, AgentsAppearingAndDisappearingCountOnlyWhilePresent) {
  // One agent that would collide at step 0 but only exists from step 2 on, at 6 m.
  Scene s{1,
          1,
          1,
          3,
          {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}},
          {{0, 0, 0}, {kNaN, 0, 0}, {10, 0, 0}},
          {kCar},
          {0, 0, 1},
          kCar};
  s.agent_poses[0] = {1, 0, 0};  // overlapping, but absent
  std::vector<double> out(1);
  certified_margins(s.ego(), s.futures_view(), {{}, 10.0}, out);
  EXPECT_NEAR(out[0], 6 - std::numbers::ln2 / 10, 1e-12);
}

TEST(CertifiedMargins, MapCoordinatesFarFromTheOrigin) {
  // UTM-like coordinates: the single-precision pruning pass works relative to the ego.
  Scene utm = random_scene(12, 4, 6, 8, 41);
  for (Pose& p : utm.ego_poses) p.x += 5.4e6, p.y += 3.2e5;
  for (Pose& p : utm.agent_poses) p.x += 5.4e6, p.y += 3.2e5;
  expect_kernel_matches_definition(utm, {{}, 10.0});
  // An agent 2000 km away turns that pass off for its future; the result must not change.
  Scene far = random_scene(13, 4, 6, 8, 41);
  for (std::size_t k = 0; k < far.steps; ++k) {
    Pose& p = far.agent_poses[(2 * far.agents + 3) * far.steps + k];  // future 2, agent 3
    if (!std::isnan(p.x)) p.x += 2e6;
  }
  expect_kernel_matches_definition(far, {{}, 10.0});
  expect_kernel_matches_definition(far, {{0.3, 0.3}, 1e-3});
}

TEST(CertifiedMargins, YawsOutsideThePackedTrigonometryRange) {
  Scene s = random_scene(8, 2, 2, 3, 11);
  for (Pose& p : s.agent_poses) {
    if (!std::isnan(p.yaw)) p.yaw += 2e6 * std::numbers::pi;  // same heading, huge angle
  }
  for (Pose& p : s.ego_poses) p.yaw -= 4e5;
  // The scalar reference rotates by each pose's own cos/sin, as the kernel does (it once formed
  // Δψ = ψ_B − ψ_A, which at |ψ| ≈ 6e6 rounds by ~1e-9 rad and needed a tolerance of 1e-7).
  expect_kernel_matches_definition(s, {{}, 10.0});
}

TEST(CertifiedMargins, ReportsTheInstructionSetItRuns) {
  const std::string isa = batched_kernel_isa();
  EXPECT_TRUE(isa == "avx512" || isa == "avx2" || isa == "baseline") << isa;
  if (const char* cap = std::getenv("CLEARCERT_KERNEL_ISA")) {
    if (std::string(cap) == "baseline") {
      EXPECT_EQ(isa, "baseline");
    }
    if (std::string(cap) == "avx2") {
      EXPECT_NE(isa, "avx512");
    }
  }
}

// Pass 0 has two loop shapes, picked by the number of candidates and steps: candidates in
// the pack lanes (many candidates, e.g. the paper's 15 × 41) and steps in the lanes (few
// candidates, many steps). Both only prune, so each candidate's margins must come out the
// same, to the bit, whether it is computed with the others or alone.
void expect_same_bits_one_candidate_at_a_time(const Scene& s, const MarginParams& m) {
  std::vector<double> all(s.candidates * s.futures);
  certified_margins(s.ego(), s.futures_view(), m, all);
  for (std::size_t c = 0; c < s.candidates; ++c) {
    const EgoCandidates one{1, s.steps, std::span(s.ego_poses).subspan(c * s.steps, s.steps),
                            s.ego_box};
    std::vector<double> alone(s.futures);
    certified_margins(one, s.futures_view(), m, alone);
    for (std::size_t f = 0; f < s.futures; ++f) {
      EXPECT_EQ(all[c * s.futures + f], alone[f]) << "c=" << c << " f=" << f;
    }
  }
}

TEST(CertifiedMargins, BothLoopShapesGiveTheSameBits) {
  const std::size_t shapes[][2] = {{15, 41}, {16, 41}, {17, 9}, {33, 41}, {15, 1}, {2, 41}};
  for (std::size_t i = 0; i < std::size(shapes); ++i) {
    const Scene s = random_scene(300 + i, shapes[i][0], 4, 9, shapes[i][1]);
    for (const double alpha : {1e-3, 10.0, 1e6}) {
      expect_kernel_matches_definition(s, {{0.2, 0.1}, alpha});
      expect_same_bits_one_candidate_at_a_time(s, {{0.2, 0.1}, alpha});
    }
  }
}

// Adversarial for the pruning. The pair of lowest h_sat need not hold the lowest h_c: with
// aligned 4 × 2 boxes, an agent P diagonally off the ego with h_s = h_d = g has h_c = g, while
// an agent Q beside it with h_d = g + δ and h_s ≪ h_d has h_c = g + δ − log2/α. So with δ just
// below log2/α, Q holds the minimum although its h_sat is larger, and pass 0 must keep pairs
// up to its threshold (nearest + 2·float error + log2/α), not less. Each candidate has its own
// P and Q (δ per future: just below, at, just above log2/α, and well inside), and candidates
// are spaced up to 4e5 m from the origin of the single-precision pass (the first ego pose),
// where rounding in single precision is centimetres, so that its error term matters too.
TEST(CertifiedMargins, NearTiesAtThePruningThresholds) {
  const std::size_t C = 15, K = 9, F = 6;
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> jitter(-1e-3, 1e-3);
  for (const double spacing : {0.0, 30.0, 3e4}) {
    for (const double alpha : {10.0, 1e3}) {
      const double slack = std::numbers::ln2 / alpha;
      const double deltas[F] = {slack * (1 - 1e-6), slack * (1 - 1e-3), slack,
                                slack * (1 + 1e-6), slack / 2,          slack * (1 - 1e-2)};
      Scene s{C, F, 2 * C, K, {}, {}, {}, {}, kCar};
      for (std::size_t c = 0; c < C; ++c) {
        const double x0 = 5.4e6 + spacing * static_cast<double>(c), y0 = 3.2e5 - spacing * 0.3;
        for (std::size_t k = 0; k < K; ++k) {
          s.ego_poses.push_back({x0 + 1.2 * static_cast<double>(k), y0 + jitter(rng), 0.0});
        }
      }
      s.boxes.assign(2 * C, kCar);
      for (std::size_t f = 0; f < F; ++f) {
        for (std::size_t j = 0; j < 2 * C; ++j) {
          for (std::size_t k = 0; k < K; ++k) {
            const Pose& e = s.ego_poses[(j / 2) * K + k];
            const double g = 1 + 0.01 * static_cast<double>(k);  // the gap, changing over time
            // P (even j) diagonally off the ego, h_s = h_d = g; Q (odd j) beside it, h_d = g + δ.
            if (j % 2 == 0) {
              s.agent_poses.push_back({e.x + 4 + g, e.y + 2 + g, 0.0});
            } else {
              s.agent_poses.push_back({e.x + jitter(rng), e.y - 2 - g - deltas[f], 0.0});
            }
          }
        }
      }
      const MarginParams m{{}, alpha};
      expect_kernel_matches_definition(s, m);
      expect_same_bits_one_candidate_at_a_time(s, m);
    }
  }
}

// Candidates in the lanes with the single-precision pass off for one future (an agent
// 2000 km away): that future goes through the exact pass over every pair.
TEST(CertifiedMargins, CandidatesInLanesWithThePassOff) {
  Scene far = random_scene(14, 15, 4, 8, 41);
  for (std::size_t k = 0; k < far.steps; ++k) {
    Pose& p = far.agent_poses[(1 * far.agents + 5) * far.steps + k];  // future 1, agent 5
    if (!std::isnan(p.x)) p.y -= 2e6;
  }
  expect_kernel_matches_definition(far, {{}, 10.0});
  expect_kernel_matches_definition(far, {{0.3, 0.3}, 1e-3});
}

TEST(TrajectoryMargins, AreMinimaOverValidPairsAndKeepLemma1) {
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    const Scene s = random_scene(200 + seed, 1, 1, 6, 17);
    const MarginParams m{{0.2, 0.1}, 5.0};
    const double h_c = trajectory_certified_margin(s.ego_poses, kCar, s.futures_view(), m);
    const double h_sat = trajectory_sat_margin(s.ego_poses, kCar, s.futures_view(), m.padding);
    const double d = trajectory_signed_distance(s.ego_poses, kCar, s.futures_view());
    EXPECT_EQ(h_c, brute_force(s, 0, 0, m));
    double sat_ref = kInf, d_ref = kInf;
    for (std::size_t j = 0; j < s.agents; ++j) {
      for (std::size_t k = 0; k < s.steps; ++k) {
        if (!s.present(j, k)) continue;
        sat_ref = std::min(sat_ref, sat_margin(s.ego_poses[k], kCar, s.agent_pose(0, j, k),
                                               s.boxes[j], m.padding));
        d_ref = std::min(d_ref,
                         signed_distance(s.ego_poses[k], kCar, s.agent_pose(0, j, k), s.boxes[j]));
      }
    }
    EXPECT_EQ(h_sat, sat_ref);
    EXPECT_EQ(d, d_ref);
    EXPECT_LE(h_c, h_sat);
    EXPECT_LE(h_sat, d);
  }
}

TEST(TrajectoryValidation, NamesTheOffendingElement) {
  const Scene s = random_scene(9, 2, 2, 3, 4);
  std::vector<double> out(4);
  {
    Scene bad = s;
    bad.ego_poses[5].yaw = kInf;  // candidate 1, step 1
    EXPECT_INVALID(certified_margins(bad.ego(), bad.futures_view(), {}, out),
                   "candidates[1].poses[1].yaw");
  }
  {
    Scene bad = s;
    bad.valid.assign(bad.agents * bad.steps, 1);
    bad.agent_poses[(1 * 3 + 2) * 4 + 3] = {0, kNaN, 0};  // future 1, agent 2, step 3
    for (Pose& p : bad.agent_poses) {
      if (std::isnan(p.x)) p = {1, 1, 1};
    }
    bad.agent_poses[(1 * 3 + 2) * 4 + 3] = {0, kNaN, 0};
    std::vector<double> before(4, 42.0);
    EXPECT_INVALID(certified_margins(bad.ego(), bad.futures_view(), {}, before),
                   "futures[1].agents[2].poses[3].y");
    for (double v : before) EXPECT_EQ(v, 42.0);  // nothing half-written
  }
  {
    Scene bad = s;
    bad.boxes[1].width = 0;
    EXPECT_INVALID(certified_margins(bad.ego(), bad.futures_view(), {}, out),
                   "agents[1].box.width");
  }
  {
    Scene bad = s;
    bad.ego_box.length = -4;
    EXPECT_INVALID(certified_margins(bad.ego(), bad.futures_view(), {}, out), "ego_box.length");
  }
  EXPECT_INVALID(certified_margins(s.ego(), s.futures_view(), {{-1, 0}, 10}, out),
                 "padding.longitudinal");
  EXPECT_INVALID(certified_margins(s.ego(), s.futures_view(), {{}, 0.0}, out), "alpha");
  std::vector<double> small(3);
  EXPECT_INVALID(certified_margins(s.ego(), s.futures_view(), {}, small), "out");
  {
    AgentFutures a = s.futures_view();
    a.poses = a.poses.subspan(1);
    EXPECT_INVALID(certified_margins(s.ego(), a, {}, out), "agents.poses");
    AgentFutures b = s.futures_view();
    b.boxes = b.boxes.subspan(1);
    EXPECT_INVALID(certified_margins(s.ego(), b, {}, out), "agents.boxes");
    AgentFutures v = s.futures_view();
    v.valid = v.valid.subspan(2);
    EXPECT_INVALID(certified_margins(s.ego(), v, {}, out), "agents.valid");
  }
  {
    EgoCandidates e = s.ego();
    e.poses = e.poses.subspan(1);
    EXPECT_INVALID(certified_margins(e, s.futures_view(), {}, out), "candidates.poses");
    EgoCandidates none = s.ego();
    none.count = 0;
    none.poses = {};
    EXPECT_INVALID(certified_margins(none, s.futures_view(), {}, out), "candidates");
  }
  {
    const Scene other = random_scene(9, 2, 2, 3, 5);
    std::vector<double> o(4);
    EXPECT_INVALID(certified_margins(s.ego(), other.futures_view(), {}, o), "agents.steps");
    EXPECT_INVALID(trajectory_signed_distance(std::span(s.ego_poses).first(3), kCar,
                                              random_scene(9, 1, 1, 3, 4).futures_view()),
                   "agents.steps");
  }
  EXPECT_INVALID(trajectory_sat_margin(std::span(s.ego_poses).first(4), kCar, s.futures_view()),
                 "agents.futures");
}

// Audit3 D8: the single-trajectory functions named the fields of the batched kernel's input
// (candidates.steps for an empty trajectory, candidates[0].poses[k] for a bad pose), which
// their callers do not have.
TEST(TrajectoryValidation, TheSingleTrajectoryFormsNameTheirOwnArguments) {
  const Scene s = random_scene(9, 1, 1, 3, 4);
  const AgentFutures none{1, 0, 0, {}, {}, {}};
  EXPECT_INVALID(trajectory_signed_distance({}, kCar, none), "ego");
  EXPECT_INVALID(trajectory_certified_margin({}, kCar, none, {}), "ego");
  std::vector<Pose> ego = s.ego_poses;
  ego[2].yaw = kNaN;
  EXPECT_INVALID(trajectory_sat_margin(ego, kCar, s.futures_view()), "ego[2].yaw");
  EXPECT_INVALID(trajectory_certified_margin(s.ego_poses, {4, 0}, s.futures_view(), {}),
                 "ego_box.width");
}

// Audit3 D5: with α = 1e-309 the kernel counted an absent step (and the padding steps) at the
// neutral pose they hold, h_c = −3 against the scalar minimum over present pairs, 22. At the
// smallest α it accepts, the two agree.
TEST(TrajectoryValidation, AlphaWhoseLog2OverAlphaOverflowsIsRejected) {
  const std::vector<Pose> ego = {{100, 0, 0}, {101, 0, 0}, {102, 0, 0}};
  const std::vector<Pose> agent = {{150, 0, 0}, {151, 0, 0}, {152, 0, 0}};
  const std::vector<Box> boxes = {kCar};
  const std::vector<std::uint8_t> valid = {1, 0, 1};
  const AgentFutures futures{1, 1, 3, agent, boxes, valid};
  double h_c = 0;
  EXPECT_INVALID(certified_margins({1, 3, ego, kCar}, futures, {{}, 1e-309}, {&h_c, 1}), "alpha");
  EXPECT_INVALID(trajectory_certified_margin(ego, kCar, futures, {{}, 1e-309}), "alpha");
  certified_margins({1, 3, ego, kCar}, futures, {{}, 4e-309}, {&h_c, 1});
  EXPECT_EQ(h_c, trajectory_certified_margin(ego, kCar, futures, {{}, 4e-309}));
  EXPECT_DOUBLE_EQ(h_c, 22.0);  // the mean of h_s = 46 and h_d = −2 at steps 0 and 2
}

// Audit3 D3: in std::size_t, count × steps = 2^63 · 2 wraps to 0, so an empty span passed the
// shape check and the kernel read the first pose of it (a segmentation fault). Each product a
// shape check forms must fail, naming the span, when it overflows.
TEST(TrajectoryValidation, ShapesWhoseElementCountOverflowsAreRejected) {
  constexpr std::size_t kHalf = std::size_t{1} << 63;
  const std::vector<Pose> ego(4, Pose{0, 0, 0});
  const std::vector<Box> one_box = {kCar};
  std::vector<double> out;
  const AgentFutures no_agents{2, 0, 2, {}, {}, {}};
  EXPECT_INVALID(certified_margins({kHalf, 2, {}, kCar}, no_agents, {}, out), "candidates.poses");
  // futures × agents × steps = 2^63 · 1 · 2 poses.
  const AgentFutures wrapped_futures{kHalf, 1, 2, {}, one_box, {}};
  EXPECT_INVALID(certified_margins({2, 2, ego, kCar}, wrapped_futures, {}, out), "agents.poses");
  // No agents in 2^63 futures is a valid shape, but 2 candidates × 2^63 futures is no `out`.
  const AgentFutures many_futures{kHalf, 0, 2, {}, {}, {}};
  EXPECT_INVALID(certified_margins({2, 2, ego, kCar}, many_futures, {}, out), "out");
}

}  // namespace
}  // namespace clearcert
