// A 3D Gaussian Splatting scene in memory, in the raw (pre-activation) terms of
// the graphdeco-inria PLY: log scales, opacity logits, unnormalised rotations.
#pragma once

#include <cstddef>
#include <vector>

namespace posecompass {

struct GaussianScene {
  int sh_degree = 0;                  // 0..3; coefficients per channel = (sh_degree + 1)^2
  std::vector<float> positions;       // [N, 3], scene frame
  std::vector<float> log_scales;      // [N, 3], scale = exp(log_scale)
  std::vector<float> rotations;       // [N, 4], w x y z, normalised when used
  std::vector<float> opacity_logits;  // [N], opacity = sigmoid(logit); +/-inf allowed
  std::vector<float> sh;              // [N, 3, K], channel-major, k = 0 is f_dc

  size_t size() const { return opacity_logits.size(); }
  int sh_coefficients() const { return (sh_degree + 1) * (sh_degree + 1); }
  // Resizes every array for n Gaussians (contents unspecified for new entries).
  void Resize(size_t n) {
    positions.resize(3 * n);
    log_scales.resize(3 * n);
    rotations.resize(4 * n);
    opacity_logits.resize(n);
    sh.resize(3 * static_cast<size_t>(sh_coefficients()) * n);
  }
};

}  // namespace posecompass
