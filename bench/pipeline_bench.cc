// The pipeline's own costs: hashing inputs (bytes/s), a whole `posecompass run`
// on the demo room (seconds per stage as counters) and a rerun that skips
// every stage (the price of the manifest check).
#include <benchmark/benchmark.h>

#include <filesystem>

#include "bench_main.h"
#include "posecompass/pipeline/content_hash.h"
#include "posecompass/pipeline/demo_scene.h"
#include "posecompass/pipeline/run_config.h"
#include "posecompass/pipeline/run_pipeline.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

const fs::path& BenchFolder() {
  static const TempFolder folder("pipeline_bench");
  return folder.path();
}

void BM_HashFile(benchmark::State& state) {
  const fs::path file = BenchFolder() / "hash.bin";
  CreateDirectories(BenchFolder());
  std::string bytes(static_cast<size_t>(state.range(0)) << 20, '\0');
  for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>(i * 131 % 251);
  WriteFileAtomic(file, bytes);
  for (auto _ : state) benchmark::DoNotOptimize(HashPath(file));
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) *
                          static_cast<int64_t>(bytes.size()));
}
BENCHMARK(BM_HashFile)->Arg(64)->Unit(benchmark::kMillisecond);

const DemoSceneFiles& DemoFiles() {
  static const DemoSceneFiles files = [] {
    DemoSceneOptions options;
    options.train_frames = 200;
    options.test_frames = 50;
    return WriteDemoScene(BenchFolder() / "demo", BuildDemoScene(options), options);
  }();
  return files;
}

RunConfig BenchConfig() {
  RunConfig config = DemoRunConfig(DemoFiles(), BenchFolder() / "work", 500);
  config.candidates.pool_size = 2000;
  return config;
}

void BM_RunDemoPipeline(benchmark::State& state) {
  const RunConfig config = BenchConfig();
  PipelineSummary summary;
  for (auto _ : state) {
    fs::remove_all(config.work);
    summary = RunPipeline(config);
  }
  for (const StageRecord& stage : summary.stages) state.counters[stage.name + "_s"] = stage.seconds;
}
BENCHMARK(BM_RunDemoPipeline)->Iterations(1)->Unit(benchmark::kSecond);

void BM_RerunSkipsEverything(benchmark::State& state) {
  const RunConfig config = BenchConfig();
  if (!fs::exists(config.work / "report.html")) RunPipeline(config);
  for (auto _ : state) benchmark::DoNotOptimize(RunPipeline(config).Skipped());
}
BENCHMARK(BM_RerunSkipsEverything)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace posecompass

PC_BENCHMARK_MAIN()
