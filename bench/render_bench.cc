// Renderer throughput on the shared real splats: ms per frame, blends per
// second and the preprocess / sort / blend split, at several sizes and thread
// counts; plus whole batches of small frames (the observability workload),
// parallel within frames versus across frames.
//
//   render_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "bench_main.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/render/renderer.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/util/stopwatch.h"

namespace posecompass {
namespace {

const std::filesystem::path kData = POSECOMPASS_SHARED_DATA;

struct BenchScene {
  std::string name;
  std::filesystem::path splat, poses, camera;
};

const std::vector<BenchScene>& Scenes() {
  static const std::vector<BenchScene> scenes = {
      {"guitar_full",
       kData / "splats/guitar_full.ply",
       kData / "splats/guitar_orbit.csv",
       kData / "splats/guitar_camera.json"},
      {"guitar_inria_15k",
       kData / "splats/guitar_inria_15k.ply",
       kData / "splats/guitar_orbit.csv",
       kData / "splats/guitar_camera.json"},
      {"garden",
       kData / "garden/garden_points.ply",
       kData / "garden/views.csv",
       kData / "garden/camera.json"},
  };
  return scenes;
}

struct Loaded {
  PreparedScene prepared;
  std::vector<Pose> poses;
  Intrinsics camera;
};

// Loads a scene once; nullptr when the shared data is absent.
const Loaded* Load(const BenchScene& scene) {
  static std::map<std::string, std::unique_ptr<Loaded>> cache;
  auto it = cache.find(scene.name);
  if (it != cache.end()) return it->second.get();
  std::unique_ptr<Loaded> loaded;
  if (std::filesystem::exists(scene.splat) && std::filesystem::exists(scene.poses)) {
    loaded = std::make_unique<Loaded>();
    loaded->prepared = PreparedScene(ReadScene(scene.splat));
    loaded->poses = ReadPoseTable(scene.poses).poses;
    loaded->camera = ReadCamera(scene.camera);
  }
  return (cache[scene.name] = std::move(loaded)).get();
}

// Load(), marking the benchmark skipped when the shared data is absent.
const Loaded* LoadOrSkip(benchmark::State& state, const BenchScene& scene) {
  const Loaded* loaded = Load(scene);
  if (loaded == nullptr)
    state.SkipWithError(("shared data absent: " + scene.splat.string()).c_str());
  return loaded;
}

void ReportSplit(benchmark::State& state, const RenderStats& total, double frames) {
  using benchmark::Counter;
  state.counters["blends/s"] = Counter(static_cast<double>(total.blends), Counter::kIsRate);
  state.counters["blends/frame"] = static_cast<double>(total.blends) / frames;
  state.counters["visible"] = static_cast<double>(total.visible) / frames;
  state.counters["preprocess_ms"] = total.preprocess_ms / frames;
  state.counters["sort_ms"] = total.sort_ms / frames;
  state.counters["blend_ms"] = total.blend_ms / frames;
  state.counters["frame_ms"] = total.total_ms / frames;
}

void Accumulate(RenderStats* total, const RenderStats& frame) {
  total->blends += frame.blends;
  total->visible += frame.visible;
  total->preprocess_ms += frame.preprocess_ms;
  total->sort_ms += frame.sort_ms;
  total->blend_ms += frame.blend_ms;
  total->total_ms += frame.total_ms;
}

// One frame per iteration, cycling through the scene's poses.
void BM_RenderFrame(benchmark::State& state, BenchScene scene, int width, int threads) {
  const Loaded* loaded = LoadOrSkip(state, scene);
  if (loaded == nullptr) return;
  const Intrinsics camera = loaded->camera.ScaledToWidth(width);
  RenderOptions options;
  options.threads = threads;
  Renderer renderer(options);
  RenderResult result;
  RenderStats total;
  size_t frame = 0;
  for (auto _ : state) {
    renderer.Render(loaded->prepared, loaded->poses[frame % loaded->poses.size()], camera, &result);
    Accumulate(&total, result.stats);
    ++frame;
  }
  ReportSplit(state, total, static_cast<double>(frame));
}

// Every pose of the orbit per iteration, as the observability score renders
// its batches.
void BM_RenderBatch(
    benchmark::State& state, BenchScene scene, int width, int threads, BatchParallelism mode) {
  const Loaded* loaded = LoadOrSkip(state, scene);
  if (loaded == nullptr) return;
  const Intrinsics camera = loaded->camera.ScaledToWidth(width);
  RenderOptions options;
  options.threads = threads;
  options.batch = mode;
  Renderer renderer(options);
  size_t frames = 0;
  double seconds = 0.0;
  for (auto _ : state) {
    const Stopwatch stopwatch;
    renderer.RenderEach(
        loaded->prepared, loaded->poses, camera, [&](size_t, const RenderResult& result) {
          benchmark::DoNotOptimize(result.rgb.data.data());
        });
    seconds += stopwatch.Seconds();
    frames += loaded->poses.size();
  }
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["ms/frame"] = 1000.0 * seconds / static_cast<double>(std::max<size_t>(frames, 1));
}

void RegisterAll() {
  for (const BenchScene& scene : Scenes()) {
    const bool garden = scene.name == "garden";
    const std::vector<int> widths =
        garden ? std::vector<int>{648} : std::vector<int>{160, 320, 640};
    for (int width : widths) {
      for (int threads : {1, 2}) {
        const std::string name = "render/" + scene.name + "/w" + std::to_string(width) +
                                 "/threads:" + std::to_string(threads);
        benchmark::RegisterBenchmark(name.c_str(), BM_RenderFrame, scene, width, threads)
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
      }
    }
  }
  const BenchScene& guitar = Scenes()[0];
  for (auto [mode, label] : {std::pair{BatchParallelism::kWithinFrame, "within"},
                             std::pair{BatchParallelism::kAcrossFrames, "across"}}) {
    const std::string name = std::string("batch/guitar_full/w160/threads:2/") + label;
    benchmark::RegisterBenchmark(name.c_str(), BM_RenderBatch, guitar, 160, 2, mode)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  }
}

}  // namespace
}  // namespace posecompass

int main(int argc, char** argv) {
  return posecompass::RunBenchmarks(argc, argv, posecompass::RegisterAll);
}
