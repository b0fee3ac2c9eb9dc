#include "posecompass/regressor/toy_scene.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "posecompass/image/image_io.h"
#include "posecompass/io/render_folder.h"

namespace posecompass {

namespace fs = std::filesystem;

namespace {

constexpr double kHalfSize[3] = {4.0, 3.0, 4.0};  // metres, the room's half extents

// The colour seen on the wall point p (smooth; each wall gets its own tint so
// opposite walls never look alike).
Eigen::Vector3d WallColour(const Eigen::Vector3d& p, int face) {
  static const double kTint[6][3] = {{0.9, 0.3, 0.2},
                                     {0.2, 0.8, 0.3},
                                     {0.3, 0.3, 0.9},
                                     {0.8, 0.8, 0.2},
                                     {0.7, 0.2, 0.8},
                                     {0.2, 0.7, 0.8}};
  const double a = std::sin(1.3 * p.x() + 0.7 * p.y() + 0.4);
  const double b = std::sin(0.9 * p.z() - 1.1 * p.y() + 1.3);
  const double c = std::sin(1.7 * p.x() - 0.8 * p.z() + 2.1);
  Eigen::Vector3d colour;
  for (int k = 0; k < 3; ++k) colour[k] = 0.45 * kTint[face][k] + 0.25;
  colour += 0.15 * Eigen::Vector3d(a, b, c);
  return colour.cwiseMax(0.0).cwiseMin(1.0);
}

// Colour along the ray from `origin` (inside the room) towards `direction`.
Eigen::Vector3d CastRay(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) {
  double best = std::numeric_limits<double>::infinity();
  int face = 0;
  for (int axis = 0; axis < 3; ++axis) {
    if (direction[axis] == 0.0) continue;
    const double bound = direction[axis] > 0 ? kHalfSize[axis] : -kHalfSize[axis];
    const double s = (bound - origin[axis]) / direction[axis];
    if (s > 0 && s < best) {
      best = s;
      face = 2 * axis + (direction[axis] > 0 ? 1 : 0);
    }
  }
  return WallColour(origin + best * direction, face);
}

}  // namespace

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
  Image image(camera.width, camera.height, 3);
  const Eigen::Matrix3d rotation = world_from_cam.RotationMatrix();
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (int sy = 0; sy < 2; ++sy) {
        for (int sx = 0; sx < 2; ++sx) {
          const double u = x + 0.25 + 0.5 * sx;
          const double v = y + 0.25 + 0.5 * sy;
          const Eigen::Vector3d ray_in_cam(
              (u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0);
          sum += CastRay(world_from_cam.translation, rotation * ray_in_cam.normalized());
        }
      }
      for (int c = 0; c < 3; ++c) image.at(x, y, c) = static_cast<float>(sum[c] / 4.0);
    }
  }
  return image;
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
