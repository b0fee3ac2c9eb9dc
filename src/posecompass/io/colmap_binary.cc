// COLMAP binary models (COLMAP's default output): cameras.bin, images.bin and
// points3D.bin, little-endian, in the layouts of COLMAP's ReadCamerasBinary,
// ReadImagesBinary and ReadPoints3DBinary (readers.h and colmap_points.h
// spell them out). They give what the text model of the same reconstruction
// gives: the camera parameters go through the text reader's model handling,
// the quaternions through the same checks. Every error names the file, the
// byte offset and the record and field; a count in a header that does not
// fit the file's size is an error before anything is allocated for it.
#include <fmt/format.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <string>

#include "posecompass/io/colmap_points.h"
#include "posecompass/io/readers.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

// Reads little-endian values off a file's bytes, front to back. Running out
// of bytes throws InputError naming the file, the offset and the field.
class ByteCursor {
 public:
  ByteCursor(std::string_view bytes, const std::string& file) : bytes_(bytes), file_(file) {}

  // What the following reads belong to, for messages ("camera 2 of 3").
  void SetRecord(std::string record) { record_ = std::move(record); }

  std::uint64_t U64(const char* field) { return Unsigned(8, field); }
  std::uint32_t U32(const char* field) { return static_cast<std::uint32_t>(Unsigned(4, field)); }
  std::uint8_t U8(const char* field) { return static_cast<std::uint8_t>(Unsigned(1, field)); }
  std::int32_t I32(const char* field) {
    const auto bits = static_cast<std::uint32_t>(Unsigned(4, field));
    std::int32_t value;
    std::memcpy(&value, &bits, sizeof value);
    return value;
  }
  double F64(const char* field) {
    const std::uint64_t bits = Unsigned(8, field);
    double value;
    std::memcpy(&value, &bits, sizeof value);
    return value;
  }
  // Bytes up to a NUL byte, which is consumed.
  std::string Name(const char* field) {
    const size_t end = bytes_.find('\0', offset_);
    PC_CHECK_INPUT(end != std::string_view::npos,
                   "{}: truncated at byte {}: {} {} at byte {} has no ending NUL byte",
                   file_,
                   bytes_.size(),
                   record_,
                   field,
                   offset_);
    std::string name(bytes_.substr(offset_, end - offset_));
    offset_ = end + 1;
    return name;
  }
  // Skips `count` elements of `size` bytes.
  void Skip(std::uint64_t count, size_t size, const char* field) {
    PC_CHECK_INPUT(count <= Remaining() / size,
                   "{}: truncated at byte {}: {} {} at byte {} needs {} x {} bytes, {} are left",
                   file_,
                   bytes_.size(),
                   record_,
                   field,
                   offset_,
                   count,
                   size,
                   Remaining());
    offset_ += static_cast<size_t>(count) * size;
  }
  // The header's record count, checked against the bytes left: each record
  // takes at least `min_bytes`.
  std::uint64_t Count(const char* what, size_t min_bytes) {
    SetRecord("the header's");
    const std::uint64_t count = U64(fmt::format("count of {}", what).c_str());
    PC_CHECK_INPUT(count <= Remaining() / min_bytes,
                   "{}: the header counts {} {}, which need at least {} bytes each, but only {} "
                   "bytes follow it (the count disagrees with the file size)",
                   file_,
                   count,
                   what,
                   min_bytes,
                   Remaining());
    return count;
  }
  // Bytes after the last record are an error: the count is wrong.
  void ExpectEnd(std::uint64_t count, const char* what) const {
    PC_CHECK_INPUT(Remaining() == 0,
                   "{}: {} bytes after the last of the {} {} at byte {} (the count disagrees with "
                   "the file size)",
                   file_,
                   Remaining(),
                   count,
                   what,
                   offset_);
  }

  size_t offset() const { return offset_; }
  size_t Remaining() const { return bytes_.size() - offset_; }
  const std::string& file() const { return file_; }

 private:
  std::uint64_t Unsigned(size_t size, const char* field) {
    PC_CHECK_INPUT(size <= Remaining(),
                   "{}: truncated at byte {}: {} {} at byte {} needs {} bytes",
                   file_,
                   bytes_.size(),
                   record_,
                   field,
                   offset_,
                   size);
    std::uint64_t value = 0;
    for (size_t i = 0; i < size; ++i) {
      value |= std::uint64_t{static_cast<unsigned char>(bytes_[offset_ + i])} << (8 * i);
    }
    offset_ += size;
    return value;
  }

  std::string_view bytes_;
  std::string file_;
  std::string record_;
  size_t offset_ = 0;
};

struct CameraModel {
  std::string_view name;
  int params;
};
// COLMAP's camera models by MODEL_ID (colmap/sensor/models.h).
constexpr CameraModel kCameraModels[] = {
    {"SIMPLE_PINHOLE", 3},
    {"PINHOLE", 4},
    {"SIMPLE_RADIAL", 4},
    {"RADIAL", 5},
    {"OPENCV", 8},
    {"OPENCV_FISHEYE", 8},
    {"FULL_OPENCV", 12},
    {"FOV", 5},
    {"SIMPLE_RADIAL_FISHEYE", 4},
    {"RADIAL_FISHEYE", 5},
    {"THIN_PRISM_FISHEYE", 12},
    {"RAD_TAN_THIN_PRISM_FISHEYE", 16},
};
constexpr int kCameraModelCount = static_cast<int>(std::size(kCameraModels));

// The fixed part of each record, the least bytes one can take.
constexpr size_t kCameraMinBytes = 4 + 4 + 8 + 8;
constexpr size_t kImageMinBytes = 4 + 7 * 8 + 4 + 1 + 8;
constexpr size_t kPointMinBytes = 8 + 3 * 8 + 3 + 8 + 8;

}  // namespace

namespace internal {

std::string_view ColmapModelName(int id) {
  return id >= 0 && id < kCameraModelCount ? kCameraModels[id].name : std::string_view{};
}

std::map<long long, ColmapCamera> ParseColmapCamerasBinary(std::string_view bytes,
                                                           const std::string& file) {
  ByteCursor in(bytes, file);
  const std::uint64_t count = in.Count("cameras", kCameraMinBytes);
  std::map<long long, ColmapCamera> cameras;
  for (std::uint64_t i = 0; i < count; ++i) {
    const size_t start = in.offset();
    in.SetRecord(fmt::format("camera {} of {}", i + 1, count));
    const std::uint32_t id = in.U32("CAMERA_ID");
    const std::string where =
        fmt::format("{} camera {} (CAMERA_ID {}, byte {})", file, i + 1, id, start);
    const std::int32_t model_id = in.I32("MODEL_ID");
    PC_CHECK_INPUT(model_id >= 0 && model_id < kCameraModelCount,
                   "{}: unknown COLMAP camera MODEL_ID {} (COLMAP's are 0 to {})",
                   where,
                   model_id,
                   kCameraModelCount - 1);
    const CameraModel& model = kCameraModels[model_id];
    std::vector<double> values;  // WIDTH HEIGHT PARAMS..., as the text reader has them
    values.push_back(static_cast<double>(in.U64("WIDTH")));
    values.push_back(static_cast<double>(in.U64("HEIGHT")));
    for (int p = 0; p < model.params; ++p) {
      values.push_back(in.F64("PARAMS"));
      PC_CHECK_INPUT(std::isfinite(values.back()), "{}: PARAMS[{}] is not finite", where, p);
    }
    ColmapCamera camera = ColmapCameraFromParams(std::string(model.name), values, where);
    cameras[id] = std::move(camera);
  }
  in.ExpectEnd(count, "cameras");
  return cameras;
}

void ParseColmapImagesBinary(std::string_view bytes,
                             const std::string& file,
                             const std::map<long long, ColmapCamera>& cameras,
                             const fs::path& image_folder,
                             Dataset* dataset) {
  ByteCursor in(bytes, file);
  const std::uint64_t count = in.Count("images", kImageMinBytes);
  long long first_camera = -1;
  for (std::uint64_t i = 0; i < count; ++i) {
    const size_t start = in.offset();
    in.SetRecord(fmt::format("image {} of {}", i + 1, count));
    const std::uint32_t id = in.U32("IMAGE_ID");
    const std::string where =
        fmt::format("{} image {} (IMAGE_ID {}, byte {})", file, i + 1, id, start);
    double v[7];  // QW QX QY QZ TX TY TZ
    for (double& value : v) value = in.F64("QW QX QY QZ TX TY TZ");
    const std::uint32_t camera_id = in.U32("CAMERA_ID");
    std::string name = in.Name("NAME");
    in.Skip(in.U64("POINTS2D count"), 8 + 8 + 8, "POINTS2D");
    PC_CHECK_INPUT(
        cameras.count(camera_id) == 1, "{}: CAMERA_ID {} is not in cameras.bin", where, camera_id);
    PC_CHECK_INPUT(!name.empty(), "{}: NAME is empty", where);
    Pose cam_from_world;
    cam_from_world.rotation =
        NormalizeQuaternionChecked(Eigen::Quaterniond(v[0], v[1], v[2], v[3]), where);
    cam_from_world.translation = Eigen::Vector3d(v[4], v[5], v[6]);
    PC_CHECK_INPUT(cam_from_world.translation.allFinite(), "{}: TX TY TZ hold NaN or Inf", where);
    if (first_camera < 0) first_camera = camera_id;
    Frame frame;
    frame.name = std::move(name);
    frame.world_from_cam = cam_from_world.Inverse();
    frame.image_path = image_folder / frame.name;
    dataset->frames.push_back(std::move(frame));
  }
  in.ExpectEnd(count, "images");
  if (first_camera >= 0) SetColmapCamera(cameras.at(first_camera), dataset);
}

}  // namespace internal

ColmapPoints ParseColmapPointsBinary(std::string_view bytes, const std::string& file) {
  ByteCursor in(bytes, file);
  const std::uint64_t count = in.Count("points", kPointMinBytes);
  ColmapPoints points;
  for (std::uint64_t i = 0; i < count; ++i) {
    const size_t start = in.offset();
    in.SetRecord(fmt::format("point {} of {}", i + 1, count));
    const std::uint64_t id = in.U64("POINT3D_ID");
    Eigen::Vector3d position;
    for (int a = 0; a < 3; ++a) position[a] = in.F64("X Y Z");
    Eigen::Vector3d color;
    for (int c = 0; c < 3; ++c) color[c] = in.U8("R G B");
    in.F64("ERROR");
    in.Skip(in.U64("TRACK length"), 4 + 4, "TRACK");
    PC_CHECK_INPUT(position.allFinite(),
                   "{} point {} (POINT3D_ID {}, byte {}): X Y Z hold NaN or Inf",
                   file,
                   i + 1,
                   id,
                   start);
    points.positions.push_back(position);
    points.colors.push_back(color);
  }
  in.ExpectEnd(count, "points");
  return points;
}

}  // namespace posecompass
