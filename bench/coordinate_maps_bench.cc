// The pose head's pretraining samples: a generated scene (room, objects,
// trajectory, world frame) and one sample (query pose, exact map by ray
// casting, corruption), each a fresh seed per iteration.
//
//   build/bench/coordinate_maps_bench
#include <benchmark/benchmark.h>

#include "bench_main.h"
#include "posecompass/synth/coordinate_maps.h"

namespace posecompass {
namespace {

void BM_MakePretrainingScene(benchmark::State& state) {
  uint64_t seed = 0;
  for (auto _ : state) {
    const PretrainingScene scene = MakePretrainingScene(seed++);
    benchmark::DoNotOptimize(scene.sigma_t);
  }
  state.counters["scenes/s"] = benchmark::Counter(state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_MakePretrainingScene)->Unit(benchmark::kMicrosecond);

// Samples from 16 scenes in turn (the default 160 x 120 / 128 x 96 / 160 x 96
// cameras: 192 to 300 cells).
void BM_MakeHeadSample(benchmark::State& state) {
  std::vector<PretrainingScene> scenes;
  for (uint64_t seed = 0; seed < 16; ++seed) scenes.push_back(MakePretrainingScene(seed));
  uint64_t seed = 0;
  size_t cells = 0;
  for (auto _ : state) {
    const HeadSample sample = MakeHeadSample(scenes[seed % scenes.size()], seed);
    cells += sample.map.size();
    ++seed;
    benchmark::DoNotOptimize(sample.map.points.data());
  }
  state.counters["samples/s"] = benchmark::Counter(state.iterations(), benchmark::Counter::kIsRate);
  state.counters["cells/s"] =
      benchmark::Counter(static_cast<double>(cells), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_MakeHeadSample)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace posecompass

PC_BENCHMARK_MAIN()
