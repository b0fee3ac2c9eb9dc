// COLMAP binary models (DESIGN §3). An input is a uint32 length L (little-
// endian), L bytes of cameras.bin, a uint32 length M, M bytes of images.bin,
// and the rest points3D.bin; a length past the end takes what is left. When
// cameras.bin does not parse, images.bin is read against one PINHOLE camera
// with id 1, so every parser sees every input.
#include <algorithm>
#include <cmath>

#include "fuzz/fuzz_target.h"
#include "posecompass/io/colmap_points.h"
#include "posecompass/io/readers.h"

namespace {

// The next part of `bytes`: its uint32 length, then that many bytes.
std::string_view TakePart(std::string_view* bytes) {
  uint32_t length = 0;
  for (size_t i = 0; i < 4 && i < bytes->size(); ++i) {
    length |= uint32_t{static_cast<unsigned char>((*bytes)[i])} << (8 * i);
  }
  bytes->remove_prefix(std::min<size_t>(4, bytes->size()));
  const std::string_view part = bytes->substr(0, length);
  bytes->remove_prefix(part.size());
  return part;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace internal = posecompass::internal;
  using posecompass::fuzz::Check;
  std::string_view bytes = posecompass::fuzz::Bytes(data, size);
  const std::string_view cameras_bytes = TakePart(&bytes);
  const std::string_view images_bytes = TakePart(&bytes);
  const std::string_view points_bytes = bytes;
  std::map<long long, internal::ColmapCamera> cameras = {
      {1, {posecompass::Intrinsics{500, 500, 320, 240, 640, 480}, std::nullopt}}};
  posecompass::fuzz::ExpectOnlyInputError(
      [&] { cameras = internal::ParseColmapCamerasBinary(cameras_bytes, "cameras.bin"); });
  posecompass::fuzz::ExpectOnlyInputError([&] {
    posecompass::Dataset dataset;
    internal::ParseColmapImagesBinary(images_bytes, "images.bin", cameras, "images", &dataset);
    Check(dataset.frames.empty() || dataset.intrinsics.has_value());
    for (const posecompass::Frame& frame : dataset.frames) {
      Check(!frame.name.empty() && frame.world_from_cam.translation.allFinite() &&
            std::abs(frame.world_from_cam.rotation.norm() - 1.0) < 1e-9);
    }
    internal::KeepEveryNthSplit(&dataset, posecompass::DatasetOptions::kDefaultTestEvery);
  });
  posecompass::fuzz::ExpectOnlyInputError([&] {
    const posecompass::ColmapPoints points =
        posecompass::ParseColmapPointsBinary(points_bytes, "points3D.bin");
    Check(points.colors.size() == points.size());
    for (size_t i = 0; i < points.size(); ++i) {
      Check(points.positions[i].allFinite() && points.colors[i].maxCoeff() <= 255);
    }
  });
  return 0;
}
