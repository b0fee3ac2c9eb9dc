// Classical syn2real colour alignment (DESIGN §6): Reinhard's statistics
// transfer in CIE Lab and per-channel histogram matching. Images are sRGB
// floats in [0, 1], 3 channels.
#pragma once

#include <array>

#include "posecompass/image/image.h"

namespace posecompass {

// Throws InputError unless `image` is a non-empty 3-channel image; `what`
// names it in the message.
void CheckRgbImage(const Image& image, const char* what);

// sRGB (D65) to CIE L*a*b* and back, per pixel. L in [0, 100].
Image SrgbToLab(const Image& rgb);
Image LabToSrgb(const Image& lab);

// Per-channel mean and (population) standard deviation.
struct ChannelStats {
  std::array<double, 3> mean{};
  std::array<double, 3> stddev{};
};
ChannelStats ComputeChannelStats(const Image& image);

// Reinhard et al. 2001, in CIE Lab: each channel of `source` is shifted and
// scaled to the mean and standard deviation of `reference`'s (a constant
// channel is only shifted); the result is converted back and clamped to [0, 1].
// The images may differ in size.
Image ReinhardTransfer(const Image& source, const Image& reference);

// Per-channel histogram matching: each distinct value of a `source` channel
// maps to the `reference` quantile at that value's cumulative frequency
// (linear between the reference's distinct values), so the output's CDF
// follows the reference's. The images may differ in size.
Image MatchHistograms(const Image& source, const Image& reference);

}  // namespace posecompass
