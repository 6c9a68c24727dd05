// `clearcert closed-loop`, timed: the rollouts of every session of one real recording (both
// policies), and the whole default run of the bundled data at 2 threads. The rate that matters
// is replanning steps per second: each step builds a query from the simulated ego state,
// predicts, proposes, selects and executes. Numbers go into docs/benchmarks.md.
//
//   bench_closed_loop [--benchmark_filter=...]   (data: CLEARCERT_DATA_DIR/interaction)
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>

#include "clearcert/replay/closed_loop.hpp"
#include "clearcert/replay/sessions.hpp"
#include "clearcert/replay/tracks.hpp"

namespace clearcert::replay {
namespace {

std::filesystem::path data_dir() {
  const char* env = std::getenv("CLEARCERT_DATA_DIR");
  return std::filesystem::path(env ? env : CLEARCERT_DATA_DIR) / "interaction";
}

// Replanning steps of one rollout: a station is recorded at every step and once more where the
// rollout stops.
std::size_t steps_of(const Rollout& r) { return r.stations.size() - 1; }
std::size_t steps_of(const LoopSession& s) { return steps_of(s.native) + steps_of(s.proposed); }

void BM_ClosedLoopRecording(benchmark::State& state) {
  const Recording rec =
      load_recording(data_dir() / "DR_USA_Roundabout_FT" / "vehicle_tracks_001.csv.gz");
  ClosedLoopConfig config;
  config.tracking = static_cast<TrackingModel>(state.range(0));
  const auto sessions = split_recording(rec, config.replay.scenario.sessions);
  std::size_t steps = 0, native_steps = 0;
  for (auto _ : state) {
    for (const Session& s : sessions) {
      const auto one = roll_out_session(rec, s, config);
      if (!one) continue;
      steps += steps_of(*one);
      native_steps += steps_of(one->native);
    }
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(steps));
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
  state.counters["native_share"] = static_cast<double>(native_steps) / static_cast<double>(steps);
  state.SetLabel(tracking_model_name(config.tracking) + ", 10 sessions, both policies");
}
BENCHMARK(BM_ClosedLoopRecording)
    ->Arg(static_cast<int>(TrackingModel::kKinematicBicycle))
    ->Arg(static_cast<int>(TrackingModel::kExact))
    ->Unit(benchmark::kSecond);

void BM_WholeClosedLoop(benchmark::State& state) {
  ClosedLoopConfig config;
  config.replay.threads = static_cast<std::size_t>(state.range(0));
  std::size_t steps = 0;
  for (auto _ : state) {
    const ClosedLoopResult r = run_closed_loop(data_dir(), config);
    for (const LoopSession& s : r.sessions) steps += steps_of(s);
  }
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
  state.counters["steps"] = static_cast<double>(steps);
}
BENCHMARK(BM_WholeClosedLoop)->Arg(2)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace
}  // namespace clearcert::replay

BENCHMARK_MAIN();
