// Per-Gaussian accessors shared by the synth module's sources (internal): the
// degree-0 colour through f_dc, positions and opacity logits.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstddef>

#include "posecompass/scene/gaussians.h"

namespace posecompass::synth_internal {

inline constexpr double kShC0 = 0.28209479177387814;

inline float Logit(double p) { return static_cast<float>(std::log(p / (1.0 - p))); }

inline void SetColor(size_t i, const Eigen::Vector3f& rgb, GaussianScene* scene) {
  const size_t k = static_cast<size_t>(scene->sh_coefficients());
  for (size_t c = 0; c < 3; ++c) {
    scene->sh[(i * 3 + c) * k] = static_cast<float>((rgb[static_cast<int>(c)] - 0.5) / kShC0);
  }
}

inline Eigen::Vector3f GetColor(size_t i, const GaussianScene& scene) {
  const size_t k = static_cast<size_t>(scene.sh_coefficients());
  Eigen::Vector3f rgb;
  for (size_t c = 0; c < 3; ++c) {
    rgb[static_cast<int>(c)] = static_cast<float>(scene.sh[(i * 3 + c) * k] * kShC0 + 0.5);
  }
  return rgb;
}

inline Eigen::Vector3f Position(size_t i, const GaussianScene& scene) {
  return Eigen::Vector3f(
      scene.positions[3 * i], scene.positions[3 * i + 1], scene.positions[3 * i + 2]);
}

}  // namespace posecompass::synth_internal
