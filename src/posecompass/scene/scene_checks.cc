#include "posecompass/scene/scene_checks.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "posecompass/util/error.h"

namespace posecompass::scene_internal {
namespace {

constexpr const char* kPositionNames[3] = {"x", "y", "z"};
constexpr const char* kScaleNames[3] = {"scale_0", "scale_1", "scale_2"};
constexpr const char* kRotationNames[4] = {"rot_0", "rot_1", "rot_2", "rot_3"};

// Why Gaussian `i` is invalid, or an empty string when it is fine.
std::string Problem(const GaussianScene& scene, size_t i) {
  const auto describe = [](const char* property, float value) {
    return fmt::format("{} is {}", property, value);
  };
  for (int a = 0; a < 3; ++a) {
    const float value = scene.positions[3 * i + a];
    if (!std::isfinite(value)) return describe(kPositionNames[a], value);
  }
  for (int a = 0; a < 3; ++a) {
    const float value = scene.log_scales[3 * i + a];
    if (!std::isfinite(value)) return describe(kScaleNames[a], value);
  }
  double norm2 = 0.0;
  for (int a = 0; a < 4; ++a) {
    const float value = scene.rotations[4 * i + a];
    if (!std::isfinite(value)) return describe(kRotationNames[a], value);
    norm2 += static_cast<double>(value) * value;
  }
  if (!(norm2 > 0.0)) return "rotation rot_0..3 has zero length";
  // +/-inf is the limit of sigmoid (opacity 1 or 0); only NaN is invalid.
  if (std::isnan(scene.opacity_logits[i])) return describe("opacity", scene.opacity_logits[i]);
  const int k_count = scene.sh_coefficients();
  for (int c = 0; c < 3; ++c) {
    for (int k = 0; k < k_count; ++k) {
      const float value = scene.sh[(3 * i + c) * k_count + k];
      if (!std::isfinite(value)) return describe(ShPropertyName(c, k, k_count).c_str(), value);
    }
  }
  return {};
}

// Moves Gaussian `from` to slot `to` (to < from).
void MoveGaussian(GaussianScene* scene, size_t from, size_t to) {
  const auto move = [from, to](std::vector<float>& values, size_t width) {
    std::copy_n(values.data() + from * width, width, values.data() + to * width);
  };
  move(scene->positions, 3);
  move(scene->log_scales, 3);
  move(scene->rotations, 4);
  move(scene->opacity_logits, 1);
  move(scene->sh, 3 * static_cast<size_t>(scene->sh_coefficients()));
}

}  // namespace

std::string ShPropertyName(int channel, int k, int coefficients) {
  if (k == 0) return fmt::format("f_dc_{}", channel);
  return fmt::format("f_rest_{}", channel * (coefficients - 1) + k - 1);
}

void CheckValues(GaussianScene* scene,
                 std::string_view name,
                 std::string_view noun,
                 const SceneReadOptions& options,
                 SceneReadSummary* summary) {
  const size_t n = scene->size();
  size_t kept = 0;
  size_t dropped = 0;
  std::string first_problem;
  for (size_t i = 0; i < n; ++i) {
    std::string problem = Problem(*scene, i);
    if (problem.empty()) {
      if (kept != i) MoveGaussian(scene, i, kept);
      ++kept;
      continue;
    }
    PC_CHECK_INPUT(options.drop_invalid,
                   "{}: {} {}: {} (use --drop-invalid to skip such Gaussians)",
                   name,
                   noun,
                   i,
                   problem);
    if (dropped == 0) first_problem = fmt::format("{} {}: {}", noun, i, problem);
    ++dropped;
  }
  if (dropped > 0) {
    scene->Resize(kept);
    AddWarning(
        summary,
        fmt::format(
            "{}: dropped {} invalid Gaussians of {} (first: {})", name, dropped, n, first_problem));
  }
  if (summary != nullptr) {
    summary->gaussians = kept;
    summary->dropped = dropped;
  }
}

void CheckShape(const GaussianScene& scene, std::string_view what) {
  const size_t n = scene.size();
  PC_CHECK_INPUT(scene.sh_degree >= 0 && scene.sh_degree <= 3,
                 "{}: SH degree {} (expected 0..3)",
                 what,
                 scene.sh_degree);
  const size_t k_count = static_cast<size_t>(scene.sh_coefficients());
  PC_CHECK_INPUT(scene.positions.size() == 3 * n && scene.log_scales.size() == 3 * n &&
                     scene.rotations.size() == 4 * n && scene.sh.size() == 3 * k_count * n,
                 "{}: scene arrays disagree in size (opacities {}, positions {}, log_scales {}, "
                 "rotations {}, sh {} for SH degree {})",
                 what,
                 n,
                 scene.positions.size(),
                 scene.log_scales.size(),
                 scene.rotations.size(),
                 scene.sh.size(),
                 scene.sh_degree);
}

float OpacityLogitFromByte(uint8_t b) {
  if (b == 0) return -std::numeric_limits<float>::infinity();
  if (b == 255) return std::numeric_limits<float>::infinity();
  return static_cast<float>(std::log(static_cast<double>(b) / (255.0 - b)));
}

void AddWarning(SceneReadSummary* summary, std::string message) {
  spdlog::warn("{}", message);
  if (summary != nullptr) summary->warnings.push_back(std::move(message));
}

}  // namespace posecompass::scene_internal
