// PLY scenes (DESIGN §6): every input goes to the PLY reader with and without
// drop_invalid; what it reads must survive the writer and read back the same.
#include <algorithm>
#include <bit>
#include <vector>

#include "fuzz/fuzz_target.h"
#include "posecompass/scene/scene_io.h"

namespace {

using posecompass::fuzz::Check;

bool SameBits(const std::vector<float>& a, const std::vector<float>& b) {
  return std::equal(a.begin(), a.end(), b.begin(), b.end(), [](float x, float y) {
    return std::bit_cast<uint32_t>(x) == std::bit_cast<uint32_t>(y);
  });
}

void Feed(std::string_view bytes, bool drop_invalid) {
  posecompass::SceneReadOptions options;
  options.drop_invalid = drop_invalid;
  posecompass::SceneReadSummary summary;
  posecompass::fuzz::ExpectOnlyInputError([&] {
    const posecompass::GaussianScene scene =
        posecompass::ReadPlyFromMemory(bytes, "fuzz.ply", options, &summary);
    Check(scene.size() == summary.gaussians);
    const posecompass::GaussianScene again = posecompass::fuzz::ExpectNoError([&] {
      return posecompass::ReadPlyFromMemory(posecompass::EncodePly(scene), "again.ply", options);
    });
    Check(again.sh_degree == scene.sh_degree && SameBits(again.positions, scene.positions) &&
          SameBits(again.log_scales, scene.log_scales) &&
          SameBits(again.rotations, scene.rotations) &&
          SameBits(again.opacity_logits, scene.opacity_logits) && SameBits(again.sh, scene.sh));
  });
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes = posecompass::fuzz::Bytes(data, size);
  Feed(bytes, false);
  Feed(bytes, true);
  return 0;
}
