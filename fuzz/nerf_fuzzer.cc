// NeRF / nerfstudio transforms.json (DESIGN §3).
#include "fuzz/fuzz_target.h"
#include "posecompass/io/readers.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  posecompass::fuzz::ExpectOnlyInputError([&] {
    posecompass::Dataset dataset;
    posecompass::internal::ParseTransformsJson(
        posecompass::fuzz::Bytes(data, size), "fuzz/transforms.json", &dataset);
    for (const posecompass::Frame& frame : dataset.frames) {
      posecompass::fuzz::Check(frame.world_from_cam.translation.allFinite());
    }
    posecompass::internal::KeepEveryNthSplit(&dataset,
                                             posecompass::DatasetOptions::kDefaultTestEvery);
  });
  return 0;
}
