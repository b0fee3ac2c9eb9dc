// The 4x4 similarity of --splat-from-world (16 numbers, row-major).
#include "fuzz/fuzz_target.h"
#include "posecompass/io/dataset.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  posecompass::fuzz::ExpectOnlyInputError([&] {
    const posecompass::Similarity similarity =
        posecompass::ParseSimilarity(posecompass::fuzz::Bytes(data, size), "splat_from_world.txt");
    posecompass::fuzz::Check(similarity.scale > 0);
  });
  return 0;
}
