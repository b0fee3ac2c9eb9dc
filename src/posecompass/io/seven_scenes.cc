// 7-Scenes: TrainSplit.txt / TestSplit.txt list `sequenceN`; each seq-XX folder
// holds frame-XXXXXX.pose.txt (4x4 camera-to-world, row-major) beside
// frame-XXXXXX.color.png. Translations are the camera centres.
#include <fmt/format.h>

#include <algorithm>

#include "posecompass/io/readers.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/numbers.h"

namespace posecompass::internal {

namespace fs = std::filesystem;

namespace {

// "sequence2" -> "seq-02".
std::string SequenceFolder(std::string_view entry, std::string_view where) {
  constexpr std::string_view kPrefix = "sequence";
  PC_CHECK_INPUT(entry.substr(0, kPrefix.size()) == kPrefix,
                 "{}: expected a line 'sequenceN', got '{}'",
                 where,
                 entry);
  const long long number = ParseIntOrThrow(entry.substr(kPrefix.size()), where);
  return fmt::format("seq-{:02d}", number);
}

}  // namespace

Pose ParseSevenScenesPose(std::string_view text, const std::string& file) {
  std::vector<double> values;
  int line_number = 0;
  for (std::string_view line : SplitLines(text)) {
    ++line_number;
    if (Trim(line).empty()) continue;
    PC_CHECK_INPUT(values.size() < 16, "{}:{}: more than 4 rows of numbers", file, line_number);
    const auto row = ParseNumbers(line, 4, fmt::format("{}:{}", file, line_number));
    values.insert(values.end(), row.begin(), row.end());
  }
  PC_CHECK_INPUT(
      values.size() == 16, "{}: expected a 4x4 matrix (16 numbers), found {}", file, values.size());
  Eigen::Matrix4d matrix;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) matrix(r, c) = values[static_cast<size_t>(4 * r + c)];
  }
  Pose pose;
  pose.rotation = RotationFromMatrixChecked(matrix.topLeftCorner<3, 3>(), file);
  pose.translation = matrix.topRightCorner<3, 1>();
  return pose;
}

void ForEachSevenScenesSequence(std::string_view text,
                                const std::string& file,
                                const SequenceVisitor& visit) {
  int line_number = 0;
  for (std::string_view line : SplitLines(text)) {
    ++line_number;
    const std::string_view entry = Trim(line);
    if (entry.empty()) continue;
    const std::string where = fmt::format("{}:{}", file, line_number);
    visit(SequenceFolder(entry, where), where);
  }
}

Dataset ReadSevenScenes(const fs::path& root, Split split) {
  const fs::path split_file = root / (split == Split::kTrain ? "TrainSplit.txt" : "TestSplit.txt");
  const std::string text = ReadTextFile(split_file);
  Dataset dataset;
  dataset.root = root;
  dataset.split = split;
  dataset.intrinsics = SevenScenesIntrinsics();
  ForEachSevenScenesSequence(
      text, split_file.string(), [&](const std::string& folder, const std::string& where) {
        const fs::path sequence = root / folder;
        std::error_code ec;
        PC_CHECK_INPUT(fs::is_directory(sequence, ec),
                       "{}: sequence folder {} is missing",
                       where,
                       sequence.string());
        std::vector<std::string> stems;
        constexpr std::string_view kSuffix = ".pose.txt";
        for (const auto& item : fs::directory_iterator(sequence)) {
          const std::string file = item.path().filename().string();
          if (file.size() > kSuffix.size() && file.rfind("frame-", 0) == 0 &&
              file.compare(file.size() - kSuffix.size(), kSuffix.size(), kSuffix) == 0) {
            stems.push_back(file.substr(0, file.size() - kSuffix.size()));
          }
        }
        PC_CHECK_INPUT(!stems.empty(), "{}: no frame-*.pose.txt files", sequence.string());
        std::sort(stems.begin(), stems.end());
        for (const std::string& stem : stems) {
          Frame frame;
          frame.name = folder + "/" + stem + ".color.png";
          const fs::path pose_file = sequence / (stem + ".pose.txt");
          frame.world_from_cam = ParseSevenScenesPose(ReadTextFile(pose_file), pose_file.string());
          frame.image_path = root / frame.name;
          dataset.frames.push_back(std::move(frame));
        }
      });
  return dataset;
}

}  // namespace posecompass::internal
