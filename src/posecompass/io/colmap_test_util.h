// Fixtures for the COLMAP reader tests: a small model written as COLMAP's
// binary files (cameras.bin, images.bin, points3D.bin) and as the text files
// of the same content, numbers as shortest round-trip decimals so that both
// hold the same doubles.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "posecompass/geometry/pose.h"

namespace posecompass::testing {

struct ColmapCameraRecord {
  std::uint32_t id = 1;
  std::int32_t model_id = 1;  // COLMAP's MODEL_ID: 0 SIMPLE_PINHOLE, 1 PINHOLE, ...
  std::uint64_t width = 640;
  std::uint64_t height = 480;
  std::vector<double> params;  // as many as the model takes
};

struct ColmapImageRecord {
  std::uint32_t id = 1;
  std::array<double, 7> cam_from_world{1, 0, 0, 0, 0, 0, 0};  // QW QX QY QZ TX TY TZ
  std::uint32_t camera_id = 1;
  std::string name;
  std::uint64_t points2d = 0;  // made-up observations (X, Y, POINT3D_ID -1)
};

struct ColmapPointRecord {
  std::uint64_t id = 1;
  std::array<double, 3> position{0, 0, 0};
  std::array<std::uint8_t, 3> color{0, 0, 0};
  double error = 0.5;
  std::uint32_t track = 0;  // made-up track elements (IMAGE_ID 1, POINT2D_IDX k)
};

struct ColmapModelRecords {
  std::vector<ColmapCameraRecord> cameras;
  std::vector<ColmapImageRecord> images;
  std::vector<ColmapPointRecord> points;
};

// The image record of a world_from_cam pose (COLMAP stores cam_from_world)
// on camera 1, without 2D points.
ColmapImageRecord ColmapImageAt(std::uint32_t id, const Pose& world_from_cam, std::string name);

// The three binary files' bytes, little-endian, COLMAP's layouts.
std::string ColmapCamerasBinary(const std::vector<ColmapCameraRecord>& cameras);
std::string ColmapImagesBinary(const std::vector<ColmapImageRecord>& images);
std::string ColmapPointsBinary(const std::vector<ColmapPointRecord>& points);
// The same content as cameras.txt, images.txt and points3D.txt.
std::string ColmapCamerasText(const std::vector<ColmapCameraRecord>& cameras);
std::string ColmapImagesText(const std::vector<ColmapImageRecord>& images);
std::string ColmapPointsText(const std::vector<ColmapPointRecord>& points);

// A small model: an OPENCV and a PINHOLE camera, `image_count` images on a
// circle (a few with 2D points), and a few coloured points.
ColmapModelRecords SmallColmapModel(int image_count);

}  // namespace posecompass::testing
