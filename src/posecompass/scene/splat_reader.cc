// antimatter15 .splat reader: 32 bytes a splat, no header.
//   bytes  0..11  position x y z, float32
//   bytes 12..23  linear scale, float32 (stored here as its log)
//   bytes 24..27  RGBA, uint8: colour = 0.5 + C0 * f_dc, A = opacity
//   bytes 28..31  rotation w x y z, uint8: q * 128 + 128
#include <fmt/format.h>

#include <cmath>
#include <cstring>

#include "posecompass/scene/scene_checks.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

constexpr size_t kSplatBytes = 32;
constexpr double kShC0 = 0.28209479177387814;  // the degree-0 real SH constant

float LoadFloat32(const char* p) {
  float value;
  std::memcpy(&value, p, sizeof(float));
  return value;
}

}  // namespace

GaussianScene ReadSplatFromMemory(std::string_view bytes,
                                  std::string_view name,
                                  const SceneReadOptions& options,
                                  SceneReadSummary* summary) {
  if (summary != nullptr) *summary = SceneReadSummary{};
  PC_CHECK_INPUT(bytes.size() % kSplatBytes == 0,
                 "{}: {} bytes is not a whole number of 32-byte splats (splat {} is cut off)",
                 name,
                 bytes.size(),
                 bytes.size() / kSplatBytes);
  const size_t n = bytes.size() / kSplatBytes;
  GaussianScene scene;
  scene.sh_degree = 0;
  scene.Resize(n);
  for (size_t i = 0; i < n; ++i) {
    const char* record = bytes.data() + i * kSplatBytes;
    const auto* u8 = reinterpret_cast<const uint8_t*>(record);
    for (size_t a = 0; a < 3; ++a) {
      scene.positions[3 * i + a] = LoadFloat32(record + 4 * a);
      // log of a zero, negative or NaN scale is -inf or NaN: CheckValues reports it.
      scene.log_scales[3 * i + a] = std::log(LoadFloat32(record + 12 + 4 * a));
    }
    for (int c = 0; c < 3; ++c) {
      scene.sh[3 * i + c] = static_cast<float>((u8[24 + c] / 255.0 - 0.5) / kShC0);
    }
    scene.opacity_logits[i] = scene_internal::OpacityLogitFromByte(u8[27]);
    for (int a = 0; a < 4; ++a) {
      scene.rotations[4 * i + a] = (static_cast<float>(u8[28 + a]) - 128.0f) / 128.0f;
    }
  }
  if (n == 0) scene_internal::AddWarning(summary, fmt::format("{}: no splats", name));
  if (summary != nullptr) summary->format = SceneFormat::kSplat;
  scene_internal::CheckValues(&scene, name, "splat", options, summary);
  return scene;
}

}  // namespace posecompass
