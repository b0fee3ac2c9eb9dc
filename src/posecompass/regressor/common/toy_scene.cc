#include "posecompass/regressor/common/toy_scene.h"

#include <fmt/format.h>

#include <cmath>
#include <numbers>

#include "posecompass/image/image_io.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/io/render_folder.h"
#include "posecompass/synth/ray_cast.h"
#include "posecompass/synth/rooms.h"
#include "posecompass/util/files.h"

namespace posecompass {

namespace fs = std::filesystem;

Intrinsics ToyCamera(int width, int height) {
  return Intrinsics{0.9 * width, 0.9 * width, width / 2.0, height / 2.0, width, height};
}

std::vector<Pose> ToyTrajectory(int count) {
  std::vector<Pose> poses;
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  for (int i = 0; i < count; ++i) {
    const double s = static_cast<double>(i) / count;
    Pose pose;
    pose.translation = Eigen::Vector3d(1.2 * std::sin(kTwoPi * s),
                                       0.25 * std::sin(3.0 * kTwoPi * s),
                                       1.0 * std::sin(2.0 * kTwoPi * s + 0.3));
    const double yaw = 0.7 * std::sin(3.0 * kTwoPi * s + 0.5);
    const double pitch = 0.2 * std::sin(5.0 * kTwoPi * s);
    pose.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
                                       Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()));
    poses.push_back(pose);
  }
  return poses;
}

Image RenderToyView(const Pose& world_from_cam, const Intrinsics& camera) {
  static const SyntheticScene room = ColourCodedRoom();
  RayCastOptions options;
  options.samples_per_side = 2;
  return RayCastView(room, world_from_cam, camera, options).rgb;
}

void WriteToyDataset(const fs::path& folder, const ToySceneOptions& options) {
  const Intrinsics camera = ToyCamera(options.width, options.height);
  const std::vector<Pose> trajectory = ToyTrajectory(options.frames);
  RenderFolderWriter splits[2] = {RenderFolderWriter(folder / "train"),
                                  RenderFolderWriter(folder / "test")};
  for (int i = 0; i < options.frames; ++i) {
    const bool test = i % options.test_every == options.test_every / 2;
    const std::string name = fmt::format("frame-{:06d}", i);
    Image image = RenderToyView(trajectory[static_cast<size_t>(i)], camera);
    for (size_t p = 0; p < image.pixels(); ++p) {
      for (int c = 0; c < 3; ++c) {
        float& value = image.data[p * 3 + static_cast<size_t>(c)];
        value = static_cast<float>(options.gain[c] * value + options.offset[c]);
      }
    }
    WritePng(
        splits[test ? 1 : 0].Add(name, trajectory[static_cast<size_t>(i)], RenderImageName(name)),
        image);
  }
  for (const RenderFolderWriter& split : splits) split.Write(&camera);
}

}  // namespace posecompass
