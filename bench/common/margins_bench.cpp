// Core library benchmarks (docs/benchmarks.md, "Core library").
//
//  - BM_Pair/*: one pair margin on the same 4096 seeded pairs at 0.5–20 m: h_sat, h_c, d*, and
//    Box2D's b2Distance (single precision) as the reference point.
//  - BM_BatchedKernel: certified_margins on a planning query of the paper's size, in certified
//    pair margins per second.
//  - BM_Box2D_b2Distance_QueryPairs: b2Distance on the kernel's very pairs, for the ratio.
//  - BM_PlanningQuery: the whole per-query core work: one kernel call, then m̂ and the selection
//    for every statistic (nominal, CVaR 0.30, CVaR 0.10).
#include <benchmark/benchmark.h>
#include <box2d/b2_distance.h>
#include <box2d/b2_math.h>
#include <box2d/b2_polygon_shape.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "clearcert/evaluation.hpp"
#include "clearcert/geometry.hpp"
#include "clearcert/trajectory.hpp"

namespace clearcert {
namespace {

constexpr double kPi = std::numbers::pi;
const Box kCar{4.6, 1.9};

// ---- per pair -------------------------------------------------------------------------------

struct PairCase {
  Pose ego;
  Pose agent;
  Box agent_box;
};

// Separated pairs at centre distances typical of traffic, with any relative heading.
std::vector<PairCase> pair_cases() {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> yaw(-kPi, kPi), dist(5.0, 25.0), len(3.5, 12.0);
  std::vector<PairCase> out;
  while (out.size() < 4096) {
    const double bearing = yaw(rng);
    const double r = dist(rng);
    PairCase p{{0, 0, yaw(rng)},
               {r * std::cos(bearing), r * std::sin(bearing), yaw(rng)},
               {len(rng), 2.0}};
    if (signed_distance(p.ego, kCar, p.agent, p.agent_box) > 0.5) out.push_back(p);
  }
  return out;
}

template <class PairMargin>
void run_pairs(benchmark::State& state, PairMargin margin) {
  const std::vector<PairCase> cases = pair_cases();
  for (auto _ : state) {
    for (const PairCase& p : cases) benchmark::DoNotOptimize(margin(p));
  }
  state.counters["pairs_per_s"] = benchmark::Counter(
      static_cast<double>(state.iterations() * cases.size()), benchmark::Counter::kIsRate);
  state.counters["ns_per_pair"] =
      benchmark::Counter(static_cast<double>(state.iterations() * cases.size()) * 1e-9,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_Pair_SatMargin(benchmark::State& state) {
  run_pairs(state, [](const PairCase& p) { return sat_margin(p.ego, kCar, p.agent, p.agent_box); });
}
void BM_Pair_CertifiedMargin(benchmark::State& state) {
  run_pairs(state, [](const PairCase& p) {
    return certified_margin(p.ego, kCar, p.agent, p.agent_box, {}, 10.0);
  });
}
void BM_Pair_SignedDistance(benchmark::State& state) {
  run_pairs(state,
            [](const PairCase& p) { return signed_distance(p.ego, kCar, p.agent, p.agent_box); });
}

// b2Distance alone: shapes, proxies and transforms are built before the timed loop, so only
// the distance query itself is measured (its simplex cache starts empty, as for a new pair).
void BM_Pair_Box2D_b2Distance(benchmark::State& state) {
  const std::vector<PairCase> cases = pair_cases();
  std::vector<b2PolygonShape> shapes(2 * cases.size());
  std::vector<b2DistanceInput> inputs(cases.size());
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const PairCase& p = cases[i];
    shapes[2 * i].SetAsBox(static_cast<float>(kCar.length / 2), static_cast<float>(kCar.width / 2));
    shapes[2 * i + 1].SetAsBox(static_cast<float>(p.agent_box.length / 2),
                               static_cast<float>(p.agent_box.width / 2));
    b2DistanceInput& input = inputs[i];
    input.proxyA.Set(&shapes[2 * i], 0);
    input.proxyB.Set(&shapes[2 * i + 1], 0);
    input.transformA.Set(b2Vec2(static_cast<float>(p.ego.x), static_cast<float>(p.ego.y)),
                         static_cast<float>(p.ego.yaw));
    input.transformB.Set(b2Vec2(static_cast<float>(p.agent.x), static_cast<float>(p.agent.y)),
                         static_cast<float>(p.agent.yaw));
    input.useRadii = false;
  }
  for (auto _ : state) {
    for (const b2DistanceInput& input : inputs) {
      b2SimplexCache cache;
      cache.count = 0;
      b2DistanceOutput output;
      b2Distance(&output, &cache, &input);
      benchmark::DoNotOptimize(output.distance);
    }
  }
  state.counters["pairs_per_s"] = benchmark::Counter(
      static_cast<double>(state.iterations() * inputs.size()), benchmark::Counter::kIsRate);
  state.counters["ns_per_pair"] =
      benchmark::Counter(static_cast<double>(state.iterations() * inputs.size()) * 1e-9,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

BENCHMARK(BM_Pair_SatMargin);
BENCHMARK(BM_Pair_CertifiedMargin);
BENCHMARK(BM_Pair_SignedDistance);
BENCHMARK(BM_Pair_Box2D_b2Distance);

// ---- planning query of the paper's size -----------------------------------------------------

constexpr std::size_t kCandidates = 15, kSteps = 41, kAgents = 12, kSamples = 64;
constexpr double kDt = 0.1;

// A multi-lane road: the ego at 12 m/s, 15 PDM-style proposals (lateral offsets −1, 0, +1 m ×
// speed 0.2…1.0 of the target), 12 agents 2–40 m away in the ego's and the neighbouring lanes,
// with a nominal constant-velocity future and 64 sampled futures (speed and yaw-rate noise).
// Two agents leave the scene part-way and one enters late, so validity masks are exercised.
struct Query {
  std::vector<Pose> ego_poses;
  std::vector<Pose> agent_poses;
  std::vector<Box> boxes;
  std::vector<std::uint8_t> valid;
  PlanningProblem problem;
};

Query paper_size_query() {
  Query q;
  std::mt19937_64 rng(2024);
  const double target = 12.0;
  for (double offset : {-1.0, 0.0, 1.0}) {
    for (double fraction : {0.2, 0.4, 0.6, 0.8, 1.0}) {
      for (std::size_t k = 0; k < kSteps; ++k) {
        const double t = static_cast<double>(k) * kDt;
        const double blend = std::min(1.0, t / 2.0);  // lane-offset manoeuvre over 2 s
        q.ego_poses.push_back({target * fraction * t, offset * blend * blend, 0.05 * offset});
      }
    }
  }
  std::uniform_real_distribution<double> along(-40.0, 40.0), speed(6.0, 16.0), unit(-1.0, 1.0);
  std::uniform_int_distribution<int> lane(-1, 1);
  struct Agent {
    double x, y, v, yaw;
  };
  std::vector<Agent> agents;
  while (agents.size() < kAgents) {
    const double y = 3.5 * lane(rng) + 0.3 * unit(rng);
    const double x = along(rng);
    const double dist = std::hypot(x, y);
    if (dist < 2.0 || dist > 40.0 || (std::abs(y) < 1.0 && std::abs(x) < 6.0)) continue;
    agents.push_back({x, y, speed(rng), 0.05 * unit(rng)});
    q.boxes.push_back({4.0 + 1.5 * (unit(rng) + 1), 1.8 + 0.2 * (unit(rng) + 1)});
  }
  q.valid.assign(kAgents * kSteps, 1);
  for (std::size_t k = 30; k < kSteps; ++k) q.valid[0 * kSteps + k] = q.valid[1 * kSteps + k] = 0;
  for (std::size_t k = 0; k < 10; ++k) q.valid[2 * kSteps + k] = 0;

  std::normal_distribution<double> noise(0.0, 1.0);
  for (std::size_t f = 0; f <= kSamples; ++f) {
    for (const Agent& a : agents) {
      const double accel = f == 0 ? 0.0 : 1.5 * noise(rng);
      const double yaw_rate = f == 0 ? 0.0 : 0.08 * noise(rng);
      double x = a.x, y = a.y, yaw = a.yaw, v = a.v;
      for (std::size_t k = 0; k < kSteps; ++k) {
        q.agent_poses.push_back({x, y, yaw});
        v = std::max(0.0, v + accel * kDt);
        yaw += yaw_rate * kDt;
        x += v * std::cos(yaw) * kDt;
        y += v * std::sin(yaw) * kDt;
      }
    }
  }
  q.problem.candidates = {kCandidates, kSteps, q.ego_poses, kCar};
  q.problem.predicted = {kSamples + 1, kAgents, kSteps, q.agent_poses, q.boxes, q.valid};
  q.problem.step_seconds = kDt;
  return q;
}

double valid_pairs(const Query& q) {
  std::size_t present = 0;
  for (std::uint8_t v : q.valid) present += v != 0;
  return static_cast<double>(kCandidates * (kSamples + 1) * present);
}

void BM_BatchedKernel(benchmark::State& state) {
  const Query q = paper_size_query();
  const MarginParams params{{}, static_cast<double>(state.range(0))};
  std::vector<double> out(kCandidates * (kSamples + 1));
  for (auto _ : state) {
    certified_margins(q.problem.candidates, q.problem.predicted, params, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetLabel(batched_kernel_isa());
  const double pairs = valid_pairs(q) * static_cast<double>(state.iterations());
  state.counters["pair_margins_per_s"] = benchmark::Counter(pairs, benchmark::Counter::kIsRate);
  state.counters["ns_per_pair"] =
      benchmark::Counter(pairs * 1e-9, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_BatchedKernel)->ArgName("alpha")->Arg(10)->Arg(100)->Unit(benchmark::kMicrosecond);

// b2Distance on exactly the kernel's valid pairs of the query above: shapes, proxies and
// transforms are built once, so only the distance queries are timed.
void BM_Box2D_b2Distance_QueryPairs(benchmark::State& state) {
  const Query q = paper_size_query();
  const auto transform = [](const Pose& p) {
    b2Transform t;
    t.Set(b2Vec2(static_cast<float>(p.x), static_cast<float>(p.y)), static_cast<float>(p.yaw));
    return t;
  };
  b2PolygonShape ego_shape;
  ego_shape.SetAsBox(static_cast<float>(kCar.length / 2), static_cast<float>(kCar.width / 2));
  std::vector<b2PolygonShape> agent_shapes(kAgents);
  for (std::size_t j = 0; j < kAgents; ++j) {
    agent_shapes[j].SetAsBox(static_cast<float>(q.boxes[j].length / 2),
                             static_cast<float>(q.boxes[j].width / 2));
  }
  b2DistanceProxy ego_proxy;
  ego_proxy.Set(&ego_shape, 0);
  std::vector<b2DistanceProxy> agent_proxies(kAgents);
  for (std::size_t j = 0; j < kAgents; ++j) agent_proxies[j].Set(&agent_shapes[j], 0);
  std::vector<b2Transform> ego_t, agent_t;
  for (const Pose& p : q.ego_poses) ego_t.push_back(transform(p));
  for (const Pose& p : q.agent_poses) agent_t.push_back(transform(p));
  std::size_t pairs = 0;
  for (auto _ : state) {
    pairs = 0;
    for (std::size_t c = 0; c < kCandidates; ++c) {
      for (std::size_t f = 0; f <= kSamples; ++f) {
        float best = std::numeric_limits<float>::infinity();
        for (std::size_t j = 0; j < kAgents; ++j) {
          for (std::size_t k = 0; k < kSteps; ++k) {
            if (!q.valid[j * kSteps + k]) continue;
            b2DistanceInput input;
            input.proxyA = ego_proxy;
            input.proxyB = agent_proxies[j];
            input.transformA = ego_t[c * kSteps + k];
            input.transformB = agent_t[(f * kAgents + j) * kSteps + k];
            input.useRadii = false;
            b2SimplexCache cache;
            cache.count = 0;
            b2DistanceOutput output;
            b2Distance(&output, &cache, &input);
            best = std::min(best, output.distance);
            ++pairs;
          }
        }
        benchmark::DoNotOptimize(best);
      }
    }
  }
  const double total = static_cast<double>(pairs) * static_cast<double>(state.iterations());
  state.counters["pairs_per_s"] = benchmark::Counter(total, benchmark::Counter::kIsRate);
  state.counters["ns_per_pair"] =
      benchmark::Counter(total * 1e-9, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_Box2D_b2Distance_QueryPairs)->Unit(benchmark::kMillisecond);

void BM_PlanningQuery(benchmark::State& state) {
  const Query q = paper_size_query();
  EvaluationSettings settings;
  const Statistic statistics[] = {
      {StatisticKind::kNominal, 1.0}, {StatisticKind::kCvar, 0.30}, {StatisticKind::kCvar, 0.10}};
  for (auto _ : state) {
    const CandidateMargins margins = candidate_margins(q.problem, settings.margin);
    for (const Statistic& s : statistics) {
      settings.statistic = s;
      benchmark::DoNotOptimize(select_from_margins(q.problem, margins, settings).selection.index);
    }
  }
  state.SetLabel(batched_kernel_isa());
  state.counters["queries_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PlanningQuery)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace clearcert

BENCHMARK_MAIN();
