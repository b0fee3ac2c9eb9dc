// Per-format dataset readers behind ReadDataset (internal to the io module).
#pragma once

#include <filesystem>
#include <string_view>

#include "posecompass/io/dataset.h"

namespace posecompass::internal {

Dataset ReadSevenScenes(const std::filesystem::path& root, Split split);
Dataset ReadCambridge(const std::filesystem::path& path, Split split);
Dataset ReadColmap(const std::filesystem::path& path, Split split);
Dataset ReadNerf(const std::filesystem::path& path, Split split);
Dataset ReadPoseCsvDataset(const std::filesystem::path& path);

// Parses exactly `count` whitespace-separated numbers of `line`, naming `where` on error.
std::vector<double> ParseNumbers(std::string_view line, size_t count, std::string_view where);

// Keeps the test frames (index % 8 == 0) or the rest, as 3DGS's evaluation split.
void KeepEveryEighthSplit(Dataset* dataset);

}  // namespace posecompass::internal
