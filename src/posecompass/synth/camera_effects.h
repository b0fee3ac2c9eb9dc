// What a real camera adds to a perfect render: a per-frame exposure gain,
// optical blur and sensor noise, for "real" frames made from a synthetic scene.
#pragma once

#include <cstdint>

#include "posecompass/image/image.h"

namespace posecompass {

struct CameraEffects {
  double exposure_sigma = 0.15;  // per-frame gain exp(N(0, sigma)), log units
  double blur_sigma_px = 0.7;    // Gaussian blur, pixels (0: none)
  double noise_sigma = 0.01;     // additive Gaussian noise, intensity units in [0, 1]

  // Throws InputError unless every field is >= 0.
  void Check() const;
};

// A "real" frame: the render blurred (separable, replicated borders), times
// the gain, plus noise, clamped to [0, 1]; `frame` keys the random draws, so
// a frame is the same whatever order frames are made in.
Image CaptureFrame(const Image& render,
                   const CameraEffects& effects,
                   uint64_t seed,
                   uint64_t frame);

// A separable Gaussian blur of standard deviation `sigma` pixels (> 0) with a
// kernel of radius ceil(3 sigma) and replicated borders.
Image GaussianBlur(const Image& image, double sigma);

}  // namespace posecompass
