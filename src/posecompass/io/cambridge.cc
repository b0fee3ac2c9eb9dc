// Cambridge Landmarks: dataset_train.txt / dataset_test.txt, three header lines,
// then `path X Y Z W P Q R` where XYZ is the camera centre and WPQR the
// world-to-camera rotation, so R_world_from_cam = R(q)^T.
#include <fmt/format.h>

#include "posecompass/io/readers.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/numbers.h"

namespace posecompass::internal {

namespace fs = std::filesystem;

Dataset ReadCambridge(const fs::path& path, Split split) {
  std::error_code ec;
  const bool is_folder = fs::is_directory(path, ec);
  const fs::path root = is_folder ? path : path.parent_path();
  const fs::path file =
      is_folder ? root / (split == Split::kTrain ? "dataset_train.txt" : "dataset_test.txt") : path;
  Dataset dataset;
  dataset.root = root;
  dataset.split = split;
  dataset.frames = ParseCambridgeFrames(ReadTextFile(file), file.string(), root);
  return dataset;
}

std::vector<Frame> ParseCambridgeFrames(std::string_view text,
                                        const std::string& file,
                                        const fs::path& root) {
  const auto lines = SplitLines(text);
  constexpr size_t kHeaderLines = 3;
  PC_CHECK_INPUT(lines.size() >= kHeaderLines,
                 "{}: expected 3 header lines, the file has {} lines",
                 file,
                 lines.size());
  std::vector<Frame> frames;
  for (size_t l = kHeaderLines; l < lines.size(); ++l) {
    if (Trim(lines[l]).empty()) continue;
    const std::string where = fmt::format("{}:{}", file, l + 1);
    const auto words = SplitWhitespace(lines[l]);
    PC_CHECK_INPUT(words.size() == 8,
                   "{}: expected 'path X Y Z W P Q R' (8 fields), found {}",
                   where,
                   words.size());
    std::string rest;
    for (size_t i = 1; i < words.size(); ++i) {
      rest += ' ';
      rest += words[i];
    }
    const auto v = ParseNumbers(rest, 7, where);
    const Eigen::Quaterniond cam_from_world =
        NormalizeQuaternionChecked(Eigen::Quaterniond(v[3], v[4], v[5], v[6]), where);
    Frame frame;
    frame.name = std::string(words[0]);
    frame.world_from_cam.rotation = cam_from_world.conjugate();
    frame.world_from_cam.translation = Eigen::Vector3d(v[0], v[1], v[2]);
    frame.image_path = root / frame.name;
    frames.push_back(std::move(frame));
  }
  return frames;
}

}  // namespace posecompass::internal
