// Localization datasets: 7-Scenes, Cambridge Landmarks, COLMAP text and binary, NeRF /
// nerfstudio transforms.json and the native pose CSV, all read into
// world_from_cam poses with OpenCV axes (DESIGN §3).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "posecompass/geometry/camera.h"
#include "posecompass/geometry/pose.h"
#include "posecompass/geometry/similarity.h"

namespace posecompass {

enum class DatasetFormat { kAuto, kSevenScenes, kCambridge, kColmap, kNerf, kPoseCsv };
enum class Split { kTrain, kTest };

// Maps names ("auto", "7scenes", "cambridge", "colmap", "nerf", "csv") to formats
// and back; the one place these names live. Parsing throws InputError naming
// `where` for any other name.
DatasetFormat ParseDatasetFormat(std::string_view name, std::string_view where = "--format");
std::string_view DatasetFormatName(DatasetFormat format);
std::vector<std::string> DatasetFormatNames();
Split ParseSplit(std::string_view name);
std::string_view SplitName(Split split);

// One image of a dataset.
struct Frame {
  std::string name;     // the image path relative to the root, as the format writes it
  Pose world_from_cam;  // OpenCV axes
  // The image's path (may not exist): the dataset path as given joined with
  // the format's relative path, so relative to the working folder the
  // dataset was read from when that path was relative (COLMAP's are absolute).
  std::filesystem::path image_path;
};

struct Dataset {
  std::filesystem::path root;  // the folder (or file) that was read
  DatasetFormat format = DatasetFormat::kAuto;
  Split split = Split::kTrain;
  std::vector<Frame> frames;             // in the frame order of DESIGN §3
  std::optional<Intrinsics> intrinsics;  // when the format carries them; the pinhole K
  // The lens distortion of the captured images (COLMAP OPENCV / RADIAL /
  // SIMPLE_RADIAL, transforms.json k1 k2 p1 p2 k3), when not zero: ReadFrameImage
  // undistorts them to the pinhole camera `intrinsics`.
  std::optional<Distortion> distortion;
  // The camera model whose distortion the reader keeps no model of (COLMAP
  // FULL_OPENCV and the fisheye models, transforms.json OPENCV_FISHEYE): its
  // images are read as they are, not undistorted. Empty otherwise.
  std::string unmodelled_distortion;
  // The N of the split when the format has no split of its own (COLMAP, a
  // lone transforms.json or transforms_train.json): every Nth frame of the
  // file (index % N == 0) is test. 0 for the formats' own splits.
  int test_every = 0;
  size_t frames_before_split = 0;  // with test_every: the frames of both splits

  std::vector<Pose> Poses() const;
  std::vector<std::string> Names() const;
};

struct DatasetOptions {
  DatasetFormat format = DatasetFormat::kAuto;  // kAuto: detected from the path
  Split split = Split::kTrain;                  // ignored for a pose CSV
  // A camera model whose distortion is not undone on load (Dataset::
  // unmodelled_distortion) is an error rather than a warning: for readers of
  // the images that need them pinhole (reconstruction).
  bool pinhole_images = false;
  // Where the format has no split of its own (COLMAP; a transforms.json, or a
  // transforms_train.json without a transforms_test.json beside it): every
  // Nth frame in file order (index % N == 0) is test, the rest training
  // (--test-every N; 3DGS's evaluation uses 8). At least 2. Ignored by the
  // formats with their own splits (7-Scenes, Cambridge, NeRF split files).
  int test_every = kDefaultTestEvery;

  static constexpr int kDefaultTestEvery = 8;
  // Throws InputError naming --test-every when test_every < 2.
  void Check() const;
};

// Detects the format of `path` (a folder or a file); throws InputError if none fits.
DatasetFormat DetectDatasetFormat(const std::filesystem::path& path);

// Reads the chosen split of a dataset. Throws InputError naming the file and line
// for anything malformed (too few numbers, NaN, non-orthonormal rotations, ...).
Dataset ReadDataset(const std::filesystem::path& path, const DatasetOptions& options = {});

// Throws InputError naming the dataset when its camera model has a
// distortion that is not undone on load (Dataset::unmodelled_distortion):
// for readers of its images that need them pinhole.
void CheckPinholeImages(const Dataset& dataset);

// Reads a camera: a camera.json ({"width","height","fx","fy","cx","cy"}) or any
// dataset whose intrinsics are known (7-Scenes, COLMAP, NeRF).
Intrinsics ReadCamera(const std::filesystem::path& path);
// The camera.json part of ReadCamera on the file's text; `file` stands for it in messages.
Intrinsics ParseCameraJson(std::string_view text, const std::string& file);
// Writes camera.json atomically.
void WriteCameraJson(const std::filesystem::path& path, const Intrinsics& intrinsics);

// A pose as the text of a 7-Scenes pose file: the 4x4 world_from_cam matrix,
// row-major, four numbers a line, each printed so it reads back exactly.
std::string PoseMatrixText(const Pose& world_from_cam);

// Reads a 4x4 similarity (16 numbers, row-major, whitespace separated, e.g.
// splat_from_world); throws InputError naming the file for anything else.
Similarity ReadSimilarity(const std::filesystem::path& path);
// Same as ReadSimilarity on the text of a file; `file` stands for it in messages.
Similarity ParseSimilarity(std::string_view text, const std::string& file);

}  // namespace posecompass
