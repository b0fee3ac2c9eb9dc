// Scene reading and writing speed: the shared real scenes (when present) and
// generated ones. Reports Gaussians per second.
#include <benchmark/benchmark.h>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <random>

#include "bench_main.h"
#include "posecompass/scene/scene_io.h"

namespace posecompass {
namespace {

std::filesystem::path Shared(const char* relative) {
  return std::filesystem::path(POSECOMPASS_SHARED_DATA) / relative;
}

void ReadFile(benchmark::State& state, const char* relative) {
  const std::filesystem::path path = Shared(relative);
  if (!std::filesystem::exists(path)) {
    state.SkipWithError("shared data not found");
    return;
  }
  size_t gaussians = 0;
  for (auto _ : state) {
    const GaussianScene scene = ReadScene(path);
    gaussians = scene.size();
    benchmark::DoNotOptimize(scene.positions.data());
  }
  state.counters["gaussians"] = static_cast<double>(gaussians);
  state.counters["gaussians_per_s"] = benchmark::Counter(
      static_cast<double>(gaussians) * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK_CAPTURE(ReadFile, guitar_full_ply, "splats/guitar_full.ply")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(ReadFile, guitar_inria_15k_ply, "splats/guitar_inria_15k.ply")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(ReadFile, garden_points_ply, "garden/garden_points.ply")
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(ReadFile, guitar_spz, "splats/guitar.spz")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(ReadFile, guitar_splat, "splats/guitar.splat")->Unit(benchmark::kMillisecond);

GaussianScene Generated(size_t n, int degree) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  GaussianScene scene;
  scene.sh_degree = degree;
  scene.Resize(n);
  for (auto* values :
       {&scene.positions, &scene.log_scales, &scene.rotations, &scene.opacity_logits, &scene.sh}) {
    for (float& v : *values) v = unit(rng);
  }
  return scene;
}

// A graphdeco PLY of 100,000 Gaussians with SH degree 3, from memory.
void ReadGeneratedPly(benchmark::State& state) {
  const std::string bytes = EncodePly(Generated(100000, 3));
  for (auto _ : state) {
    const GaussianScene scene = ReadPlyFromMemory(bytes, "generated.ply");
    benchmark::DoNotOptimize(scene.sh.data());
  }
  state.counters["gaussians_per_s"] =
      benchmark::Counter(100000.0 * state.iterations(), benchmark::Counter::kIsRate);
  state.counters["MB_per_s"] = benchmark::Counter(
      static_cast<double>(bytes.size()) * state.iterations() / 1e6, benchmark::Counter::kIsRate);
}
BENCHMARK(ReadGeneratedPly)->Unit(benchmark::kMillisecond);

void EncodeGeneratedPly(benchmark::State& state) {
  const GaussianScene scene = Generated(100000, 3);
  for (auto _ : state) {
    const std::string bytes = EncodePly(scene);
    benchmark::DoNotOptimize(bytes.data());
  }
  state.counters["gaussians_per_s"] =
      benchmark::Counter(100000.0 * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(EncodeGeneratedPly)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace posecompass

int main(int argc, char** argv) {
  spdlog::set_level(spdlog::level::warn);
  return posecompass::RunBenchmarks(argc, argv);
}
