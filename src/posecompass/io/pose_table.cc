#include "posecompass/io/pose_table.h"

#include <fmt/format.h>

#include <array>
#include <cmath>

#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/numbers.h"

namespace posecompass {

namespace {
constexpr std::array<std::string_view, 8> kPoseColumns = {
    "name", "tx", "ty", "tz", "qw", "qx", "qy", "qz"};
}  // namespace

int PoseTable::ExtraColumn(const std::string& column) const {
  for (size_t i = 0; i < extra_columns.size(); ++i) {
    if (extra_columns[i] == column) return static_cast<int>(i);
  }
  return -1;
}

void PoseTable::Add(std::string name, const Pose& pose, std::vector<std::string> extra) {
  extra.resize(extra_columns.size());
  names.push_back(std::move(name));
  poses.push_back(pose);
  extras.push_back(std::move(extra));
}

PoseTable ReadPoseTable(const std::filesystem::path& path) {
  return ParsePoseTable(ReadTextFile(path), path.string());
}

PoseTable ParsePoseTable(std::string_view text, const std::string& file) {
  const auto lines = SplitLines(text);
  PC_CHECK_INPUT(
      !lines.empty(), "{}: empty file, expected a header 'name,tx,ty,tz,qw,qx,qy,qz'", file);
  const auto header = SplitFields(lines[0], ',');
  for (size_t c = 0; c < kPoseColumns.size(); ++c) {
    PC_CHECK_INPUT(c < header.size() && Trim(header[c]) == kPoseColumns[c],
                   "{}:1: header must start with 'name,tx,ty,tz,qw,qx,qy,qz' (column {} is '{}')",
                   file,
                   c + 1,
                   c < header.size() ? Trim(header[c]) : "");
  }
  PoseTable table;
  for (size_t c = kPoseColumns.size(); c < header.size(); ++c) {
    table.extra_columns.emplace_back(Trim(header[c]));
  }
  for (size_t l = 1; l < lines.size(); ++l) {
    if (Trim(lines[l]).empty()) continue;
    const auto fields = SplitFields(lines[l], ',');
    const size_t line_number = l + 1;
    PC_CHECK_INPUT(fields.size() == header.size(),
                   "{}:{}: expected {} fields, found {}",
                   file,
                   line_number,
                   header.size(),
                   fields.size());
    const std::string name(Trim(fields[0]));
    PC_CHECK_INPUT(!name.empty(), "{}:{}: empty name", file, line_number);
    std::array<double, 7> values{};
    for (size_t c = 1; c < 8; ++c) {
      const std::string where = fmt::format("{}:{} column {}", file, line_number, kPoseColumns[c]);
      values[c - 1] = ParseDoubleOrThrow(fields[c], where);
      PC_CHECK_INPUT(std::isfinite(values[c - 1]), "{}: value is not finite", where);
    }
    Pose pose;
    pose.translation = Eigen::Vector3d(values[0], values[1], values[2]);
    pose.rotation =
        NormalizeQuaternionChecked(Eigen::Quaterniond(values[3], values[4], values[5], values[6]),
                                   fmt::format("{}:{}", file, line_number));
    std::vector<std::string> extra;
    extra.reserve(table.extra_columns.size());
    for (size_t c = 8; c < fields.size(); ++c) extra.emplace_back(Trim(fields[c]));
    table.Add(name, pose, std::move(extra));
  }
  return table;
}

std::string FormatPoseTable(const PoseTable& table) {
  std::string out = "name,tx,ty,tz,qw,qx,qy,qz";
  for (const std::string& column : table.extra_columns) out += "," + column;
  out += '\n';
  for (size_t i = 0; i < table.size(); ++i) {
    const Pose& pose = table.poses[i];
    const Eigen::Quaterniond q = CanonicalQuaternion(pose.rotation);
    out += table.names[i];
    for (double v : {pose.translation.x(),
                     pose.translation.y(),
                     pose.translation.z(),
                     q.w(),
                     q.x(),
                     q.y(),
                     q.z()}) {
      out += ',';
      out += FormatDouble(v);
    }
    for (size_t c = 0; c < table.extra_columns.size(); ++c) {
      out += ',';
      if (i < table.extras.size() && c < table.extras[i].size()) out += table.extras[i][c];
    }
    out += '\n';
  }
  return out;
}

void WritePoseTable(const std::filesystem::path& path, const PoseTable& table) {
  WriteFileAtomic(path, FormatPoseTable(table));
}

}  // namespace posecompass
