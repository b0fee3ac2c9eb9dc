// Rendering observability over a candidate pool: the guitar (90,854 Gaussians)
// scored at 160x120 from candidates of its orbit, on 1 and 2 threads, with the
// split between the three renders and the image maps.
//
//   build/bench/observability_bench --benchmark_repetitions=3
// The whole 10,000-candidate run through the CLI is scripts/bench_score.sh.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "bench_main.h"
#include "posecompass/candidates/candidates.h"
#include "posecompass/io/dataset.h"
#include "posecompass/observability/observability.h"
#include "posecompass/scene/scene_io.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

const fs::path kSplats = fs::path(POSECOMPASS_SHARED_DATA) / "splats";

struct Guitar {
  PreparedScene scene;
  Intrinsics camera;
  std::vector<Pose> candidates;
};

const Guitar* LoadGuitar() {
  static const Guitar* guitar = []() -> const Guitar* {
    if (!fs::exists(kSplats / "guitar_full.ply")) return nullptr;
    auto* g = new Guitar{PreparedScene(ReadScene(kSplats / "guitar_full.ply")),
                         ReadCamera(kSplats / "guitar_camera.json"),
                         {}};
    const auto orbit = ReadDataset(kSplats / "guitar_orbit.csv").Poses();
    CandidateOptions options;  // the 10,000-candidate pool of `posecompass candidates`
    for (const Candidate& c : GenerateCandidates(orbit, options))
      g->candidates.push_back(c.world_from_cam);
    return g;
  }();
  return guitar;
}

// Args: candidates scored (an evenly spaced subset of the pool), threads.
void BM_Observability(benchmark::State& state) {
  const Guitar* guitar = LoadGuitar();
  if (guitar == nullptr) {
    state.SkipWithError("shared data absent: ../shared/data/splats");
    return;
  }
  const size_t count = static_cast<size_t>(state.range(0));
  std::vector<Pose> poses;
  for (size_t i = 0; i < count; ++i)
    poses.push_back(guitar->candidates[i * guitar->candidates.size() / count]);
  ObservabilityOptions options;
  options.threads = static_cast<int>(state.range(1));
  const ObservabilityScorer scorer(guitar->scene, guitar->camera, Similarity{}, options);
  ObservabilitySummary summary;
  for (auto _ : state) {
    auto scores = scorer.ScoreAll(poses, &summary);
    benchmark::DoNotOptimize(scores.data());
  }
  const double busy = summary.render_seconds + summary.maps_seconds;
  state.counters["candidates_per_s"] = benchmark::Counter(
      static_cast<double>(count) * state.iterations(), benchmark::Counter::kIsRate);
  state.counters["render_share"] = summary.render_seconds / busy;
  state.counters["maps_share"] = summary.maps_seconds / busy;
  state.counters["ms_per_render"] =
      1e3 * summary.render_seconds / (3.0 * static_cast<double>(count));
  state.counters["ms_maps_per_candidate"] = 1e3 * summary.maps_seconds / static_cast<double>(count);
  state.counters["projected_10k_s"] = 10000.0 / (static_cast<double>(count) / summary.seconds);
}
BENCHMARK(BM_Observability)
    ->ArgNames({"candidates", "threads"})
    ->Args({500, 1})
    ->Args({500, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace posecompass

PC_BENCHMARK_MAIN()
