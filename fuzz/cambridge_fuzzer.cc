// Cambridge Landmarks dataset_train.txt / dataset_test.txt (DESIGN §3).
#include "fuzz/fuzz_target.h"
#include "posecompass/io/readers.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  posecompass::fuzz::ExpectOnlyInputError([&] {
    const auto frames = posecompass::internal::ParseCambridgeFrames(
        posecompass::fuzz::Bytes(data, size), "dataset_train.txt", "fuzz");
    for (const posecompass::Frame& frame : frames) {
      posecompass::fuzz::Check(!frame.name.empty() && frame.world_from_cam.translation.allFinite());
    }
  });
  return 0;
}
