// NeRF / nerfstudio transforms.json: per-frame `transform_matrix`, camera-to-world
// with OpenGL axes (y up, z back), converted to OpenCV by flipping y and z.
// transforms_train.json / transforms_test.json give the splits; a lone
// transforms.json, or a transforms_train.json without a transforms_test.json
// beside it (one capture, not split), is split every Nth frame (--test-every,
// 8 by default). The camera (intrinsics and the
// OpenCV distortion k1 k2 p1 p2 k3) comes from the top level, else the first
// frame that has one.
#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "posecompass/io/readers.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"

namespace posecompass::internal {

namespace fs = std::filesystem;

namespace {

nlohmann::json ParseJson(std::string_view text, const fs::path& file) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    ThrowInputError("{}: not valid JSON ({})", file.string(), e.what());
  }
}

double Number(const nlohmann::json& json, const char* key, const std::string& where) {
  PC_CHECK_INPUT(
      json.contains(key) && json[key].is_number(), "{}: field '{}' must be a number", where, key);
  return json[key].get<double>();
}

// Intrinsics from fl_x/fl_y/cx/cy/w/h or camera_angle_x, found on the frame or the top level.
std::optional<Intrinsics> ReadIntrinsics(const nlohmann::json& json, const std::string& where) {
  if (!json.contains("w") || !json.contains("h")) return std::nullopt;
  Intrinsics camera;
  camera.width = ImageSizeFromNumber(Number(json, "w", where), where);
  camera.height = ImageSizeFromNumber(Number(json, "h", where), where);
  if (json.contains("fl_x")) {
    camera.fx = Number(json, "fl_x", where);
    camera.fy = json.contains("fl_y") ? Number(json, "fl_y", where) : camera.fx;
  } else if (json.contains("camera_angle_x")) {
    camera.fx = 0.5 * camera.width / std::tan(0.5 * Number(json, "camera_angle_x", where));
    camera.fy = json.contains("camera_angle_y")
                    ? 0.5 * camera.height / std::tan(0.5 * Number(json, "camera_angle_y", where))
                    : camera.fx;
  } else {
    return std::nullopt;
  }
  camera.cx = json.contains("cx") ? Number(json, "cx", where) : 0.5 * camera.width;
  camera.cy = json.contains("cy") ? Number(json, "cy", where) : 0.5 * camera.height;
  camera.Check(where);
  return camera;
}

// nerfstudio's OpenCV distortion k1 k2 p1 p2 [k3] on the object that holds the
// intrinsics (coefficients left out are 0); nullopt when all are zero.
std::optional<Distortion> ReadDistortion(const nlohmann::json& json, const std::string& where) {
  if (json.contains("camera_model") && json["camera_model"] == "OPENCV_FISHEYE") {
    return std::nullopt;  // not modelled: ReadDataset warns or refuses
  }
  const auto coefficient = [&](const char* key) {
    if (!json.contains(key)) return 0.0;
    const double value = Number(json, key, where);
    PC_CHECK_INPUT(std::isfinite(value), "{}: field '{}' must be finite", where, key);
    return value;
  };
  const Distortion distortion{coefficient("k1"),
                              coefficient("k2"),
                              coefficient("p1"),
                              coefficient("p2"),
                              coefficient("k3")};
  if (distortion.IsZero()) return std::nullopt;
  return distortion;
}

// The intrinsics of `json` (top level or a frame) and their distortion, when
// the dataset has none yet.
void ReadNerfCamera(const nlohmann::json& json, const std::string& where, Dataset* dataset) {
  if (dataset->intrinsics) return;
  dataset->intrinsics = ReadIntrinsics(json, where);
  if (dataset->intrinsics) {
    dataset->distortion = ReadDistortion(json, where);
    if (json.contains("camera_model") && json["camera_model"] == "OPENCV_FISHEYE") {
      dataset->unmodelled_distortion = "OPENCV_FISHEYE";
    }
  }
}

}  // namespace

void ParseTransformsJson(std::string_view text, const fs::path& file, Dataset* dataset) {
  const nlohmann::json json = ParseJson(text, file);
  const std::string name = file.string();
  PC_CHECK_INPUT(json.is_object() && json.contains("frames") && json["frames"].is_array(),
                 "{}: expected an object with a 'frames' array",
                 name);
  ReadNerfCamera(json, name, dataset);
  const fs::path root = file.parent_path();
  const auto& frames = json["frames"];
  for (size_t i = 0; i < frames.size(); ++i) {
    const std::string where = fmt::format("{}: frames[{}]", name, i);
    const auto& item = frames[i];
    PC_CHECK_INPUT(item.is_object() && item.contains("file_path") && item["file_path"].is_string(),
                   "{}: missing 'file_path'",
                   where);
    PC_CHECK_INPUT(item.contains("transform_matrix") && item["transform_matrix"].is_array() &&
                       item["transform_matrix"].size() >= 3,
                   "{}: 'transform_matrix' must be a 4x4 (or 3x4) array",
                   where);
    Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();
    for (int r = 0; r < static_cast<int>(item["transform_matrix"].size()) && r < 4; ++r) {
      const auto& row = item["transform_matrix"][static_cast<size_t>(r)];
      PC_CHECK_INPUT(row.is_array() && row.size() == 4,
                     "{}: transform_matrix row {} needs 4 numbers",
                     where,
                     r);
      for (int c = 0; c < 4; ++c) {
        PC_CHECK_INPUT(row[static_cast<size_t>(c)].is_number(),
                       "{}: transform_matrix[{}][{}] is not a number",
                       where,
                       r,
                       c);
        matrix(r, c) = row[static_cast<size_t>(c)].get<double>();
      }
    }
    PC_CHECK_INPUT(matrix.allFinite(), "{}: transform_matrix holds NaN or Inf", where);
    Eigen::Matrix3d rotation = matrix.topLeftCorner<3, 3>();
    rotation.col(1) *= -1.0;  // OpenGL y up -> OpenCV y down
    rotation.col(2) *= -1.0;  // OpenGL z back -> OpenCV z forward
    Frame frame;
    frame.name = item["file_path"].get<std::string>();
    frame.world_from_cam.rotation = RotationFromMatrixChecked(rotation, where);
    frame.world_from_cam.translation = matrix.topRightCorner<3, 1>();
    frame.image_path = root / frame.name;
    std::error_code ec;
    if (!frame.image_path.has_extension() && !fs::exists(frame.image_path, ec)) {
      // Blender-style paths leave the extension out: PNG, or a JPEG that is there.
      fs::path jpeg = frame.image_path;
      jpeg += ".jpg";
      frame.image_path += fs::exists(jpeg, ec) ? ".jpg" : ".png";
    }
    ReadNerfCamera(item, where, dataset);
    dataset->frames.push_back(std::move(frame));
  }
}

namespace {

void ReadFrames(const fs::path& file, Dataset* dataset) {
  ParseTransformsJson(ReadTextFile(file), file, dataset);
}

}  // namespace

Dataset ReadNerf(const fs::path& path, Split split, int test_every) {
  std::error_code ec;
  Dataset dataset;
  dataset.split = split;
  const fs::path folder = fs::is_directory(path, ec) ? path : path.parent_path();
  const fs::path train_file = folder / "transforms_train.json";
  const fs::path test_file = folder / "transforms_test.json";
  // Split files only where both are there: a transforms_train.json alone is a
  // capture without a held-out split, split like a transforms.json.
  const bool split_files =
      fs::is_regular_file(train_file, ec) && fs::is_regular_file(test_file, ec);
  if (!fs::is_directory(path, ec)) {
    dataset.root = folder;
    ReadFrames(path, &dataset);
    // A file is read as it is (one split), but for the files that hold a
    // whole capture: transforms.json, and transforms_train.json with no test file.
    const bool whole_capture = path.filename() == "transforms.json" ||
                               (path.filename() == train_file.filename() && !split_files);
    if (whole_capture) KeepEveryNthSplit(&dataset, test_every);
    return dataset;
  }
  dataset.root = path;
  if (split_files) {
    ReadFrames(split == Split::kTrain ? train_file : test_file, &dataset);
  } else if (fs::is_regular_file(path / "transforms.json", ec) ||
             !fs::is_regular_file(train_file, ec)) {
    ReadFrames(path / "transforms.json", &dataset);
    KeepEveryNthSplit(&dataset, test_every);
  } else {
    ReadFrames(train_file, &dataset);
    KeepEveryNthSplit(&dataset, test_every);
  }
  return dataset;
}

}  // namespace posecompass::internal
