// Pose-space ranking (f_diff + f_nov): the exact k-d tree search against brute
// force, over realistic hand-held trajectories whose orientation varies.
//
//   build/bench/ranking_bench --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <map>

#include "bench_main.h"
#include "posecompass/candidates/candidates.h"
#include "posecompass/ranking/pose_index.h"
#include "posecompass/ranking/ranking.h"
#include "posecompass/synth/trajectory.h"

namespace posecompass {
namespace {

struct Problem {
  std::vector<Pose> training;
  std::vector<std::optional<Pose>> predictions;
  std::vector<Pose> candidates;
};

// N training poses on a hand-held path (about a metre of path per 100 frames, so
// larger sets revisit the region many times) and a pool of `pool` candidates.
const Problem& MakeProblem(size_t n, size_t pool) {
  static std::map<std::pair<size_t, size_t>, Problem> cache;
  auto& problem = cache[{n, pool}];
  if (!problem.training.empty()) return problem;
  TrajectoryOptions trajectory;
  trajectory.frames = n;
  trajectory.loops = std::max(2.0, static_cast<double>(n) / 1000.0);
  problem.training = GenerateHandheldTrajectory(trajectory);
  const auto predicted = SimulatePredictions(problem.training, 0.02, 0.3, 10.0, 1);
  problem.predictions.assign(predicted.begin(), predicted.end());
  CandidateOptions options;
  options.pool_size = static_cast<int>(pool);
  for (const Candidate& c : GenerateCandidates(problem.training, options)) {
    problem.candidates.push_back(c.world_from_cam);
  }
  problem.candidates.resize(pool);
  return problem;
}

double PeakRssMegabytes() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;
}

// Args: training poses, candidates, threads.
void BM_PoseScores(benchmark::State& state) {
  const Problem& problem =
      MakeProblem(static_cast<size_t>(state.range(0)), static_cast<size_t>(state.range(1)));
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism,
                              static_cast<size_t>(state.range(2)));
  for (auto _ : state) {
    const PoseScores scores = ComputePoseScores(
        problem.training, problem.predictions, problem.candidates, PoseScoreOptions{});
    benchmark::DoNotOptimize(scores.f_diff.data());
    state.counters["index_s"] = scores.summary.seconds_index;
    state.counters["query_s"] = scores.summary.seconds_query;
  }
  state.counters["candidates_per_s"] =
      benchmark::Counter(static_cast<double>(problem.candidates.size()) * state.iterations(),
                         benchmark::Counter::kIsRate);
  state.counters["peak_rss_MB"] = PeakRssMegabytes();
}
BENCHMARK(BM_PoseScores)
    ->ArgNames({"train", "pool", "threads"})
    ->Args({4000, 10000, 1})
    ->Args({4000, 10000, 2})
    ->Args({10000, 100000, 2})
    ->Args({100000, 100000, 2})
    ->Args({10000, 1000000, 2})
    ->Args({100000, 1000000, 1})
    ->Args({100000, 1000000, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

// The brute-force baseline: the same k = 32 query over every training pose, for a
// sample of `sample` candidates; `projected_s` scales it to the whole pool.
void BM_BruteForce(benchmark::State& state) {
  const size_t n = static_cast<size_t>(state.range(0));
  const size_t pool = static_cast<size_t>(state.range(1));
  const Problem& problem = MakeProblem(n, pool);
  const size_t sample = std::min<size_t>(pool, static_cast<size_t>(state.range(2)));
  const double sigma_t = ComputeSigmaT(problem.training);
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, 2);
  for (auto _ : state) {
    tbb::parallel_for(size_t{0}, sample, [&](size_t c) {
      auto nearest = BruteForceNearest(problem.training, problem.candidates[c], 32, sigma_t, 1.0);
      benchmark::DoNotOptimize(nearest.data());
    });
  }
  state.counters["sample"] = static_cast<double>(sample);
  state.counters["projected_s"] = benchmark::Counter(
      static_cast<double>(pool) / static_cast<double>(sample) * state.iterations(),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_BruteForce)
    ->ArgNames({"train", "pool", "sample"})
    ->Args({4000, 10000, 10000})
    ->Args({100000, 1000000, 2000})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);

// The tree alone, per query, as the training set grows (k = 32, 2 threads).
void BM_TreeQuery(benchmark::State& state) {
  const size_t n = static_cast<size_t>(state.range(0));
  const Problem& problem = MakeProblem(n, 20000);
  const PoseIndex index(problem.training, ComputeSigmaT(problem.training), 1.0);
  size_t c = 0;
  for (auto _ : state) {
    auto nearest = index.Nearest(problem.candidates[c++ % problem.candidates.size()], 32);
    benchmark::DoNotOptimize(nearest.data());
  }
  state.counters["queries_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_TreeQuery)->ArgName("train")->RangeMultiplier(10)->Range(1000, 100000);

}  // namespace
}  // namespace posecompass

PC_BENCHMARK_MAIN()
