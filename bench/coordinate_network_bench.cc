// The scene-coordinate network on a scene folder (a demo's `scene/`: dataset/,
// camera.json, reconstruction.ply): training time, median 3D error on the
// training and test frames against the splat's depth, and the median test pose
// error of RANSAC-PnP and of the pretrained head on its maps.
//
//   coordinate_network_bench --scene demo_out/scene [--epochs 40] [--refine-epochs 60]
//                            [--refine-lr 0.003] [--threads 2]
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <filesystem>
#include <vector>

#include "posecompass/eval/evaluation.h"
#include "posecompass/geometry/similarity.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/regressor/any_regressor.h"
#include "posecompass/regressor/dataset_images.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/util/stopwatch.h"

namespace posecompass {
namespace {

int Main(int argc, char** argv) {
  CLI::App app{"Scene-coordinate network figures on a scene folder"};
  std::filesystem::path scene;
  MapTrainingOptions options;
  options.training = CoordinateTrainingDefaults();
  options.training.threads = 2;
  app.add_option("--scene", scene, "folder with dataset/, camera.json, reconstruction.ply")
      ->required();
  app.add_option("--epochs", options.training.epochs);
  app.add_option("--batch-size", options.training.batch_size);
  app.add_option("--lr", options.training.learning_rate);
  app.add_option("--width", options.width);
  app.add_option("--refine-epochs", options.refine.epochs);
  app.add_option("--refine-lr", options.refine.learning_rate);
  app.add_option("--threads", options.training.threads);
  app.add_option("--seed", options.training.seed);
  CLI11_PARSE(app, argc, argv);

  const Intrinsics camera = ReadCamera(scene / "camera.json");
  const GaussianScene splat = ReadScene(scene / "reconstruction.ply");
  const Similarity identity;
  const auto [width, height] = MapInputSize(options.head);
  DatasetOptions train_split;
  DatasetOptions test_split;
  test_split.split = Split::kTest;
  const DatasetImages train = LoadDatasetImages(scene / "dataset", train_split, width, height);
  const DatasetImages test = LoadDatasetImages(scene / "dataset", test_split, width, height);
  MapTrainingReport report;
  const Stopwatch stopwatch;
  MapRegressor regressor =
      TrainMapRegressor(train.images, train.poses, camera, splat, identity, options, &report);
  const double train_seconds = stopwatch.Seconds();
  const int threads = options.training.threads;
  const std::vector<CoordinateMap> test_targets =
      SplatCoordinateTargets(splat, identity, test.poses, regressor.info().camera, threads);
  const std::vector<CoordinateMap> test_maps = regressor.PredictCoordinates(test.images, threads);
  const double test_error = MedianCoordinateError(test_maps, test_targets);
  std::vector<double> errors;
  for (size_t i = 0; i < test_maps.size(); ++i) {
    for (size_t c = 0; c < test_maps[i].points.size(); ++c) {
      if (test_maps[i].valid[c] == 0 || test_targets[i].valid[c] == 0) continue;
      errors.push_back((test_maps[i].points[c] - test_targets[i].points[c]).norm());
    }
  }
  const auto within = [&errors](double limit) {
    return 100.0 *
           static_cast<double>(std::count_if(
               errors.begin(), errors.end(), [limit](double e) { return e < limit; })) /
           static_cast<double>(std::max<size_t>(1, errors.size()));
  };
  const std::vector<Frame> test_frames = ReadDataset(scene / "dataset", test_split).frames;
  const auto evaluate = [&](const std::vector<Pose>& predicted) {
    PoseTable table;
    for (size_t i = 0; i < test.size(); ++i) table.Add(test.names[i], predicted[i]);
    return EvaluatePredictions(test_frames, table);
  };
  int failures = 0;
  const EvalSummary pnp = evaluate(regressor.PredictPnp(test.images, threads, &failures));
  const EvalSummary head = evaluate(regressor.Predict(test.images, threads));
  fmt::print(
      "frames: {} train, {} test; epochs {}, refine epochs {} (lr {}), width {}, threads {}\n"
      "coordinate network: {:.1f} s ({:.1f} s depth targets), {:.0f} images/s\n"
      "median 3D error: train {:.3f} m, test {:.3f} m; test cells within 10/25/50 cm: "
      "{:.1f}/{:.1f}/{:.1f}%\n"
      "test pose, RANSAC-PnP: {:.2f} cm, {:.2f} deg ({} failures)\n"
      "test pose, pretrained head: {:.2f} cm, {:.2f} deg\n",
      train.size(),
      test.size(),
      options.training.epochs,
      options.refine.epochs,
      options.refine.learning_rate,
      options.width,
      threads,
      train_seconds,
      report.target_seconds,
      report.summary.seconds > 0
          ? static_cast<double>(report.summary.images) / report.summary.seconds
          : 0.0,
      report.train_error_m,
      test_error,
      within(0.10),
      within(0.25),
      within(0.50),
      pnp.median_translation_cm,
      pnp.median_rotation_deg,
      failures,
      head.median_translation_cm,
      head.median_rotation_deg);
  return 0;
}

}  // namespace
}  // namespace posecompass

int main(int argc, char** argv) { return posecompass::Main(argc, argv); }
