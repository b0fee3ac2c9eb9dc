#include "posecompass/pipeline/demo_scene.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "posecompass/image/image_io.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/io/seven_scenes_writer.h"
#include "posecompass/pipeline/run_config.h"
#include "posecompass/ranking/score_table.h"
#include "posecompass/reconstruct/trainer.h"
#include "posecompass/render/renderer.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/synth/gaussian_patches.h"
#include "posecompass/synth/rooms.h"
#include "posecompass/synth/trajectory.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/statistics.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using Eigen::Vector3d;
using Eigen::Vector3f;

std::vector<Pose> TrainingPath(const DemoSceneOptions& options) {
  TrajectoryOptions trajectory;
  trajectory.frames = static_cast<size_t>(options.train_frames);
  trajectory.extent = 1.2;
  trajectory.height = 1.4;
  trajectory.height_range = 0.2;
  trajectory.seed = options.seed;
  return GenerateHandheldTrajectory(trajectory);
}

// The same curve sampled at other points, moved sideways by test_offset on a
// slow circle and turned 4 degrees about the vertical: near, never on, the path.
std::vector<Pose> TestPath(const DemoSceneOptions& options) {
  TrajectoryOptions trajectory;
  trajectory.frames = static_cast<size_t>(options.test_frames);
  trajectory.extent = 1.2;
  trajectory.height = 1.4;
  trajectory.height_range = 0.2;
  trajectory.seed = options.seed;
  std::vector<Pose> poses = GenerateHandheldTrajectory(trajectory);
  const Eigen::Quaterniond turn(
      Eigen::AngleAxisd(4.0 * std::numbers::pi / 180.0, Vector3d::UnitZ()));
  for (size_t i = 0; i < poses.size(); ++i) {
    const double phase =
        6.0 * std::numbers::pi * static_cast<double>(i) / static_cast<double>(poses.size());
    poses[i].translation += options.test_offset * Vector3d(std::cos(phase), std::sin(phase), 0.0);
    poses[i].rotation = (turn * poses[i].rotation).normalized();
  }
  return poses;
}

}  // namespace

void DemoSceneOptions::Check() const {
  PC_CHECK_INPUT(train_frames >= 2 && test_frames >= 1,
                 "demo scene: need >= 2 training and >= 1 test frames");
  PC_CHECK_INPUT(width >= 8 && height >= 8, "demo scene: frames of at least 8x8 pixels");
  PC_CHECK_INPUT(
      spacing >= 0.01 && spacing <= 0.5, "demo scene: spacing in [0.01, 0.5] m, not {}", spacing);
  effects.Check();
}

DemoScene BuildDemoScene(const DemoSceneOptions& options) {
  options.Check();
  DemoScene demo;
  demo.camera.fx = demo.camera.fy = 0.8 * options.width;
  demo.camera.cx = 0.5 * options.width;
  demo.camera.cy = 0.5 * options.height;
  demo.camera.width = options.width;
  demo.camera.height = options.height;
  const SyntheticScene room = DemoRoom(options.seed);
  SplatOptions splat;
  splat.spacing = options.spacing;
  demo.ground_truth = MakeGaussians(room, splat);
  demo.train = TrainingPath(options);
  demo.test = TestPath(options);
  return demo;
}

DemoSceneFiles WriteDemoScene(const fs::path& folder,
                              const DemoScene& scene,
                              const DemoSceneOptions& options) {
  DemoSceneFiles files;
  files.dataset = folder / "dataset";
  files.ground_truth = folder / "ground_truth.ply";
  files.camera = folder / "camera.json";
  files.train_predictions = folder / "train_predictions.csv";
  CreateDirectories(folder);
  WritePly(files.ground_truth, scene.ground_truth);
  WriteCameraJson(files.camera, scene.camera);
  const PreparedScene prepared(scene.ground_truth);
  Renderer renderer;
  const std::vector<SevenScenesSequence> sequences = {{Split::kTrain, scene.train},
                                                      {Split::kTest, scene.test}};
  const std::vector<PoseTable> tables = WriteSevenScenesFolder(
      files.dataset, sequences, [&](size_t sequence, size_t frame, const fs::path& path) {
        const RenderResult render =
            renderer.Render(prepared, sequences[sequence].poses[frame], scene.camera);
        const uint64_t frame_key = (sequence == 0 ? 0 : scene.train.size()) + frame;
        WritePng(path, CaptureFrame(render.rgb, options.effects, options.seed, frame_key));
      });
  const std::vector<Pose> predicted =
      SimulatePredictions(scene.train, 0.03, 0.4, 8.0, options.seed + 13);
  PoseTable predictions;
  for (size_t i = 0; i < predicted.size(); ++i) predictions.Add(tables[0].names[i], predicted[i]);
  WritePoseTable(files.train_predictions, predictions);
  return files;
}

RunConfig DemoRunConfig(const DemoSceneFiles& files, const fs::path& work, int k) {
  RunConfig config;
  config.work = work;
  config.train = files.dataset;
  config.camera = files.camera;
  config.reconstruct.enabled = true;
  config.reconstruct.init_options.mode = InitMode::kRandom;
  config.reconstruct.options.iterations = 3000;
  config.select.k = k;
  config.select.strategies = {
      Strategy::kNone, Strategy::kRandom, Strategy::kPoseCompass, Strategy::kPoseCompassDiverse};
  config.model.enabled = true;  // baseline, zero-shot difficulty, fine-tunes, predictions
  // The headroom of the comparison (diagnostics that look at the test poses):
  // oracle-splat on the reconstruction's renders at the test poses, aligned
  // like every strategy, and oracle on the ground truth's, unaligned.
  config.oracle.enabled = true;
  config.oracle.ground_truth = files.ground_truth;
  return config;
}

nlohmann::ordered_json ReconstructionCheck(const fs::path& work,
                                           const GaussianScene& ground_truth,
                                           const std::vector<Pose>& test,
                                           const Intrinsics& camera,
                                           size_t max_candidates,
                                           int threads) {
  const PreparedScene truth(ground_truth);
  const PreparedScene reconstruction(ReadScene(work / kReconstructionFile));
  RenderOptions options;
  options.threads = threads;
  Renderer renderer(options);
  const auto psnr_at = [&](const Pose& pose) {
    RenderResult a = renderer.Render(truth, pose, camera);
    RenderResult b = renderer.Render(reconstruction, pose, camera);
    for (float& v : a.rgb.data) v = std::clamp(v, 0.0f, 1.0f);
    return Psnr(b.rgb, a.rgb);
  };
  double test_psnr = 0.0;
  for (const Pose& pose : test) test_psnr += psnr_at(pose);
  const ScoreTable scores = ReadScoreTable(work / "scores.csv");
  const auto& f_gs = scores.raw[kObservability];
  std::vector<double> gs, psnr;
  const size_t n = scores.size();
  const size_t count = std::min(n, max_candidates);
  for (size_t j = 0; j < count && !f_gs.empty(); ++j) {
    const size_t row = j * n / count;
    if (!f_gs[row]) continue;
    gs.push_back(*f_gs[row]);
    psnr.push_back(psnr_at(scores.poses[row]));
  }
  nlohmann::ordered_json check = {
      {"width", camera.width},
      {"height", camera.height},
      {"test_frames", test.size()},
      {"test_psnr_vs_ground_truth",
       test.empty() ? 0.0 : test_psnr / static_cast<double>(test.size())},
      {"candidates", gs.size()},
      {"candidate_psnr_median", psnr.empty() ? 0.0 : Median(psnr)},
      {"spearman_f_gs_psnr", gs.size() >= 2 ? SpearmanCorrelation(gs, psnr) : 0.0}};
  return check;
}

}  // namespace posecompass
