// Image pairs for the training loss tests (ssim_loss_test.cc and
// ssim_loss_torch_test.cc): render and target differ by at least 0.01 in
// every value, so that no finite difference step crosses the kink of |x - y|.
#pragma once

#include <cmath>
#include <random>
#include <utility>

#include "posecompass/image/image.h"

namespace posecompass {

// Uniform values in [0, 1], independent in render and target.
inline std::pair<Image, Image> RandomLossPair(int width, int height, int channels, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  Image render(width, height, channels);
  Image target(width, height, channels);
  for (size_t i = 0; i < render.data.size(); ++i) {
    render.data[i] = uniform(rng);
    target.data[i] = uniform(rng);
    if (std::abs(render.data[i] - target.data[i]) < 0.01f) {
      target.data[i] = render.data[i] + (render.data[i] < 0.5f ? 0.05f : -0.05f);
    }
  }
  return {render, target};
}

// A smooth pattern with a flat rectangle (both images constant there, where
// the local variances vanish and float's rounding of E[x^2] - mu^2 matters
// most) and the target offset from the render by 0.01 to 0.05.
inline std::pair<Image, Image> SmoothLossPair(int width, int height, int channels) {
  Image render(width, height, channels);
  Image target(width, height, channels);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const bool flat = x >= width / 3 && x < 2 * width / 3 && y >= height / 4 && y < height / 2;
      for (int c = 0; c < channels; ++c) {
        const float smooth = 0.5f + 0.3f * std::sin(x * 0.23f + c) * std::cos(y * 0.17f);
        render.at(x, y, c) = flat ? 0.4f : smooth;
        target.at(x, y, c) = flat ? 0.45f : smooth + 0.03f + 0.02f * std::sin(x * 0.31f + y * 0.2f);
      }
    }
  }
  return {render, target};
}

}  // namespace posecompass
