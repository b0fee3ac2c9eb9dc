// The C++ side of python/bench/bench_overhead.py: the same render and score
// calls as the Python module makes, timed the same way (medians over repeats).
// Usage: overhead_bench SPLAT TRAIN.csv CANDIDATES.csv CAMERA.json FRAMES WIDTH REPEATS
// Prints {"render_s": ..., "score_s": ...} (medians, seconds).
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/ranking/candidate_scores.h"
#include "posecompass/render/renderer.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

template <typename F>
double Seconds(F&& run) {
  const auto start = std::chrono::steady_clock::now();
  run();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

int Run(int argc, char** argv) {
  PC_CHECK_INPUT(argc == 8,
                 "usage: overhead_bench SPLAT TRAIN.csv CANDIDATES.csv CAMERA.json FRAMES WIDTH "
                 "REPEATS");
  const GaussianScene scene = ReadScene(argv[1]);
  const PreparedScene prepared(scene);
  const Dataset train = ReadDataset(argv[2]);
  const PoseTable candidates = ReadPoseTable(argv[3]);
  const Intrinsics camera = ReadCamera(argv[4]).ScaledToWidth(std::stoi(argv[6]));
  const auto frames = static_cast<size_t>(std::stoi(argv[5]));
  const int repeats = std::stoi(argv[7]);
  PC_CHECK_INPUT(frames <= candidates.size(), "FRAMES is more than the candidates");

  // render(splat, poses[:frames], camera, batch=16): batches of 16 into reused buffers.
  const std::vector<Pose> render_poses(candidates.poses.begin(),
                                       candidates.poses.begin() + static_cast<long>(frames));
  Renderer renderer;
  std::vector<RenderResult> results;
  std::vector<double> render_s;
  for (int r = 0; r < repeats + 1; ++r) {
    const double s = Seconds([&] {
      for (size_t begin = 0; begin < frames; begin += 16) {
        const size_t count = std::min<size_t>(16, frames - begin);
        renderer.RenderBatch(
            prepared, std::span<const Pose>(render_poses).subspan(begin, count), camera, &results);
      }
    });
    if (r > 0) render_s.push_back(s);  // the first warms the thread pool and buffers
  }

  // score(train, candidates, difficulty=e): f_diff and f_nov, normalised.
  const std::vector<Pose> training = train.Poses();
  std::vector<std::optional<double>> errors(training.size());
  for (size_t j = 0; j < training.size(); ++j) errors[j] = 0.1 * static_cast<double>(j % 7);
  std::vector<double> score_s;
  for (int r = 0; r < 3 * repeats + 1; ++r) {  // score is short: 3x the repeats
    const double s = Seconds([&] {
      ScoreTable table;
      table.names = candidates.names;
      table.poses = candidates.poses;
      table.sources.assign(candidates.size(), "");
      ScoreRows(training, errors, PoseScoreOptions{}, &table);
    });
    if (r > 0) score_s.push_back(s);
  }
  std::printf("{\"render_s\": %.6f, \"score_s\": %.6f}\n", Median(render_s), Median(score_s));
  return 0;
}

}  // namespace
}  // namespace posecompass

int main(int argc, char** argv) {
  try {
    return posecompass::Run(argc, argv);
  } catch (const posecompass::InputError& error) {
    std::fprintf(stderr, "%s\n", error.what());
    return 1;
  }
}
