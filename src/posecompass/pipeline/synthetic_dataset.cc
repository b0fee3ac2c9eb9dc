#include "posecompass/pipeline/synthetic_dataset.h"

#include <fmt/format.h>

#include "posecompass/image/image_io.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/procedural/procedural_scene.h"
#include "posecompass/render/renderer.h"
#include "posecompass/scene/scene_io.h"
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

// Writes seq-XX frames (pose and colour) and returns their names.
PoseTable WriteSequence(const fs::path& root,
                        const std::string& folder,
                        const std::vector<Pose>& poses,
                        const PreparedScene& scene,
                        const Intrinsics& camera,
                        Renderer* renderer) {
  CreateDirectories(root / folder);
  PoseTable table;
  for (size_t i = 0; i < poses.size(); ++i) {
    const std::string stem = fmt::format("frame-{:06d}", i);
    WriteFileAtomic(root / folder / (stem + ".pose.txt"), PoseMatrixText(poses[i]));
    WritePng(root / folder / (stem + ".color.png"), renderer->Render(scene, poses[i], camera).rgb);
    table.Add(folder + "/" + stem + ".color.png", poses[i]);
  }
  return table;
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
  GaussianScene scene;
  const auto add = [&](Eigen::Vector3d origin,
                       Eigen::Vector3d u,
                       Eigen::Vector3d v,
                       double width,
                       double height,
                       Eigen::Vector3f colour,
                       uint64_t texture_seed) {
    PatchOptions patch;
    patch.origin = origin;
    patch.u_axis = u;
    patch.v_axis = v;
    patch.width = width;
    patch.height = height;
    patch.spacing = spacing;
    AddTexturedPatch(patch, NoiseTexture(colour, 0.25, seed * 16 + texture_seed), &scene);
  };
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX();
  const Eigen::Vector3d y = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  add({-2.5, 2.5, 0.0}, x, z, 5.0, 3.0, {0.85f, 0.7f, 0.5f}, 1);
  add({-2.5, -2.5, 0.0}, x, z, 5.0, 3.0, {0.5f, 0.7f, 0.85f}, 2);
  add({2.5, -2.5, 0.0}, y, z, 5.0, 3.0, {0.6f, 0.85f, 0.55f}, 3);
  add({-2.5, -2.5, 0.0}, y, z, 5.0, 3.0, {0.85f, 0.55f, 0.7f}, 4);
  add({-2.5, -2.5, 0.0}, x, y, 5.0, 5.0, {0.6f, 0.6f, 0.6f}, 5);
  add({-2.5, -2.5, 3.0}, x, y, 5.0, 5.0, {0.9f, 0.9f, 0.85f}, 6);
  return scene;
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
  CreateDirectories(files.dataset);
  const GaussianScene scene = SyntheticRoom(options.spacing, options.seed);
  WritePly(files.splat, scene);
  const Intrinsics camera = SyntheticCamera(options.width, options.height);
  WriteCameraJson(files.camera, camera);
  WriteFileAtomic(files.dataset / "TrainSplit.txt", "sequence1\n");
  WriteFileAtomic(files.dataset / "TestSplit.txt", "sequence2\n");
  const PreparedScene prepared(scene);
  Renderer renderer;
  const PoseTable train = WriteSequence(files.dataset,
                                        "seq-01",
                                        Path(options.train_frames, options.seed),
                                        prepared,
                                        camera,
                                        &renderer);
  const PoseTable test = WriteSequence(files.dataset,
                                       "seq-02",
                                       Path(options.test_frames, options.seed + 101),
                                       prepared,
                                       camera,
                                       &renderer);
  WritePoseTable(files.train_predictions, Predictions(train, 0.02, 0.3, options.seed + 1));
  WritePoseTable(files.test_predictions, Predictions(test, 0.02, 0.2, options.seed + 2));
  return files;
}

}  // namespace posecompass
