#include "posecompass/io/colmap_points.h"

#include <string>

#include "posecompass/io/readers.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/numbers.h"

namespace posecompass {

namespace fs = std::filesystem;

ColmapPoints ParseColmapPointsText(std::string_view text, const std::string& file) {
  ColmapPoints points;
  const std::vector<std::string_view> lines = SplitLines(text);
  for (size_t l = 0; l < lines.size(); ++l) {
    const std::string_view line = lines[l];
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string_view> fields = SplitWhitespace(line);
    if (fields.empty()) continue;
    PC_CHECK_INPUT(fields.size() >= 7,
                   "{}:{}: a point needs POINT3D_ID X Y Z R G B (found {} fields)",
                   file,
                   l + 1,
                   fields.size());
    const std::string where = file + ":" + std::to_string(l + 1);
    Eigen::Vector3d position;
    for (int a = 0; a < 3; ++a) position[a] = ParseDoubleOrThrow(fields[1 + a], where);
    Eigen::Vector3d color;
    for (int c = 0; c < 3; ++c) {
      color[c] = ParseDoubleOrThrow(fields[4 + c], where);
      PC_CHECK_INPUT(
          color[c] >= 0 && color[c] <= 255, "{}: colour {} outside 0..255", where, color[c]);
    }
    points.positions.push_back(position);
    points.colors.push_back(color);
  }
  return points;
}

fs::path ColmapPointsPath(const fs::path& model) {
  return model / (internal::IsColmapTextModel(model) ? "points3D.txt" : "points3D.bin");
}

ColmapPoints ReadColmapSparsePoints(const fs::path& model) {
  const bool text = internal::IsColmapTextModel(model);
  const fs::path path = ColmapPointsPath(model);
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return {};
  const std::string bytes = ReadTextFile(path);
  ColmapPoints points = text ? ParseColmapPointsText(bytes, path.string())
                             : ParseColmapPointsBinary(bytes, path.string());
  points.file = path;
  return points;
}

}  // namespace posecompass
