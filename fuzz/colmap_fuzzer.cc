// COLMAP text models (DESIGN §3). An input is cameras.txt, a NUL byte, then
// images.txt (no NUL: the whole input is both). When cameras.txt does not
// parse, images.txt is read against one PINHOLE camera with id 1, so both
// parsers see every input.
#include <cstring>

#include "fuzz/fuzz_target.h"
#include "posecompass/io/readers.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace internal = posecompass::internal;
  const std::string_view bytes = posecompass::fuzz::Bytes(data, size);
  const size_t nul = bytes.find('\0');
  const std::string_view cameras_text = bytes.substr(0, nul);
  const std::string_view images_text =
      nul == std::string_view::npos ? bytes : bytes.substr(nul + 1);
  std::map<long long, internal::ColmapCamera> cameras = {
      {1, {posecompass::Intrinsics{500, 500, 320, 240, 640, 480}, std::nullopt}}};
  posecompass::fuzz::ExpectOnlyInputError(
      [&] { cameras = internal::ParseColmapCameras(cameras_text, "cameras.txt"); });
  posecompass::fuzz::ExpectOnlyInputError([&] {
    posecompass::Dataset dataset;
    internal::ParseColmapImages(images_text, "images.txt", cameras, "images", &dataset);
    posecompass::fuzz::Check(dataset.frames.empty() || dataset.intrinsics.has_value());
    for (const posecompass::Frame& frame : dataset.frames) {
      posecompass::fuzz::Check(!frame.name.empty() && frame.world_from_cam.translation.allFinite());
    }
    internal::KeepEveryNthSplit(&dataset, posecompass::DatasetOptions::kDefaultTestEvery);
  });
  return 0;
}
