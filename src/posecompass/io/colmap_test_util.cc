#include "posecompass/io/colmap_test_util.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <utility>

#include "posecompass/io/readers.h"
#include "posecompass/util/numbers.h"

namespace posecompass::testing {
namespace {

void Put(std::string* out, std::uint64_t value, size_t size) {
  for (size_t i = 0; i < size; ++i) out->push_back(static_cast<char>((value >> (8 * i)) & 0xff));
}
void PutDouble(std::string* out, double value) {
  std::uint64_t bits;
  std::memcpy(&bits, &value, sizeof bits);
  Put(out, bits, 8);
}

}  // namespace

std::string ColmapCamerasBinary(const std::vector<ColmapCameraRecord>& cameras) {
  std::string out;
  Put(&out, cameras.size(), 8);
  for (const ColmapCameraRecord& camera : cameras) {
    Put(&out, camera.id, 4);
    Put(&out, static_cast<std::uint32_t>(camera.model_id), 4);
    Put(&out, camera.width, 8);
    Put(&out, camera.height, 8);
    for (const double p : camera.params) PutDouble(&out, p);
  }
  return out;
}

std::string ColmapImagesBinary(const std::vector<ColmapImageRecord>& images) {
  std::string out;
  Put(&out, images.size(), 8);
  for (const ColmapImageRecord& image : images) {
    Put(&out, image.id, 4);
    for (const double v : image.cam_from_world) PutDouble(&out, v);
    Put(&out, image.camera_id, 4);
    out += image.name;
    out.push_back('\0');
    Put(&out, image.points2d, 8);
    for (std::uint64_t k = 0; k < image.points2d; ++k) {
      PutDouble(&out, 10.5 + static_cast<double>(k));
      PutDouble(&out, 20.25);
      Put(&out, ~std::uint64_t{0}, 8);  // POINT3D_ID -1: not triangulated
    }
  }
  return out;
}

std::string ColmapPointsBinary(const std::vector<ColmapPointRecord>& points) {
  std::string out;
  Put(&out, points.size(), 8);
  for (const ColmapPointRecord& point : points) {
    Put(&out, point.id, 8);
    for (const double v : point.position) PutDouble(&out, v);
    for (const std::uint8_t c : point.color) Put(&out, c, 1);
    PutDouble(&out, point.error);
    Put(&out, point.track, 8);
    for (std::uint32_t k = 0; k < point.track; ++k) {
      Put(&out, 1, 4);
      Put(&out, k, 4);
    }
  }
  return out;
}

std::string ColmapCamerasText(const std::vector<ColmapCameraRecord>& cameras) {
  std::string text = "# Camera list with one line of data per camera:\n";
  for (const ColmapCameraRecord& camera : cameras) {
    text += fmt::format("{} {} {} {}",
                        camera.id,
                        internal::ColmapModelName(camera.model_id),
                        camera.width,
                        camera.height);
    for (const double p : camera.params) text += fmt::format(" {}", FormatDouble(p));
    text += "\n";
  }
  return text;
}

ColmapImageRecord ColmapImageAt(std::uint32_t id, const Pose& world_from_cam, std::string name) {
  const Pose cam_from_world = world_from_cam.Inverse();
  const Eigen::Quaterniond& q = cam_from_world.rotation;
  const Eigen::Vector3d& t = cam_from_world.translation;
  ColmapImageRecord image;
  image.id = id;
  image.cam_from_world = {q.w(), q.x(), q.y(), q.z(), t.x(), t.y(), t.z()};
  image.name = std::move(name);
  return image;
}

std::string ColmapImagesText(const std::vector<ColmapImageRecord>& images) {
  std::string text = "# Image list with two lines of data per image:\n";
  for (const ColmapImageRecord& image : images) {
    text += std::to_string(image.id);
    for (const double v : image.cam_from_world) text += fmt::format(" {}", FormatDouble(v));
    text += fmt::format(" {} {}\n", image.camera_id, image.name);
    for (std::uint64_t k = 0; k < image.points2d; ++k) {
      text += fmt::format("{}{} 20.25 -1", k == 0 ? "" : " ", FormatDouble(10.5 + k));
    }
    text += "\n";
  }
  return text;
}

std::string ColmapPointsText(const std::vector<ColmapPointRecord>& points) {
  std::string text = "# 3D point list with one line of data per point:\n";
  for (const ColmapPointRecord& point : points) {
    text += std::to_string(point.id);
    for (const double v : point.position) text += fmt::format(" {}", FormatDouble(v));
    for (const std::uint8_t c : point.color) text += fmt::format(" {}", c);
    text += fmt::format(" {}", FormatDouble(point.error));
    for (std::uint32_t k = 0; k < point.track; ++k) text += fmt::format(" 1 {}", k);
    text += "\n";
  }
  return text;
}

ColmapModelRecords SmallColmapModel(int image_count) {
  ColmapModelRecords model;
  model.cameras.push_back({3, 4, 64, 48, {50.5, 49.75, 32.25, 23.5, -0.01, 0.002, 1e-4, -2e-4}});
  model.cameras.push_back({1, 1, 64, 48, {50, 50, 32, 24}});
  for (int i = 0; i < image_count; ++i) {
    // Cameras on a circle of radius 3 looking at the origin.
    const double angle = 0.7 * i + 0.1;
    const Eigen::Vector3d centre(3 * std::cos(angle), 0.2 * i, 3 * std::sin(angle));
    const Eigen::Vector3d z = -centre.normalized();
    const Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized();
    Eigen::Matrix3d world_from_cam;
    world_from_cam << x, z.cross(x), z;
    const Eigen::Quaterniond q(world_from_cam.transpose());
    const Eigen::Vector3d t = -(world_from_cam.transpose() * centre);
    ColmapImageRecord image;
    image.id = static_cast<std::uint32_t>(2 * i + 5);
    image.cam_from_world = {q.w(), q.x(), q.y(), q.z(), t.x(), t.y(), t.z()};
    image.camera_id = i % 3 == 2 ? 1 : 3;
    image.name = fmt::format("frame {:03d}.jpg", i);
    image.points2d = static_cast<std::uint64_t>(i % 3);
    model.images.push_back(image);
  }
  for (int i = 0; i < 5; ++i) {
    ColmapPointRecord point;
    point.id = static_cast<std::uint64_t>(100 + i);
    point.position = {0.1 * i - 0.2, 0.3 / (i + 1), -0.05 * i};
    point.color = {static_cast<std::uint8_t>(50 * i), 255, static_cast<std::uint8_t>(i)};
    point.error = 0.25 * i;
    point.track = static_cast<std::uint32_t>(i % 4);
    model.points.push_back(point);
  }
  return model;
}

}  // namespace posecompass::testing
