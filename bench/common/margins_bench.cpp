#include <benchmark/benchmark.h>

#include "clearcert/geometry.hpp"

static void BM_SignedDistance(benchmark::State& state) {
  const clearcert::Box box{4.0, 2.0};
  for (auto _ : state) {
    benchmark::DoNotOptimize(clearcert::signed_distance({0, 0, 0}, box, {10, 1, 0.3}, box));
  }
}
BENCHMARK(BM_SignedDistance);
BENCHMARK_MAIN();
