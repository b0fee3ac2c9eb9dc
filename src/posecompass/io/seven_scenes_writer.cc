#include "posecompass/io/seven_scenes_writer.h"

#include <fmt/format.h>

#include "posecompass/util/files.h"

namespace posecompass {

namespace fs = std::filesystem;

std::vector<PoseTable> WriteSevenScenesFolder(const fs::path& folder,
                                              const std::vector<SevenScenesSequence>& sequences,
                                              const WriteColourImage& write_colour) {
  CreateDirectories(folder);
  std::string split_lines[2];  // train, test
  for (size_t s = 0; s < sequences.size(); ++s) {
    split_lines[sequences[s].split == Split::kTest ? 1 : 0] += fmt::format("sequence{}\n", s + 1);
  }
  WriteFileAtomic(folder / "TrainSplit.txt", split_lines[0]);
  WriteFileAtomic(folder / "TestSplit.txt", split_lines[1]);
  std::vector<PoseTable> tables(sequences.size());
  for (size_t s = 0; s < sequences.size(); ++s) {
    const std::string sequence = fmt::format("seq-{:02d}", s + 1);
    CreateDirectories(folder / sequence);
    for (size_t i = 0; i < sequences[s].poses.size(); ++i) {
      const std::string stem = fmt::format("{}/frame-{:06d}", sequence, i);
      WriteFileAtomic(folder / (stem + ".pose.txt"), PoseMatrixText(sequences[s].poses[i]));
      write_colour(s, i, folder / (stem + ".color.png"));
      tables[s].Add(stem + ".color.png", sequences[s].poses[i]);
    }
  }
  return tables;
}

}  // namespace posecompass
