// Per-format dataset readers behind ReadDataset (internal to the io module).
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "posecompass/io/dataset.h"

namespace posecompass::internal {

Dataset ReadSevenScenes(const std::filesystem::path& root, Split split);
Dataset ReadCambridge(const std::filesystem::path& path, Split split);
// COLMAP and NeRF split every `test_every`th frame where they have no split files.
Dataset ReadColmap(const std::filesystem::path& path, Split split, int test_every);
Dataset ReadNerf(const std::filesystem::path& path, Split split, int test_every);
Dataset ReadPoseCsvDataset(const std::filesystem::path& path);

// The parsers behind the readers, on a file's text already in memory (`file`
// stands for it in messages); the readers add the file system around them.

// A 7-Scenes frame-XXXXXX.pose.txt: the 4x4 world_from_cam matrix, row-major.
Pose ParseSevenScenesPose(std::string_view text, const std::string& file);
// Calls `visit(folder, where)` for each `sequenceN` line of a 7-Scenes split
// file, in file order: folder "seq-0N", where "file:line".
using SequenceVisitor = std::function<void(const std::string& folder, const std::string& where)>;
void ForEachSevenScenesSequence(std::string_view text,
                                const std::string& file,
                                const SequenceVisitor& visit);
// The frames of a Cambridge dataset_*.txt; image paths relative to `root`.
std::vector<Frame> ParseCambridgeFrames(std::string_view text,
                                        const std::string& file,
                                        const std::filesystem::path& root);
// One camera of a COLMAP cameras.txt.
struct ColmapCamera {
  Intrinsics intrinsics;                 // fx, fy, cx, cy of the model
  std::optional<Distortion> distortion;  // OPENCV, RADIAL, SIMPLE_RADIAL, when not zero
  std::string unmodelled_distortion;     // FULL_OPENCV and the fisheye models: the model's name
};
// A COLMAP cameras.txt: the cameras by CAMERA_ID.
std::map<long long, ColmapCamera> ParseColmapCameras(std::string_view text,
                                                     const std::string& file);
// A COLMAP images.txt: appends its frames (image paths under `image_folder`)
// to `dataset` and sets its intrinsics and distortion to the first image's camera.
void ParseColmapImages(std::string_view text,
                       const std::string& file,
                       const std::map<long long, ColmapCamera>& cameras,
                       const std::filesystem::path& image_folder,
                       Dataset* dataset);
// One camera of COLMAP model `model` (its name, e.g. "OPENCV") from `values`:
// WIDTH HEIGHT PARAMS..., in the model's order. Throws InputError naming
// `where` for a model that is not read, too few parameters or a bad value.
ColmapCamera ColmapCameraFromParams(const std::string& model,
                                    const std::vector<double>& values,
                                    const std::string& where);
// Sets the intrinsics and distortion of `dataset` to `camera`'s.
void SetColmapCamera(const ColmapCamera& camera, Dataset* dataset);
// Whether the model folder `model` holds a text model (images.txt; the text
// model is read when a folder holds both).
bool IsColmapTextModel(const std::filesystem::path& model);

// COLMAP binary models (colmap_binary.cc), little-endian, the layouts of
// COLMAP's ReadCamerasBinary / ReadImagesBinary / ReadPoints3DBinary: the
// same results as the text parsers above. Errors name `file` and the byte
// offset, record and field.
// cameras.bin: uint64 count, then per camera uint32 CAMERA_ID, int32
// MODEL_ID, uint64 WIDTH, uint64 HEIGHT, the model's double PARAMS.
std::map<long long, ColmapCamera> ParseColmapCamerasBinary(std::string_view bytes,
                                                           const std::string& file);
// images.bin: uint64 count, then per image uint32 IMAGE_ID, double QW QX QY
// QZ TX TY TZ, uint32 CAMERA_ID, NAME ending in a NUL byte, uint64 count of
// 2D points and per point double X Y and int64 POINT3D_ID.
void ParseColmapImagesBinary(std::string_view bytes,
                             const std::string& file,
                             const std::map<long long, ColmapCamera>& cameras,
                             const std::filesystem::path& image_folder,
                             Dataset* dataset);
// The name of COLMAP camera model id `id` ("SIMPLE_PINHOLE" for 0, ...);
// empty for an id COLMAP does not know.
std::string_view ColmapModelName(int id);
// A transforms.json: appends its frames to `dataset` (image paths beside
// `file`) and sets the intrinsics when the dataset has none yet.
void ParseTransformsJson(std::string_view text,
                         const std::filesystem::path& file,
                         Dataset* dataset);

// Parses exactly `count` whitespace-separated numbers of `line`, naming `where` on error.
std::vector<double> ParseNumbers(std::string_view line, size_t count, std::string_view where);

// Keeps the test frames (index % test_every == 0) or the rest, as 3DGS's
// evaluation split (test_every 8), and records test_every in the dataset.
void KeepEveryNthSplit(Dataset* dataset, int test_every);

}  // namespace posecompass::internal
