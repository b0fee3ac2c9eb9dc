// COLMAP text models: cameras.txt (CAMERA_ID MODEL WIDTH HEIGHT PARAMS...) and
// images.txt (IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME, then a line of 2D
// points), poses cam_from_world; and the binary models of the same content
// (cameras.bin, images.bin: colmap_binary.cc). OPENCV, RADIAL and
// SIMPLE_RADIAL keep their distortion (the images are undistorted when read);
// the fisheye models and FULL_OPENCV are read as pinhole with a warning.
// Images are looked up in an `images` folder at the model folder or up to two
// levels above it (project/sparse/0), from the model folder's real location.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <map>

#include "posecompass/io/readers.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/numbers.h"

namespace posecompass::internal {

namespace fs = std::filesystem;

namespace {

fs::path FindModelFolder(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_directory(path, ec)) return path.parent_path();
  for (const fs::path& model : {path, path / "sparse" / "0", path / "sparse"}) {
    if (fs::is_regular_file(model / "images.txt", ec)) return model;
    if (fs::is_regular_file(model / "images.bin", ec)) return model;
  }
  ThrowInputError("{}: no COLMAP images.txt or images.bin found (looked in ., sparse/0, sparse)",
                  path.string());
}

// The `images` folder of a model: at the model folder or up to two levels
// above it, found from the folder's real location (absolute, symbolic links
// and a trailing separator resolved), so that the working folder and how the
// path was written do not matter. Without one, `images` at the model folder.
fs::path FindImageFolder(const fs::path& model) {
  std::error_code ec;
  fs::path real = fs::weakly_canonical(fs::absolute(model, ec), ec);
  if (ec || real.empty()) real = fs::absolute(model, ec).lexically_normal();
  if (!real.has_filename()) real = real.parent_path();  // "a/b/" -> "a/b"
  for (const fs::path& candidate : {real / "images",
                                    real.parent_path() / "images",
                                    real.parent_path().parent_path() / "images"}) {
    if (fs::is_directory(candidate, ec)) return candidate;
  }
  return real / "images";
}

}  // namespace

ColmapCamera ColmapCameraFromParams(const std::string& model,
                                    const std::vector<double>& v,
                                    const std::string& where) {
  ColmapCamera result;
  Intrinsics& camera = result.intrinsics;
  camera.width = ImageSizeFromNumber(v[0], where);
  camera.height = ImageSizeFromNumber(v[1], where);
  const size_t params = v.size() - 2;
  const auto need = [&](size_t count) {
    PC_CHECK_INPUT(params >= count,
                   "{}: camera model {} needs {} parameters, found {}",
                   where,
                   model,
                   count,
                   params);
  };
  // Parameters after WIDTH HEIGHT, as COLMAP's models order them.
  Distortion distortion;
  bool undistorted_on_load = true;  // the model is pinhole or undistorted when the images are read
  if (model == "PINHOLE") {         // fx fy cx cy
    need(4);
  } else if (model == "OPENCV") {  // fx fy cx cy k1 k2 p1 p2
    need(8);
    distortion = Distortion{v[6], v[7], v[8], v[9], 0.0};
  } else if (model == "FULL_OPENCV" || model == "OPENCV_FISHEYE") {
    need(4);
    undistorted_on_load = false;
  } else if (model == "SIMPLE_PINHOLE") {  // f cx cy
    need(3);
  } else if (model == "SIMPLE_RADIAL") {  // f cx cy k1
    need(4);
    distortion = Distortion{v[5], 0.0, 0.0, 0.0, 0.0};
  } else if (model == "RADIAL") {  // f cx cy k1 k2
    need(5);
    distortion = Distortion{v[5], v[6], 0.0, 0.0, 0.0};
  } else if (model == "SIMPLE_RADIAL_FISHEYE" || model == "RADIAL_FISHEYE") {
    need(3);
    undistorted_on_load = false;
  } else {
    ThrowInputError("{}: unsupported COLMAP camera model '{}'", where, model);
  }
  const bool two_focals = model == "PINHOLE" || model == "OPENCV" || model == "FULL_OPENCV" ||
                          model == "OPENCV_FISHEYE";
  camera.fx = v[2];
  camera.fy = two_focals ? v[3] : v[2];
  camera.cx = two_focals ? v[4] : v[3];
  camera.cy = two_focals ? v[5] : v[4];
  if (!undistorted_on_load) result.unmodelled_distortion = model;
  camera.Check(where);
  distortion.Check(where);
  if (!distortion.IsZero()) result.distortion = distortion;
  return result;
}

std::map<long long, ColmapCamera> ParseColmapCameras(std::string_view text,
                                                     const std::string& file) {
  std::map<long long, ColmapCamera> cameras;
  int line_number = 0;
  for (std::string_view line : SplitLines(text)) {
    ++line_number;
    const std::string_view trimmed = Trim(line);
    if (trimmed.empty() || trimmed.front() == '#') continue;
    const std::string where = fmt::format("{}:{}", file, line_number);
    const auto words = SplitWhitespace(trimmed);
    PC_CHECK_INPUT(
        words.size() >= 5, "{}: expected 'CAMERA_ID MODEL WIDTH HEIGHT PARAMS...'", where);
    std::string numbers;
    for (size_t i = 2; i < words.size(); ++i) {
      numbers += ' ';
      numbers += words[i];
    }
    // The camera before its id, as errors have always come in that order.
    ColmapCamera camera = ColmapCameraFromParams(
        std::string(words[1]), ParseNumbers(numbers, words.size() - 2, where), where);
    cameras[ParseIntOrThrow(words[0], where + " CAMERA_ID")] = std::move(camera);
  }
  return cameras;
}

void ParseColmapImages(std::string_view text,
                       const std::string& file,
                       const std::map<long long, ColmapCamera>& cameras,
                       const fs::path& image_folder,
                       Dataset* dataset) {
  const auto lines = SplitLines(text);
  bool expect_points = false;
  long long first_camera = -1;
  for (size_t l = 0; l < lines.size(); ++l) {
    const std::string_view trimmed = Trim(lines[l]);
    if (!trimmed.empty() && trimmed.front() == '#') continue;
    if (expect_points) {  // the 2D points line after each image line, possibly empty
      expect_points = false;
      continue;
    }
    if (trimmed.empty()) continue;
    const std::string where = fmt::format("{}:{}", file, l + 1);
    const auto words = SplitWhitespace(trimmed);
    PC_CHECK_INPUT(words.size() >= 10,
                   "{}: expected 'IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME', found {} fields",
                   where,
                   words.size());
    std::string numbers;
    for (size_t i = 1; i < 8; ++i) {
      numbers += ' ';
      numbers += words[i];
    }
    const auto v = ParseNumbers(numbers, 7, where);
    const long long camera_id = ParseIntOrThrow(words[8], where + " CAMERA_ID");
    PC_CHECK_INPUT(
        cameras.count(camera_id) == 1, "{}: CAMERA_ID {} is not in cameras.txt", where, camera_id);
    if (first_camera < 0) first_camera = camera_id;
    Pose cam_from_world;
    cam_from_world.rotation =
        NormalizeQuaternionChecked(Eigen::Quaterniond(v[0], v[1], v[2], v[3]), where);
    cam_from_world.translation = Eigen::Vector3d(v[4], v[5], v[6]);
    Frame frame;
    // NAME may hold spaces: it is the rest of the line, from the tenth field on.
    const auto name_start = static_cast<size_t>(words[9].data() - trimmed.data());
    frame.name = std::string(Trim(trimmed.substr(name_start)));
    frame.world_from_cam = cam_from_world.Inverse();
    frame.image_path = image_folder / frame.name;
    dataset->frames.push_back(std::move(frame));
    expect_points = true;
  }
  if (first_camera >= 0) SetColmapCamera(cameras.at(first_camera), dataset);
}

void SetColmapCamera(const ColmapCamera& camera, Dataset* dataset) {
  dataset->intrinsics = camera.intrinsics;
  dataset->distortion = camera.distortion;
  dataset->unmodelled_distortion = camera.unmodelled_distortion;
}

bool IsColmapTextModel(const fs::path& model) {
  std::error_code ec;
  return fs::is_regular_file(model / "images.txt", ec);
}

Dataset ReadColmap(const fs::path& path, Split split, int test_every) {
  const fs::path model = FindModelFolder(path);
  const bool text = IsColmapTextModel(model);
  const fs::path cameras_file = model / (text ? "cameras.txt" : "cameras.bin");
  const std::string cameras_bytes = ReadTextFile(cameras_file);
  const std::map<long long, ColmapCamera> cameras =
      text ? ParseColmapCameras(cameras_bytes, cameras_file.string())
           : ParseColmapCamerasBinary(cameras_bytes, cameras_file.string());
  Dataset dataset;
  dataset.root = model;
  dataset.split = split;
  const fs::path image_folder = FindImageFolder(model);
  const fs::path images_file = model / (text ? "images.txt" : "images.bin");
  const std::string images_bytes = ReadTextFile(images_file);
  if (text) {
    ParseColmapImages(images_bytes, images_file.string(), cameras, image_folder, &dataset);
  } else {
    ParseColmapImagesBinary(images_bytes, images_file.string(), cameras, image_folder, &dataset);
  }
  if (cameras.size() > 1) {
    spdlog::warn("{}: {} cameras; the intrinsics of the first image's camera are used",
                 model.string(),
                 cameras.size());
  }
  KeepEveryNthSplit(&dataset, test_every);
  return dataset;
}

}  // namespace posecompass::internal
