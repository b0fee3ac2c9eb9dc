// Regressor figures: training throughput at 128x96 on 2 threads, the time of a
// 5-epoch head fine-tune on 4,000 real + 4,000 synthetic frames, and the data
// loader's decode + resize rate for 640x480 PNGs.
#include <benchmark/benchmark.h>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <random>
#include <string>

#include "bench_main.h"
#include "posecompass/image/image_io.h"
#include "posecompass/regressor/common/image_cache.h"
#include "posecompass/regressor/common/toy_scene.h"
#include "posecompass/regressor/image/pose_regressor.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

constexpr int kWidth = 128;
constexpr int kHeight = 96;
constexpr int kThreads = 2;

// Random images (timing does not depend on content) and poses along the toy path.
ImageCache RandomImages(int count, std::uint64_t seed) {
  ImageCache cache;
  cache.width = kWidth;
  cache.height = kHeight;
  cache.pixels.resize(static_cast<size_t>(count) * cache.ImageBytes());
  std::mt19937_64 rng(seed);
  for (auto& value : cache.pixels) value = static_cast<std::uint8_t>(rng() >> 56);
  return cache;
}

ModelOptions BenchModel() {
  ModelOptions options;
  options.input_width = kWidth;
  options.input_height = kHeight;
  return options;
}

void BM_TrainThroughput(benchmark::State& state) {
  spdlog::set_level(spdlog::level::warn);
  const int count = 512;
  const ImageCache images = RandomImages(count, 1);
  const std::vector<Pose> poses = ToyTrajectory(count);
  PoseRegressor regressor = PoseRegressor::Create(BenchModel(), poses, 0);
  TrainOptions options;
  options.epochs = 1;
  options.threads = kThreads;
  long long seen = 0;
  for (auto _ : state) {
    regressor.Train(images, poses, options);
    seen += count;
  }
  state.counters["images/s"] =
      benchmark::Counter(static_cast<double>(seen), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_TrainThroughput)->Unit(benchmark::kSecond)->Iterations(2)->UseRealTime();

// Arg 0: cached features (the default, no jitter); 1: jitter, so the frozen
// backbone runs on every image in every epoch.
void BM_Finetune5Epochs4000Plus4000(benchmark::State& state) {
  spdlog::set_level(spdlog::level::warn);
  const int count = 8000;
  const ImageCache images = RandomImages(count, 2);
  const std::vector<Pose> poses = ToyTrajectory(count);
  PoseRegressor regressor = PoseRegressor::Create(BenchModel(), poses, 0);
  TrainOptions options = FinetuneDefaults();
  options.threads = kThreads;
  options.augment = state.range(0) != 0;
  double feature_seconds = 0.0;
  for (auto _ : state)
    feature_seconds += regressor.FinetuneHead(images, poses, options).feature_seconds;
  state.counters["feature_s"] = feature_seconds / static_cast<double>(state.iterations());
  state.counters["images/s"] =
      benchmark::Counter(static_cast<double>(count) * options.epochs * state.iterations(),
                         benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Finetune5Epochs4000Plus4000)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();

void BM_LoadImages640x480(benchmark::State& state) {
  const TempFolder folder("regressor_bench");
  const int count = 64;
  const std::vector<Pose> poses = ToyTrajectory(count);
  std::vector<std::filesystem::path> paths;
  for (int i = 0; i < count; ++i) {
    paths.push_back(folder / ("frame" + std::to_string(i) + ".png"));
    WritePng(paths.back(), RenderToyView(poses[static_cast<size_t>(i)], ToyCamera(640, 480)));
  }
  long long loaded = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(LoadImageCache(paths, kWidth, kHeight));
    loaded += count;
  }
  state.counters["images/s"] =
      benchmark::Counter(static_cast<double>(loaded), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_LoadImages640x480)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace posecompass

PC_BENCHMARK_MAIN()
