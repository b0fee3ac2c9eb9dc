#include "posecompass/io/dataset.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "posecompass/io/readers.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/numbers.h"

namespace posecompass {

namespace fs = std::filesystem;

namespace {
struct FormatName {
  DatasetFormat format;
  std::string_view name;
};
constexpr FormatName kFormatNames[] = {
    {DatasetFormat::kAuto, "auto"},
    {DatasetFormat::kSevenScenes, "7scenes"},
    {DatasetFormat::kCambridge, "cambridge"},
    {DatasetFormat::kColmap, "colmap"},
    {DatasetFormat::kNerf, "nerf"},
    {DatasetFormat::kPoseCsv, "csv"},
};

bool IsFile(const fs::path& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec);
}
}  // namespace

DatasetFormat ParseDatasetFormat(std::string_view name, std::string_view where) {
  for (const FormatName& entry : kFormatNames) {
    if (entry.name == name) return entry.format;
  }
  ThrowInputError(
      "{}: unknown dataset format '{}' (auto, 7scenes, cambridge, colmap, nerf, csv)", where, name);
}

std::vector<std::string> DatasetFormatNames() {
  std::vector<std::string> names;
  for (const FormatName& entry : kFormatNames) names.emplace_back(entry.name);
  return names;
}

std::string_view DatasetFormatName(DatasetFormat format) {
  for (const FormatName& entry : kFormatNames) {
    if (entry.format == format) return entry.name;
  }
  return "unknown";
}

Split ParseSplit(std::string_view name) {
  if (name == "train") return Split::kTrain;
  if (name == "test") return Split::kTest;
  ThrowInputError("--split: expected 'train' or 'test', got '{}'", name);
}

std::string_view SplitName(Split split) { return split == Split::kTrain ? "train" : "test"; }

std::vector<Pose> Dataset::Poses() const {
  std::vector<Pose> poses;
  poses.reserve(frames.size());
  for (const Frame& frame : frames) poses.push_back(frame.world_from_cam);
  return poses;
}

std::vector<std::string> Dataset::Names() const {
  std::vector<std::string> names;
  names.reserve(frames.size());
  for (const Frame& frame : frames) names.push_back(frame.name);
  return names;
}

DatasetFormat DetectDatasetFormat(const fs::path& path) {
  std::error_code ec;
  PC_CHECK_INPUT(fs::exists(path, ec), "{}: no such file or folder", path.string());
  if (!fs::is_directory(path, ec)) {
    const std::string file = path.filename().string();
    if (path.extension() == ".csv") return DatasetFormat::kPoseCsv;
    if (path.extension() == ".json") return DatasetFormat::kNerf;
    if (file.rfind("dataset_", 0) == 0 && path.extension() == ".txt") {
      return DatasetFormat::kCambridge;
    }
    if (file == "images.txt" || file == "cameras.txt") return DatasetFormat::kColmap;
    if (file == "images.bin" || file == "cameras.bin") return DatasetFormat::kColmap;
    ThrowInputError("{}: cannot tell the dataset format from the file name (use --format)",
                    path.string());
  }
  if (IsFile(path / "TrainSplit.txt") || IsFile(path / "TestSplit.txt")) {
    return DatasetFormat::kSevenScenes;
  }
  if (IsFile(path / "dataset_train.txt") || IsFile(path / "dataset_test.txt")) {
    return DatasetFormat::kCambridge;
  }
  for (const fs::path& model : {path, path / "sparse" / "0", path / "sparse"}) {
    if (IsFile(model / "images.txt") && IsFile(model / "cameras.txt"))
      return DatasetFormat::kColmap;
    if (IsFile(model / "images.bin") && IsFile(model / "cameras.bin"))
      return DatasetFormat::kColmap;
  }
  if (IsFile(path / "transforms.json") || IsFile(path / "transforms_train.json")) {
    return DatasetFormat::kNerf;
  }
  if (IsFile(path / "poses.csv")) return DatasetFormat::kPoseCsv;
  ThrowInputError(
      "{}: not a known dataset folder (expected TrainSplit.txt, dataset_train.txt, COLMAP "
      "cameras.txt/images.txt or cameras.bin/images.bin, transforms.json or poses.csv; or use "
      "--format)",
      path.string());
}

void DatasetOptions::Check() const {
  PC_CHECK_INPUT(test_every >= 2,
                 "--test-every {}: expected N >= 2 (every Nth frame is test, the rest training)",
                 test_every);
}

namespace {

// Why a split read no frames, and what would give it some.
std::string EmptySplitReason(const fs::path& path, const Dataset& dataset, Split split) {
  if (dataset.test_every > 0) {
    if (dataset.frames_before_split == 0) return "the capture lists no frames";
    // Frame 0 is always test: only a one-frame capture has no training frames,
    // and no N gives it any.
    return fmt::format(
        "{} frame in all, and index 0 is test whatever --test-every N is; a training split "
        "needs at least 2 frames",
        dataset.frames_before_split);
  }
  const bool test = split == Split::kTest;
  switch (dataset.format) {
    case DatasetFormat::kSevenScenes:
      return fmt::format(
          "{} lists no sequence with frames; --test-every does not apply to "
          "7-Scenes' own split",
          test ? "TestSplit.txt" : "TrainSplit.txt");
    case DatasetFormat::kCambridge:
      return fmt::format("{} lists no frames; --test-every does not apply to Cambridge's own split",
                         test ? "dataset_test.txt" : "dataset_train.txt");
    case DatasetFormat::kNerf:
      if (std::error_code ec; !fs::is_directory(path, ec)) return "the file lists no frames";
      return fmt::format(
          "its {} lists no frames; --test-every applies only without a "
          "transforms_test.json",
          test ? "transforms_test.json" : "transforms_train.json");
    default:
      return "the file lists no frames";
  }
}

}  // namespace

Dataset ReadDataset(const fs::path& path, const DatasetOptions& options) {
  options.Check();
  const DatasetFormat format =
      options.format == DatasetFormat::kAuto ? DetectDatasetFormat(path) : options.format;
  Dataset dataset;
  switch (format) {
    case DatasetFormat::kSevenScenes:
      dataset = internal::ReadSevenScenes(path, options.split);
      break;
    case DatasetFormat::kCambridge:
      dataset = internal::ReadCambridge(path, options.split);
      break;
    case DatasetFormat::kColmap:
      dataset = internal::ReadColmap(path, options.split, options.test_every);
      break;
    case DatasetFormat::kNerf:
      dataset = internal::ReadNerf(path, options.split, options.test_every);
      break;
    case DatasetFormat::kPoseCsv:
      dataset = internal::ReadPoseCsvDataset(path);
      break;
    case DatasetFormat::kAuto:
      break;
  }
  dataset.format = format;
  if (format != DatasetFormat::kPoseCsv) dataset.split = options.split;
  PC_CHECK_INPUT(!dataset.frames.empty(),
                 "{}: the {} split holds no frames ({})",
                 path.string(),
                 SplitName(options.split),
                 EmptySplitReason(path, dataset, options.split));
  if (!dataset.unmodelled_distortion.empty()) {
    if (options.pinhole_images) CheckPinholeImages(dataset);
    spdlog::warn("{}: camera model {} has distortion; it is ignored (renders are pinhole)",
                 path.string(),
                 dataset.unmodelled_distortion);
  }
  return dataset;
}

void CheckPinholeImages(const Dataset& dataset) {
  PC_CHECK_INPUT(dataset.unmodelled_distortion.empty(),
                 "{}: camera model {} has a distortion that is not undone on load; "
                 "reconstruction needs pinhole images (undistort them first, e.g. COLMAP's "
                 "image_undistorter)",
                 dataset.root.string(),
                 dataset.unmodelled_distortion);
}

Intrinsics ReadCamera(const fs::path& path) {
  if (path.extension() == ".json" && path.filename().string().rfind("transforms", 0) != 0) {
    return ParseCameraJson(ReadTextFile(path), path.string());
  }
  const Dataset dataset = ReadDataset(path);
  PC_CHECK_INPUT(dataset.intrinsics.has_value(),
                 "{}: this dataset carries no intrinsics; pass a camera.json",
                 path.string());
  return *dataset.intrinsics;
}

Intrinsics ParseCameraJson(std::string_view text, const std::string& file) {
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    ThrowInputError("{}: not valid JSON ({})", file, e.what());
  }
  Intrinsics camera;
  const auto number = [&](const char* key) {
    PC_CHECK_INPUT(json.is_object() && json.contains(key) && json[key].is_number(),
                   "{}: missing number field '{}' (expected width, height, fx, fy, cx, cy)",
                   file,
                   key);
    return json[key].get<double>();
  };
  camera.width = ImageSizeFromNumber(number("width"), file);
  camera.height = ImageSizeFromNumber(number("height"), file);
  camera.fx = number("fx");
  camera.fy = number("fy");
  camera.cx = number("cx");
  camera.cy = number("cy");
  camera.Check(file);
  return camera;
}

std::string PoseMatrixText(const Pose& world_from_cam) {
  const Eigen::Matrix4d matrix = world_from_cam.ToMatrix();
  std::string text;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) text += FormatDouble(matrix(r, c)) + (c < 3 ? " " : "\n");
  }
  return text;
}

void WriteCameraJson(const fs::path& path, const Intrinsics& camera) {
  nlohmann::ordered_json json;
  json["width"] = camera.width;
  json["height"] = camera.height;
  json["fx"] = camera.fx;
  json["fy"] = camera.fy;
  json["cx"] = camera.cx;
  json["cy"] = camera.cy;
  WriteFileAtomic(path, json.dump(1) + "\n");
}

Similarity ReadSimilarity(const fs::path& path) {
  return ParseSimilarity(ReadTextFile(path), path.string());
}

Similarity ParseSimilarity(std::string_view text, const std::string& file) {
  std::vector<double> values;
  for (std::string_view word : SplitWhitespace(text)) {
    for (std::string_view field : SplitFields(word, ',')) {
      if (Trim(field).empty()) continue;
      values.push_back(
          ParseDoubleOrThrow(field, fmt::format("{} value {}", file, values.size() + 1)));
    }
  }
  PC_CHECK_INPUT(
      values.size() == 16, "{}: expected a 4x4 matrix (16 numbers), found {}", file, values.size());
  Eigen::Matrix4d matrix;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) matrix(r, c) = values[static_cast<size_t>(4 * r + c)];
  }
  return Similarity::FromMatrix(matrix, file);
}

namespace internal {

std::vector<double> ParseNumbers(std::string_view line, size_t count, std::string_view where) {
  const auto words = SplitWhitespace(line);
  PC_CHECK_INPUT(
      words.size() >= count, "{}: expected {} numbers, found {}", where, count, words.size());
  PC_CHECK_INPUT(words.size() == count,
                 "{}: expected {} numbers, found {} fields",
                 where,
                 count,
                 words.size());
  std::vector<double> values(count);
  for (size_t i = 0; i < count; ++i) {
    values[i] = ParseDoubleOrThrow(words[i], fmt::format("{} field {}", where, i + 1));
    PC_CHECK_INPUT(std::isfinite(values[i]), "{} field {}: value is not finite", where, i + 1);
  }
  return values;
}

void KeepEveryNthSplit(Dataset* dataset, int test_every) {
  const auto n = static_cast<size_t>(test_every);
  dataset->test_every = test_every;
  dataset->frames_before_split = dataset->frames.size();
  std::vector<Frame> kept;
  for (size_t i = 0; i < dataset->frames.size(); ++i) {
    const bool is_test = i % n == 0;
    if (is_test == (dataset->split == Split::kTest)) kept.push_back(dataset->frames[i]);
  }
  dataset->frames = std::move(kept);
}

}  // namespace internal
}  // namespace posecompass
