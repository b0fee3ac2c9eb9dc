// The native pose CSV: header `name,tx,ty,tz,qw,qx,qy,qz` (world_from_cam,
// OpenCV axes) and any extra columns after them.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "posecompass/geometry/pose.h"

namespace posecompass {

struct PoseTable {
  std::vector<std::string> names;                // [rows]
  std::vector<Pose> poses;                       // [rows], world_from_cam
  std::vector<std::string> extra_columns;        // header names after the seven pose columns
  std::vector<std::vector<std::string>> extras;  // [rows][extra_columns.size()], raw text

  size_t size() const { return names.size(); }
  // Index of an extra column, or -1.
  int ExtraColumn(const std::string& column) const;
  // Appends a row; `extra` must have extra_columns.size() values.
  void Add(std::string name, const Pose& pose, std::vector<std::string> extra = {});
};

// Reads a pose CSV; throws InputError naming the file, line and column for a
// wrong header, too few fields, a bad number, or a quaternion off unit norm by
// more than 1e-3 (smaller errors are renormalised).
PoseTable ReadPoseTable(const std::filesystem::path& path);
// Same as ReadPoseTable on the text of a file; `file` stands for it in messages.
PoseTable ParsePoseTable(std::string_view text, const std::string& file);

// Writes a pose CSV atomically: quaternions with qw >= 0, numbers as shortest
// round-trip decimals.
void WritePoseTable(const std::filesystem::path& path, const PoseTable& table);

// The CSV text that WritePoseTable writes.
std::string FormatPoseTable(const PoseTable& table);

}  // namespace posecompass
