// Speed of the image maps used by the observability score, at the scoring
// resolution (160x120) and at full 7-Scenes resolution (640x480), and of the
// 3DGS training loss (L1 + D-SSIM with its gradient) from 160x120 to 640x480.
//
//   image_bench [--benchmark_filter=Ssim]
//
// Each figure is per call on one core, except TrainingLossWithGradient (wall
// time on all cores); "items_per_second" counts images.
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>

#include "bench_main.h"
#include "posecompass/image/image_io.h"
#include "posecompass/image/image_maps.h"
#include "posecompass/image/resize.h"
#include "posecompass/image/ssim.h"
#include "posecompass/image/ssim_loss.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

// A smooth pattern with noise, like a render's luminance.
Image TestImage(int width, int height, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.0f, 0.05f);
  Image image(width, height, 1);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const float smooth = 0.5f + 0.3f * std::sin(x * 0.11f) * std::cos(y * 0.07f);
      image.at(x, y) = std::clamp(smooth + noise(rng), 0.0f, 1.0f);
    }
  }
  return image;
}

void SetSize(benchmark::State& state) {
  state.SetItemsProcessed(state.iterations());
  state.counters["pixels"] = static_cast<double>(state.range(0) * state.range(1));
}

void BM_Ssim(benchmark::State& state) {
  const int w = static_cast<int>(state.range(0));
  const int h = static_cast<int>(state.range(1));
  const Image a = TestImage(w, h, 1);
  const Image b = TestImage(w, h, 2);
  for (auto _ : state) benchmark::DoNotOptimize(Ssim(a, b));
  SetSize(state);
}

// SSIM(I+, I0) and SSIM(I-, I0) in one pass, as the observability score needs.
void BM_SsimPairAgainstCenter(benchmark::State& state) {
  const int w = static_cast<int>(state.range(0));
  const int h = static_cast<int>(state.range(1));
  const Image center = TestImage(w, h, 1);
  const Image plus = TestImage(w, h, 2);
  const Image minus = TestImage(w, h, 3);
  for (auto _ : state) benchmark::DoNotOptimize(SsimAgainst(center, {&plus, &minus}));
  SetSize(state);
}

void BM_SsimMap(benchmark::State& state) {
  const int w = static_cast<int>(state.range(0));
  const int h = static_cast<int>(state.range(1));
  const Image a = TestImage(w, h, 1);
  const Image b = TestImage(w, h, 2);
  for (auto _ : state) benchmark::DoNotOptimize(SsimMap(a, b));
  SetSize(state);
}

// A colour render and target for the training loss.
Image ColorTestImage(int width, int height, unsigned seed) {
  const Image gray = TestImage(width, height, seed);
  Image color(width, height, 3);
  for (size_t i = 0; i < gray.data.size(); ++i) {
    for (int c = 0; c < 3; ++c) color.data[i * 3 + c] = gray.data[i] * (0.6f + 0.2f * c);
  }
  return color;
}

// graphdeco's training loss (L1 + D-SSIM, RGB) with its gradient, as one
// training iteration needs it, in the default TBB arena (all cores).
void BM_TrainingLossWithGradient(benchmark::State& state) {
  const int w = static_cast<int>(state.range(0));
  const int h = static_cast<int>(state.range(1));
  const Image render = ColorTestImage(w, h, 1);
  const Image target = ColorTestImage(w, h, 2);
  TrainingLossWorkspace workspace;
  Image gradient;
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        ComputeTrainingLoss(render, target, kGraphdecoLambdaDssim, &gradient, &workspace));
  }
  SetSize(state);
}

// The same on one thread.
void BM_TrainingLossWithGradientOneThread(benchmark::State& state) {
  const tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
  BM_TrainingLossWithGradient(state);
}

// The loss value alone (no gradient), on one thread.
void BM_TrainingLossValueOneThread(benchmark::State& state) {
  const tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
  const int w = static_cast<int>(state.range(0));
  const int h = static_cast<int>(state.range(1));
  const Image render = ColorTestImage(w, h, 1);
  const Image target = ColorTestImage(w, h, 2);
  TrainingLossWorkspace workspace;
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        ComputeTrainingLoss(render, target, kGraphdecoLambdaDssim, nullptr, &workspace));
  }
  SetSize(state);
}

void BM_Sobel(benchmark::State& state) {
  const Image a = TestImage(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)), 1);
  for (auto _ : state) benchmark::DoNotOptimize(SobelMagnitude(a));
  SetSize(state);
}

void BM_LocalEntropy(benchmark::State& state) {
  const Image a = TestImage(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)), 1);
  for (auto _ : state) benchmark::DoNotOptimize(LocalEntropy(a));
  SetSize(state);
}

// The observability maps of one candidate (g_hat, r, h, w and the weighted
// mean), without keeping the per-pixel images.
void BM_ObservabilityMaps(benchmark::State& state) {
  const int w = static_cast<int>(state.range(0));
  const int h = static_cast<int>(state.range(1));
  const Image center = TestImage(w, h, 1);
  const Image plus = TestImage(w, h, 2);
  const Image minus = TestImage(w, h, 3);
  const Image opacity(w, h, 1, 0.9f);
  for (auto _ : state) {
    benchmark::DoNotOptimize(ComputeObservabilityMaps(center, plus, minus, opacity, false));
  }
  SetSize(state);
}

// Everything the score needs per candidate from three luminance images: two
// SSIMs against I0 plus the maps.
void BM_WholeMapSet(benchmark::State& state) {
  const int w = static_cast<int>(state.range(0));
  const int h = static_cast<int>(state.range(1));
  const Image center = TestImage(w, h, 1);
  const Image plus = TestImage(w, h, 2);
  const Image minus = TestImage(w, h, 3);
  const Image opacity(w, h, 1, 0.9f);
  for (auto _ : state) {
    const std::vector<double> ssim = SsimAgainst(center, {&plus, &minus});
    const double s = std::max(0.0, std::min(ssim[0], ssim[1]));
    const ObservabilityMaps maps = ComputeObservabilityMaps(center, plus, minus, opacity, false);
    benchmark::DoNotOptimize(s * maps.weighted_mean);
  }
  SetSize(state);
}

void BM_ResizeArea(benchmark::State& state) {
  const Image a = TestImage(640, 480, 1);
  for (auto _ : state) benchmark::DoNotOptimize(ResizeArea(a, 160, 120));
  state.SetItemsProcessed(state.iterations());
}

void BM_ResizeBilinear(benchmark::State& state) {
  const Image a = TestImage(640, 480, 1);
  for (auto _ : state) benchmark::DoNotOptimize(ResizeBilinear(a, 256, 192));
  state.SetItemsProcessed(state.iterations());
}

// A 640x480 RGB frame written to and read back from a temporary PNG.
Image ColorFrame() { return ColorTestImage(640, 480, 4); }

std::filesystem::path BenchPngPath() {
  static const TempFolder folder("image_bench");
  return folder / "frame.png";
}

void BM_WritePng(benchmark::State& state) {
  const Image color = ColorFrame();
  const std::filesystem::path path = BenchPngPath();
  for (auto _ : state) WritePng(path, color);
  state.SetItemsProcessed(state.iterations());
  state.counters["bytes"] = static_cast<double>(std::filesystem::file_size(path));
  std::filesystem::remove(path);
}

void BM_ReadPng(benchmark::State& state) {
  const std::filesystem::path path = BenchPngPath();
  WritePng(path, ColorFrame());
  for (auto _ : state) benchmark::DoNotOptimize(ReadPng(path));
  state.SetItemsProcessed(state.iterations());
  std::filesystem::remove(path);
}

#define PC_IMAGE_SIZES Args({160, 120})->Args({640, 480})->Unit(benchmark::kMicrosecond)
BENCHMARK(BM_Ssim)->PC_IMAGE_SIZES;
BENCHMARK(BM_SsimPairAgainstCenter)->PC_IMAGE_SIZES;
BENCHMARK(BM_SsimMap)->PC_IMAGE_SIZES;
#define PC_LOSS_SIZES \
  Args({160, 120})->Args({320, 240})->Args({640, 480})->Unit(benchmark::kMillisecond)
BENCHMARK(BM_TrainingLossWithGradient)->PC_LOSS_SIZES->UseRealTime();
BENCHMARK(BM_TrainingLossWithGradientOneThread)->PC_LOSS_SIZES;
BENCHMARK(BM_TrainingLossValueOneThread)->PC_LOSS_SIZES;
BENCHMARK(BM_Sobel)->PC_IMAGE_SIZES;
BENCHMARK(BM_LocalEntropy)->PC_IMAGE_SIZES;
BENCHMARK(BM_ObservabilityMaps)->PC_IMAGE_SIZES;
BENCHMARK(BM_WholeMapSet)->PC_IMAGE_SIZES;
BENCHMARK(BM_ResizeArea)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ResizeBilinear)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_WritePng)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ReadPng)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace posecompass

PC_BENCHMARK_MAIN()
