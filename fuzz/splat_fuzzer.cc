// antimatter15 .splat scenes (DESIGN §6), with and without drop_invalid.
#include "fuzz/fuzz_target.h"
#include "posecompass/scene/scene_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes = posecompass::fuzz::Bytes(data, size);
  for (const bool drop_invalid : {false, true}) {
    posecompass::SceneReadOptions options;
    options.drop_invalid = drop_invalid;
    posecompass::SceneReadSummary summary;
    posecompass::fuzz::ExpectOnlyInputError([&] {
      const posecompass::GaussianScene scene =
          posecompass::ReadSplatFromMemory(bytes, "fuzz.splat", options, &summary);
      posecompass::fuzz::Check(scene.size() == summary.gaussians &&
                               summary.gaussians + summary.dropped == size / 32);
    });
  }
  return 0;
}
