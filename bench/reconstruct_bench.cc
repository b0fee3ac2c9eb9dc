// Reconstruction speed: whole training iterations (forward, loss, backward,
// Adam, density statistics and control) on 100,000 Gaussians, at 160x120 and
// 320x240, with the time of each part per iteration and backward / forward.
//
// The scene is the shared guitar_full.ply (90,854 trained Gaussians) plus
// 9,146 jittered copies of its first Gaussians; the targets are its own
// renders at 8 orbit poses, so the Gaussian count stays near 100,000 (the
// cap) while density control runs on graphdeco's 30,000-iteration schedule
// (statistics every iteration, densification every 100 after 500).
//
//   reconstruct_bench --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <filesystem>
#include <memory>

#include "bench_main.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/reconstruct/raster.h"
#include "posecompass/reconstruct/trainer.h"
#include "posecompass/scene/scene_io.h"

namespace posecompass {
namespace {

const std::filesystem::path kData = POSECOMPASS_SHARED_DATA;
constexpr size_t kGaussians = 100000;

// The guitar splat padded to kGaussians; empty when the shared data is absent.
const GaussianScene& BenchScene() {
  static const GaussianScene scene = [] {
    GaussianScene s;
    if (!std::filesystem::exists(kData / "splats/guitar_full.ply")) return s;
    s = ReadScene(kData / "splats/guitar_full.ply");
    const size_t original = s.size();
    const size_t k = 3 * static_cast<size_t>(s.sh_coefficients());
    GaussianScene padded = s;
    padded.Resize(kGaussians);
    for (size_t i = original; i < kGaussians; ++i) {
      const size_t from = i - original;
      for (int a = 0; a < 3; ++a) {
        padded.positions[3 * i + a] =
            s.positions[3 * from + a] + 0.003f * static_cast<float>(a + 1);
        padded.log_scales[3 * i + a] = s.log_scales[3 * from + a];
      }
      for (int a = 0; a < 4; ++a) padded.rotations[4 * i + a] = s.rotations[4 * from + a];
      padded.opacity_logits[i] = s.opacity_logits[from];
      for (size_t j = 0; j < k; ++j) padded.sh[i * k + j] = s.sh[from * k + j];
    }
    return padded;
  }();
  return scene;
}

void BM_TrainingIteration(benchmark::State& state) {
  const GaussianScene& scene = BenchScene();
  if (scene.size() == 0) {
    state.SkipWithError("shared data absent (splats/guitar_full.ply)");
    return;
  }
  const int width = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  const bool visible_adam = state.range(2) != 0;
  TrainingViews views;
  views.camera = ReadCamera(kData / "splats/guitar_camera.json").ScaledToWidth(width);
  const PoseTable table = ReadPoseTable(kData / "splats/guitar_orbit.csv");
  RasterOptions raster_options;
  raster_options.threads = threads;
  DifferentiableRasterizer raster(raster_options);
  for (size_t i = 0; i < table.poses.size() && views.poses.size() < 8; i += 4) {
    RasterImages images;
    raster.Forward(scene, scene.sh_degree, table.poses[i], views.camera, &images);
    views.poses.push_back(table.poses[i]);
    views.images.push_back(images.rgb);
  }
  ReconstructOptions options;
  options.iterations = 30000;
  options.max_gaussians = static_cast<int>(kGaussians);
  options.sh_degree = scene.sh_degree;
  options.threads = threads;
  options.visible_adam = visible_adam;
  Reconstruction training(views, scene, options);
  // Warm up past graphdeco's first densification (iteration 500 on this schedule
  // comes later; warm the buffers only).
  for (int i = 0; i < 5; ++i) training.Step();
  const Reconstruction::Timing before = training.timing();
  int iterations = 0;
  for (auto _ : state) {
    training.Step();
    ++iterations;
  }
  const Reconstruction::Timing& after = training.timing();
  const double n = iterations > 0 ? iterations : 1;
  const double forward = (after.forward - before.forward) / n * 1e3;
  const double backward = (after.backward - before.backward) / n * 1e3;
  state.counters["gaussians"] = static_cast<double>(training.scene().size());
  state.counters["forward_ms"] = forward;
  state.counters["loss_ms"] = (after.loss - before.loss) / n * 1e3;
  state.counters["backward_ms"] = backward;
  state.counters["adam_ms"] = (after.optimizer - before.optimizer) / n * 1e3;
  state.counters["density_ms"] = (after.density - before.density) / n * 1e3;
  state.counters["backward_over_forward"] = forward > 0 ? backward / forward : 0.0;
  state.counters["it_per_s"] = benchmark::Counter(iterations, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_TrainingIteration)
    ->ArgNames({"width", "threads", "visible_adam"})
    ->Args({160, 2, 0})
    ->Args({160, 2, 1})
    ->Args({320, 2, 0})
    ->Args({320, 2, 1})
    ->Args({160, 1, 0})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(5.0);

}  // namespace
}  // namespace posecompass

PC_BENCHMARK_MAIN()
