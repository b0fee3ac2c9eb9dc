#include "posecompass/pipeline/synthetic_dataset.h"

#include "posecompass/image/image_io.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/io/seven_scenes_writer.h"
#include "posecompass/render/renderer.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/synth/gaussian_patches.h"
#include "posecompass/synth/rooms.h"
#include "posecompass/synth/trajectory.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

std::vector<Pose> Path(int frames, uint64_t seed) {
  TrajectoryOptions options;
  options.frames = static_cast<size_t>(frames);
  options.extent = 0.6;
  options.height = 1.4;
  options.height_range = 0.15;
  options.seed = seed;
  return GenerateHandheldTrajectory(options);
}

PoseTable Predictions(const PoseTable& truth, double min_error, double max_error, uint64_t seed) {
  const std::vector<Pose> predicted =
      SimulatePredictions(truth.poses, min_error, max_error, 10.0, seed);
  PoseTable table;
  for (size_t i = 0; i < truth.size(); ++i) table.Add(truth.names[i], predicted[i]);
  return table;
}

}  // namespace

GaussianScene SyntheticRoom(double spacing, uint64_t seed) {
  SplatOptions splat;
  splat.spacing = spacing;
  return MakeGaussians(NoiseRoom(seed), splat);
}

Intrinsics SyntheticCamera(int width, int height) {
  Intrinsics camera;
  camera.fx = camera.fy = 0.82 * width;
  camera.cx = 0.5 * width;
  camera.cy = 0.5 * height;
  camera.width = width;
  camera.height = height;
  return camera;
}

SyntheticDatasetFiles WriteSyntheticSevenScenes(const fs::path& folder,
                                                const SyntheticDatasetOptions& options) {
  SyntheticDatasetFiles files;
  files.dataset = folder / "dataset";
  files.splat = folder / "scene.ply";
  files.camera = folder / "camera.json";
  files.train_predictions = folder / "train_predictions.csv";
  files.test_predictions = folder / "test_predictions.csv";
  CreateDirectories(folder);
  const GaussianScene scene = SyntheticRoom(options.spacing, options.seed);
  WritePly(files.splat, scene);
  const Intrinsics camera = SyntheticCamera(options.width, options.height);
  WriteCameraJson(files.camera, camera);
  const std::vector<SevenScenesSequence> sequences = {
      {Split::kTrain, Path(options.train_frames, options.seed)},
      {Split::kTest, Path(options.test_frames, options.seed + 101)}};
  const PreparedScene prepared(scene);
  Renderer renderer;
  const std::vector<PoseTable> tables = WriteSevenScenesFolder(
      files.dataset, sequences, [&](size_t sequence, size_t frame, const fs::path& path) {
        WritePng(path, renderer.Render(prepared, sequences[sequence].poses[frame], camera).rgb);
      });
  WritePoseTable(files.train_predictions, Predictions(tables[0], 0.02, 0.3, options.seed + 1));
  WritePoseTable(files.test_predictions, Predictions(tables[1], 0.02, 0.2, options.seed + 2));
  return files;
}

}  // namespace posecompass
