// Stages of `clearcert replay`, timed one by one on a real recording, the parse of every
// recorded site's Lanelet2 map, the closed loop's paired bootstrap, and the whole default replay of
// the bundled data at 1 and 2 threads. Numbers go into docs/benchmarks.md.
//
//   bench_replay [--benchmark_filter=...]   (data: CLEARCERT_DATA_DIR/interaction, or
//                                            $CLEARCERT_DATA_DIR/interaction when set)
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "clearcert/evaluation.hpp"
#include "clearcert/replay/clearance_stats.hpp"
#include "clearcert/replay/lanelet2_reader.hpp"
#include "clearcert/replay/scenario.hpp"
#include "clearcert/replay/study.hpp"
#include "clearcert/rng.hpp"

namespace clearcert::replay {
namespace {

std::filesystem::path data_dir() {
  const char* env = std::getenv("CLEARCERT_DATA_DIR");
  return std::filesystem::path(env ? env : CLEARCERT_DATA_DIR) / "interaction";
}

std::filesystem::path recording_path() {
  return data_dir() / "DR_USA_Roundabout_FT" / "vehicle_tracks_001.csv.gz";
}

const Recording& recording() {
  static const Recording rec = load_recording(recording_path());
  return rec;
}

// The default windows of the recording (one per session).
const std::vector<Window>& windows() {
  static const std::vector<Window> out = [] {
    std::vector<Window> w;
    for (const Session& s : split_recording(recording(), {})) {
      for (auto& x : build_session_windows(recording(), s, {})) w.push_back(std::move(x));
    }
    return w;
  }();
  return out;
}

void BM_Load(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(load_recording(recording_path()));
  state.SetLabel("one recording, 17999 rows");
  state.SetItemsProcessed(state.iterations() * 17999);
}
BENCHMARK(BM_Load)->Unit(benchmark::kMillisecond);

void BM_ScenarioBuild(benchmark::State& state) {
  const auto sessions = split_recording(recording(), {});
  const ScenarioConfig config;
  for (auto _ : state) {
    for (const Session& s : sessions) {
      benchmark::DoNotOptimize(build_session_windows(recording(), s, config));
    }
  }
  state.SetItemsProcessed(state.iterations() * sessions.size());
  state.SetLabel("per window: ego, route, 15 proposals, 1+64 futures, native, outcome");
}
BENCHMARK(BM_ScenarioBuild)->Unit(benchmark::kMillisecond);

void BM_Margins(benchmark::State& state) {
  const ReplayConfig config;
  for (auto _ : state) {
    for (const Window& w : windows()) {
      benchmark::DoNotOptimize(candidate_margins(w.query.problem(), config.margin));
    }
  }
  state.SetItemsProcessed(state.iterations() * windows().size());
  state.SetLabel("per window: 15 candidates x 65 futures x <=12 agents x 41 steps");
}
BENCHMARK(BM_Margins)->Unit(benchmark::kMillisecond);

void BM_Selection(benchmark::State& state) {
  const ReplayConfig config;
  std::vector<CandidateMargins> margins;
  for (const Window& w : windows())
    margins.push_back(candidate_margins(w.query.problem(), config.margin));
  for (auto _ : state) {
    for (std::size_t i = 0; i < windows().size(); ++i) {
      for (const Statistic& st : config.statistics) {
        benchmark::DoNotOptimize(select_from_margins(windows()[i].query.problem(), margins[i],
                                                     {st, config.margin, config.selector}));
      }
    }
  }
  state.SetItemsProcessed(state.iterations() * windows().size());
  state.SetLabel("per window: 3 statistics");
}
BENCHMARK(BM_Selection)->Unit(benchmark::kMicrosecond);

void BM_Realized(benchmark::State& state) {
  const ReplayConfig config;
  for (auto _ : state) {
    for (const Window& w : windows()) {
      const auto& q = w.query;
      benchmark::DoNotOptimize(
          realized_margins(std::span<const Pose>(q.candidates).subspan(0, q.steps), q.ego_box,
                           w.outcome.logged(), config.margin, 0.0));
    }
  }
  state.SetItemsProcessed(state.iterations() * windows().size());
  state.SetLabel("per window: one trajectory vs every logged agent, h_c and d*");
}
BENCHMARK(BM_Realized)->Unit(benchmark::kMicrosecond);

// Every recorded site's Lanelet2 map, parsed as a map-aware replay does once per site.
void BM_ParseRecordedMaps(benchmark::State& state) {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(data_dir() / "maps")) {
    if (entry.path().extension() == ".osm") files.push_back(entry.path());
  }
  std::size_t lanelets = 0;
  for (auto _ : state) {
    lanelets = 0;
    for (const auto& f : files) lanelets += read_lanelet2_map(f).lanelets().size();
  }
  state.SetLabel(std::to_string(files.size()) + " maps, " + std::to_string(lanelets) + " lanelets");
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(files.size()));
}
BENCHMARK(BM_ParseRecordedMaps)->Unit(benchmark::kMillisecond);

// The closed loop's paired bootstrap at 10 000 resamples of 1 000 sessions (no data needed).
void BM_PairedBootstrap(benchmark::State& state) {
  std::vector<double> native, proposed;
  Rng data(17);
  for (int i = 0; i < 1000; ++i) {
    native.push_back(data.uniform(0, 5));
    proposed.push_back(data.uniform(0, 5));
  }
  for (auto _ : state) benchmark::DoNotOptimize(paired_bootstrap(native, proposed, 10000, 4));
  state.SetLabel("1000 sessions, 10000 resamples");
}
BENCHMARK(BM_PairedBootstrap)->Unit(benchmark::kMillisecond);

void BM_WholeReplay(benchmark::State& state) {
  ReplayConfig config;
  config.threads = static_cast<std::size_t>(state.range(0));
  StageTimes times;
  for (auto _ : state) {
    times = {};
    benchmark::DoNotOptimize(run_study(data_dir(), config, {}, &times));
  }
  // Stage totals of the last run, summed over threads.
  state.counters["load_s"] = times.load;
  state.counters["scenario_s"] = times.scenario;
  state.counters["margins_s"] = times.margins;
  state.counters["selection_s"] = times.selection;
  state.counters["realized_s"] = times.realized;
}
BENCHMARK(BM_WholeReplay)->Arg(1)->Arg(2)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace
}  // namespace clearcert::replay

BENCHMARK_MAIN();
