// libFuzzer target for the scene readers: every input goes to the PLY reader
// (with and without drop_invalid), then to the SPZ and .splat readers. A bad
// input must end in InputError; any other exception, a crash or a sanitizer
// report is a bug. Built and run by scripts/fuzz_ply.sh, not by CMake.
#include <spdlog/spdlog.h>

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "posecompass/scene/scene_io.h"
#include "posecompass/util/error.h"

namespace {

template <typename Reader>
void Feed(Reader reader, std::string_view bytes, std::string_view name, bool drop_invalid) {
  posecompass::SceneReadOptions options;
  options.drop_invalid = drop_invalid;
  posecompass::SceneReadSummary summary;
  try {
    const posecompass::GaussianScene scene = reader(bytes, name, options, &summary);
    if (scene.size() != summary.gaussians) __builtin_trap();
  } catch (const posecompass::InputError&) {
    // The expected outcome for a malformed file.
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  spdlog::set_level(spdlog::level::off);  // warnings for odd inputs are expected here
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  Feed(posecompass::ReadPlyFromMemory, bytes, "fuzz.ply", false);
  Feed(posecompass::ReadPlyFromMemory, bytes, "fuzz.ply", true);
  Feed(posecompass::ReadSpzFromMemory, bytes, "fuzz.spz", true);
  Feed(posecompass::ReadSplatFromMemory, bytes, "fuzz.splat", true);
  return 0;
}
