// camera.json ({"width","height","fx","fy","cx","cy"}, DESIGN §3).
#include "fuzz/fuzz_target.h"
#include "posecompass/io/dataset.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  posecompass::fuzz::ExpectOnlyInputError([&] {
    const posecompass::Intrinsics camera =
        posecompass::ParseCameraJson(posecompass::fuzz::Bytes(data, size), "camera.json");
    posecompass::fuzz::Check(camera.width > 0 && camera.height > 0 && camera.fx > 0);
  });
  return 0;
}
