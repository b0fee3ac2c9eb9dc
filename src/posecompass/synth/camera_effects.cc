#include "posecompass/synth/camera_effects.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "posecompass/util/error.h"
#include "posecompass/util/random.h"

namespace posecompass {

namespace {

// A standard normal draw (Box-Muller, the cosine branch).
double NextNormal(CounterRng* rng) {
  const double u1 = std::max(rng->NextUniform(), 1e-300);
  const double u2 = rng->NextUniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

}  // namespace

void CameraEffects::Check() const {
  PC_CHECK_INPUT(
      exposure_sigma >= 0 && blur_sigma_px >= 0 && noise_sigma >= 0,
      "camera effects must be >= 0 (exposure_sigma {}, blur_sigma_px {}, noise_sigma {})",
      exposure_sigma,
      blur_sigma_px,
      noise_sigma);
}

Image GaussianBlur(const Image& image, double sigma) {
  const int radius = static_cast<int>(std::ceil(3.0 * sigma));
  std::vector<float> kernel(static_cast<size_t>(2 * radius + 1));
  float sum = 0.0f;
  for (int k = -radius; k <= radius; ++k) {
    kernel[static_cast<size_t>(k + radius)] =
        static_cast<float>(std::exp(-0.5 * k * k / (sigma * sigma)));
    sum += kernel[static_cast<size_t>(k + radius)];
  }
  for (float& weight : kernel) weight /= sum;
  const auto pass = [&](const Image& in, int dx, int dy) {
    Image out(in.width, in.height, in.channels);
    for (int y = 0; y < in.height; ++y) {
      for (int x = 0; x < in.width; ++x) {
        for (int c = 0; c < in.channels; ++c) {
          float value = 0.0f;
          for (int k = -radius; k <= radius; ++k) {
            const int sx = std::clamp(x + k * dx, 0, in.width - 1);
            const int sy = std::clamp(y + k * dy, 0, in.height - 1);
            value += kernel[static_cast<size_t>(k + radius)] * in.at(sx, sy, c);
          }
          out.at(x, y, c) = value;
        }
      }
    }
    return out;
  };
  return pass(pass(image, 1, 0), 0, 1);
}

Image CaptureFrame(const Image& render,
                   const CameraEffects& effects,
                   uint64_t seed,
                   uint64_t frame) {
  CounterRng exposure(seed, frame, 0);
  const float gain = static_cast<float>(std::exp(effects.exposure_sigma * NextNormal(&exposure)));
  Image image = effects.blur_sigma_px > 0 ? GaussianBlur(render, effects.blur_sigma_px) : render;
  CounterRng noise(seed, frame, 1);
  for (float& value : image.data) {
    const double noisy = gain * value + effects.noise_sigma * NextNormal(&noise);
    value = static_cast<float>(std::clamp(noisy, 0.0, 1.0));
  }
  return image;
}

}  // namespace posecompass
