// The scene-coordinate network on a scene folder (a demo's `scene/`: dataset/,
// camera.json, reconstruction.ply): training time, median 3D error on the
// training and test frames against the splat's depth, and the median test pose
// error of RANSAC-PnP and of the pretrained head on its maps. Then where the
// maps' error lies: RANSAC-PnP on the exact target maps, and on them with
// independent noise of the network's median 3D error (and on a grid of
// twice the resolution: four times the cells); the network's error
// split into each frame's mean offset and the rest, and along and across the
// true viewing ray; RANSAC-PnP on the training frames' own maps; how near a
// training position PnP's estimates land; and the test frames' errors by
// their distance to the nearest training pose. `--coordinates patch-index`
// measures the patch index instead of the network. `--extra DIR` adds the
// views of a render folder (a run's aligned/<strategy>/, a demo's
// oracle_renders/) to the training frames, with the splat's depth at their
// poses as targets: do synthetic views improve the maps themselves?
// `--refine-frames N` as in `train` (default 5: the network's maps refined
// against the training frames; 0: the network alone, as the figures of
// earlier rounds were measured).
//
//   coordinate_network_bench --scene demo_out/scene [--coordinates network|patch-index]
//                            [--epochs 40] [--refine-epochs 60] [--refine-lr 0.003]
//                            [--threads 2] [--save model.pt | --load model.pt]
//                            [--extra DIR [--extra-count N]] [--refine-frames 5]
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <vector>

#include "bench_errors.h"
#include "posecompass/eval/evaluation.h"
#include "posecompass/geometry/similarity.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/pnp/pnp.h"
#include "posecompass/regressor/any_regressor.h"
#include "posecompass/regressor/common/dataset_images.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/util/stopwatch.h"

namespace posecompass {
namespace {

double Median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  const auto middle = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

// The percentage of values below `limit`.
double Percent(const std::vector<double>& values, double limit) {
  const auto below =
      std::count_if(values.begin(), values.end(), [limit](double v) { return v < limit; });
  return 100.0 * static_cast<double>(below) /
         static_cast<double>(std::max<size_t>(1, values.size()));
}

// Per frame: the translation error (cm) of RANSAC-PnP on `maps`; a frame
// where PnP finds no pose counts as the distance to the training centre.
std::vector<double> PnpErrorsCm(const std::vector<CoordinateMap>& maps,
                                const std::vector<Pose>& truth,
                                const Intrinsics& camera,
                                const Eigen::Vector3d& centre,
                                double threshold_px = PnpOptions{}.inlier_threshold_px) {
  PnpOptions options;
  options.inlier_threshold_px = threshold_px;
  std::vector<double> errors;
  for (size_t i = 0; i < maps.size(); ++i) {
    const CoordinateMap& map = maps[i];
    const PnpResult r =
        SolvePnpFromCells(map.points, map.valid, map.cols, map.rows, camera, map.cell, options);
    const Eigen::Vector3d t = r.found ? r.world_from_cam.translation : centre;
    errors.push_back(100.0 * (t - truth[i].translation).norm());
  }
  return errors;
}

// Where the maps' error lies (see the file comment).
void PrintDiagnosis(const std::vector<CoordinateMap>& test_maps,
                    const std::vector<CoordinateMap>& test_targets,
                    const std::vector<CoordinateMap>& fine_targets,
                    const std::vector<Pose>& test_poses,
                    const std::vector<Pose>& train_poses,
                    const Intrinsics& camera,
                    const Eigen::Vector3d& centre,
                    double median_error_m) {
  const std::vector<double> network = PnpErrorsCm(test_maps, test_poses, camera, centre);
  const std::vector<double> exact = PnpErrorsCm(test_targets, test_poses, camera, centre);
  // Isotropic Gaussian noise whose 3D norm has the network's median: the
  // median of a chi distribution with 3 degrees of freedom is 1.5382 sigma.
  std::mt19937 rng(7);
  std::normal_distribution<float> normal(0.0f, static_cast<float>(median_error_m / 1.5382));
  const auto add_noise = [&](std::vector<CoordinateMap> maps) {
    for (CoordinateMap& map : maps) {
      for (Eigen::Vector3f& p : map.points) {
        p += Eigen::Vector3f(normal(rng), normal(rng), normal(rng));
      }
    }
    return maps;
  };
  // RANSAC's inlier threshold (pixels of the grid's camera) as given, and
  // twice it; the finer grid's camera has twice the focal length, so its
  // thresholds are doubled to keep the same angles.
  const double threshold = PnpOptions{}.inlier_threshold_px;
  const Intrinsics fine_camera = camera.Resized(2 * camera.width, 2 * camera.height);
  const std::vector<CoordinateMap> noisy = add_noise(test_targets);
  const std::vector<CoordinateMap> noisy_fine = add_noise(fine_targets);
  const std::vector<double> independent = PnpErrorsCm(noisy, test_poses, camera, centre);
  const std::vector<double> independent_fine =
      PnpErrorsCm(noisy_fine, test_poses, fine_camera, centre, 2 * threshold);
  const std::vector<double> network_wide =
      PnpErrorsCm(test_maps, test_poses, camera, centre, 2 * threshold);
  const std::vector<double> independent_wide =
      PnpErrorsCm(noisy, test_poses, camera, centre, 2 * threshold);
  const std::vector<double> independent_fine_wide =
      PnpErrorsCm(noisy_fine, test_poses, fine_camera, centre, 4 * threshold);
  // Each frame's error: its mean over the frame's cells (an offset shared by
  // the view) and what is left per cell.
  std::vector<double> offsets, residuals;
  for (size_t i = 0; i < test_maps.size(); ++i) {
    Eigen::Vector3d sum(0, 0, 0);
    int count = 0;
    for (size_t c = 0; c < test_maps[i].size(); ++c) {
      if (!test_maps[i].valid[c] || !test_targets[i].valid[c]) continue;
      sum += (test_maps[i].points[c] - test_targets[i].points[c]).cast<double>();
      ++count;
    }
    if (count == 0) continue;
    const Eigen::Vector3d mean = sum / count;
    offsets.push_back(mean.norm());
    for (size_t c = 0; c < test_maps[i].size(); ++c) {
      if (!test_maps[i].valid[c] || !test_targets[i].valid[c]) continue;
      residuals.push_back(
          ((test_maps[i].points[c] - test_targets[i].points[c]).cast<double>() - mean).norm());
    }
  }
  fmt::print(
      "diagnosis, test pose by RANSAC-PnP (median cm): network maps {:.2f}; the target maps (the "
      "splat's depth) "
      "{:.2f}; exact maps + independent noise of the same median 3D error ({:.3f} m) {:.2f}, "
      "the same on twice the resolution ({} cells a frame) {:.2f}\n"
      "diagnosis, the same with RANSAC's inlier threshold doubled ({} px): network maps {:.2f}; "
      "independent noise {:.2f}, on twice the resolution {:.2f}\n"
      "diagnosis, network 3D error split per test frame: median |mean offset| {:.3f} m, median "
      "per-cell rest {:.3f} m\n",
      Median(network),
      Median(exact),
      median_error_m,
      Median(independent),
      fine_targets.empty() ? 0 : fine_targets[0].size(),
      Median(independent_fine),
      2 * threshold,
      Median(network_wide),
      Median(independent_wide),
      Median(independent_fine_wide),
      Median(offsets),
      Median(residuals));
  // Each cell's error along the true viewing ray (depth) and across it, and
  // the angle it subtends at the true camera centre (what PnP's threshold sees).
  std::vector<double> along, across, angle_deg;
  for (size_t i = 0; i < test_maps.size(); ++i) {
    const Eigen::Vector3d centre_i = test_poses[i].translation;
    for (size_t c = 0; c < test_maps[i].size(); ++c) {
      if (!test_maps[i].valid[c] || !test_targets[i].valid[c]) continue;
      const Eigen::Vector3d target = test_targets[i].points[c].cast<double>();
      const Eigen::Vector3d ray = (target - centre_i).normalized();
      const Eigen::Vector3d error = test_maps[i].points[c].cast<double>() - target;
      along.push_back(std::abs(error.dot(ray)));
      across.push_back((error - error.dot(ray) * ray).norm());
      const Eigen::Vector3d predicted = test_maps[i].points[c].cast<double>() - centre_i;
      angle_deg.push_back(std::acos(std::clamp(predicted.normalized().dot(ray), -1.0, 1.0)) *
                          180.0 / M_PI);
    }
  }
  fmt::print(
      "diagnosis, network 3D error along / across the true ray: median {:.3f} / {:.3f} m; "
      "angle at the true camera centre: median {:.2f} deg (a cell is {:.2f} deg); "
      "cells within 0.5 / 1 / 2 / 3 deg: {:.1f} / {:.1f} / {:.1f} / {:.1f}%\n",
      Median(along),
      Median(across),
      Median(angle_deg),
      2.0 * std::atan(0.5 * test_maps[0].cell / camera.fx) * 180.0 / M_PI,
      Percent(angle_deg, 0.5),
      Percent(angle_deg, 1.0),
      Percent(angle_deg, 2.0),
      Percent(angle_deg, 3.0));
  // By the distance to the nearest training position, in thirds.
  std::vector<std::pair<double, size_t>> by_distance;
  for (size_t i = 0; i < test_poses.size(); ++i) {
    double nearest = 1e30;
    for (const Pose& t : train_poses) {
      nearest = std::min(nearest, (t.translation - test_poses[i].translation).norm());
    }
    by_distance.push_back({nearest, i});
  }
  std::sort(by_distance.begin(), by_distance.end());
  for (int third = 0; third < 3; ++third) {
    const size_t begin = by_distance.size() * third / 3, end = by_distance.size() * (third + 1) / 3;
    std::vector<double> distance, pnp, map_error;
    for (size_t k = begin; k < end; ++k) {
      const size_t i = by_distance[k].second;
      distance.push_back(100.0 * by_distance[k].first);
      pnp.push_back(network[i]);
      map_error.push_back(MedianCoordinateError({test_maps[i]}, {test_targets[i]}));
    }
    fmt::print(
        "diagnosis, test frames {}/3 by distance to the nearest training position (median {:.1f} "
        "cm): median 3D error {:.3f} m, RANSAC-PnP {:.2f} cm\n",
        third + 1,
        Median(distance),
        Median(map_error),
        Median(pnp));
  }
}

int Main(int argc, char** argv) {
  CLI::App app{"Scene-coordinate network figures on a scene folder"};
  std::filesystem::path scene;
  MapTrainingOptions options;
  options.training.threads = 2;
  app.add_option("--scene", scene, "folder with dataset/, camera.json, reconstruction.ply")
      ->required();
  app.add_option("--epochs", options.training.epochs);
  app.add_option("--batch-size", options.training.batch_size);
  app.add_option("--lr", options.training.learning_rate);
  app.add_option("--width", options.width);
  app.add_option("--refine-epochs", options.refine.epochs);
  app.add_option("--refine-lr", options.refine.learning_rate);
  app.add_option("--refine-frames", options.frame_refine.frames);
  app.add_option("--threads", options.training.threads);
  app.add_option("--seed", options.training.seed);
  std::filesystem::path save_path, load_path;
  std::string source = "network";
  app.add_option("--coordinates", source, "network or patch-index");
  app.add_option("--save", save_path, "write the trained model here");
  app.add_option("--load", load_path, "read this model instead of training one");
  std::filesystem::path extra_path;
  size_t extra_count = 0;
  app.add_option("--extra", extra_path, "render folder whose views join the training frames");
  app.add_option("--extra-count", extra_count, "the first N of --extra (0: all)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help
    return app.exit(e);
  }  // any other parse error is one error line (bench_errors.h)
  options.source = ParseCoordinateSource(source, "--coordinates");

  const Intrinsics camera = ReadCamera(scene / "camera.json");
  const GaussianScene splat = ReadScene(scene / "reconstruction.ply");
  const Similarity identity;
  const auto [width, height] = MapInputSize(options.head, camera);
  DatasetOptions train_split;
  DatasetOptions test_split;
  test_split.split = Split::kTest;
  const DatasetImages train = LoadDatasetImages(scene / "dataset", train_split, width, height);
  const DatasetImages test = LoadDatasetImages(scene / "dataset", test_split, width, height);
  DatasetImages fit = train;
  if (!extra_path.empty()) {
    DatasetImages extra = LoadDatasetImages(extra_path, DatasetOptions{}, width, height);
    if (extra_count > 0 && extra_count < extra.size()) {
      std::vector<int> rows(extra_count);
      for (size_t i = 0; i < extra_count; ++i) rows[i] = static_cast<int>(i);
      extra.images = extra.images.Subset(rows);
      extra.names.resize(extra_count);
      extra.poses.resize(extra_count);
    }
    fmt::print("extra views: {} from {}\n", extra.size(), extra_path.string());
    fit.Append(extra);
  }
  MapTrainingReport report;
  const Stopwatch stopwatch;
  MapRegressor regressor =
      load_path.empty()
          ? TrainMapRegressor(fit.images, fit.poses, camera, splat, identity, options, &report)
          : MapRegressor::Load(load_path);
  const double train_seconds = stopwatch.Seconds();
  if (!save_path.empty()) regressor.Save(save_path);
  const int threads = options.training.threads;
  const std::vector<CoordinateMap> test_targets =
      SplatCoordinateTargets(splat, identity, test.poses, regressor.info().camera, threads);
  const Stopwatch maps_watch;
  const std::vector<CoordinateMap> test_maps = regressor.PredictCoordinates(test.images, threads);
  const double map_ms = 1000.0 * maps_watch.Seconds() / static_cast<double>(test.size());
  const double test_error = MedianCoordinateError(test_maps, test_targets);
  std::vector<double> errors;
  for (size_t i = 0; i < test_maps.size(); ++i) {
    for (size_t c = 0; c < test_maps[i].points.size(); ++c) {
      if (test_maps[i].valid[c] == 0 || test_targets[i].valid[c] == 0) continue;
      errors.push_back((test_maps[i].points[c] - test_targets[i].points[c]).norm());
    }
  }
  const std::vector<Frame> test_frames = ReadDataset(scene / "dataset", test_split).frames;
  const auto evaluate = [&](const std::vector<Pose>& predicted) {
    PoseTable table;
    for (size_t i = 0; i < test.size(); ++i) table.Add(test.names[i], predicted[i]);
    return EvaluatePredictions(test_frames, table);
  };
  int failures = 0;
  const std::vector<Pose> pnp_poses = regressor.PredictPnp(test.images, threads, &failures);
  const EvalSummary pnp = evaluate(pnp_poses);
  const EvalSummary head = evaluate(regressor.Predict(test.images, threads));
  fmt::print(
      "frames: {} train, {} test; epochs {}, refine epochs {} (lr {}), width {}, threads {}\n"
      "coordinate network: {:.1f} s ({:.1f} s depth targets), {:.0f} images/s; "
      "test maps {:.1f} ms each\n"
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
      map_ms,
      report.train_error_m,
      test_error,
      Percent(errors, 0.10),
      Percent(errors, 0.25),
      Percent(errors, 0.50),
      pnp.median_translation_cm,
      pnp.median_rotation_deg,
      failures,
      head.median_translation_cm,
      head.median_rotation_deg);
  {
    // Does PnP's estimate land near a training position rather than the truth?
    std::vector<double> estimate_to_train, truth_to_train;
    int snapped = 0;
    for (size_t i = 0; i < pnp_poses.size(); ++i) {
      double e_near = 1e30, t_near = 1e30;
      for (const Pose& t : train.poses) {
        e_near = std::min(e_near, (t.translation - pnp_poses[i].translation).norm());
        t_near = std::min(t_near, (t.translation - test.poses[i].translation).norm());
      }
      const double to_truth = (pnp_poses[i].translation - test.poses[i].translation).norm();
      estimate_to_train.push_back(100 * e_near);
      truth_to_train.push_back(100 * t_near);
      if (e_near < to_truth) ++snapped;
    }
    const std::vector<CoordinateMap> train_maps =
        regressor.PredictCoordinates(train.images, threads);
    const std::vector<CoordinateMap> train_targets =
        SplatCoordinateTargets(splat, identity, train.poses, regressor.info().camera, threads);
    fmt::print(
        "diagnosis, on the training frames: median 3D error {:.3f} m, RANSAC-PnP {:.2f} cm\n",
        MedianCoordinateError(train_maps, train_targets),
        Median(PnpErrorsCm(
            train_maps, train.poses, regressor.info().camera, regressor.info().frame.mean_t)));
    fmt::print(
        "diagnosis, RANSAC-PnP estimate to the nearest training position: median {:.2f} cm (the "
        "truth's: {:.2f} cm); {} of {} estimates nearer a training position than the truth\n",
        Median(estimate_to_train),
        Median(truth_to_train),
        snapped,
        pnp_poses.size());
  }
  const Intrinsics map_camera = regressor.info().camera;
  const std::vector<CoordinateMap> fine_targets =
      SplatCoordinateTargets(splat,
                             identity,
                             test.poses,
                             map_camera.Resized(2 * map_camera.width, 2 * map_camera.height),
                             threads);
  PrintDiagnosis(test_maps,
                 test_targets,
                 fine_targets,
                 test.poses,
                 train.poses,
                 regressor.info().camera,
                 regressor.info().frame.mean_t,
                 test_error);
  return 0;
}

}  // namespace
}  // namespace posecompass

int main(int argc, char** argv) {
  return posecompass::RunReportingErrors(argc, argv, posecompass::Main);
}
