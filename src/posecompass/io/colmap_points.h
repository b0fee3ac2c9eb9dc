// COLMAP's sparse points: points3D.txt (POINT3D_ID X Y Z R G B ERROR
// TRACK[]) or points3D.bin beside the model's images file, for starting a
// reconstruction from them.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace posecompass {

struct ColmapPoints {
  std::filesystem::path file;              // the file read; empty when the model has none
  std::vector<Eigen::Vector3d> positions;  // [N], world frame, model units
  std::vector<Eigen::Vector3d> colors;     // [N], RGB in 0..255
  size_t size() const { return positions.size(); }
};

// The points of the COLMAP model folder `model` (Dataset::root of a COLMAP
// dataset): points3D.txt for a text model, points3D.bin for a binary one;
// no points (and no file) when the model has no such file. Throws InputError
// naming the file and line (text) or byte offset and record (binary).
ColmapPoints ReadColmapSparsePoints(const std::filesystem::path& model);
// The points file ReadColmapSparsePoints reads for `model`, there or not.
std::filesystem::path ColmapPointsPath(const std::filesystem::path& model);

// The parsers behind it on the file's bytes; `file` stands for it in messages.
ColmapPoints ParseColmapPointsText(std::string_view text, const std::string& file);
// points3D.bin: uint64 count, then per point uint64 POINT3D_ID, double X Y Z,
// uint8 R G B, double ERROR, uint64 track length and per track element
// uint32 IMAGE_ID, uint32 POINT2D_IDX.
ColmapPoints ParseColmapPointsBinary(std::string_view bytes, const std::string& file);

}  // namespace posecompass
