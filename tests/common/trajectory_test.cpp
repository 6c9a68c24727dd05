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
  // The scalar reference forms Δψ = ψ_B − ψ_A, which at |ψ| ≈ 6e6 rounds by ~1e-9 rad, i.e.
  // ~1e-8 m on boxes of this size: that, not the kernel, sets the tolerance here.
  expect_kernel_matches_definition(s, {{}, 10.0}, 1e-7);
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

}  // namespace
}  // namespace clearcert
