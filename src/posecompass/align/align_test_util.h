// Helpers shared by the alignment tests.
#pragma once

#include <algorithm>
#include <cmath>

#include "posecompass/image/image.h"

namespace posecompass::align_test {

// What a camera might do to a render: a colour cast, then a 3x3 box blur.
inline Image CastAndBlur(const Image& render) {
  const float gain[3] = {1.15f, 0.95f, 0.75f};
  const float offset[3] = {0.03f, 0.0f, -0.02f};
  Image cast = render;
  for (size_t p = 0; p < cast.pixels(); ++p) {
    for (size_t c = 0; c < 3; ++c) {
      cast.data[3 * p + c] = std::clamp(gain[c] * cast.data[3 * p + c] + offset[c], 0.0f, 1.0f);
    }
  }
  Image blurred = cast;
  for (int y = 0; y < cast.height; ++y) {
    for (int x = 0; x < cast.width; ++x) {
      for (int c = 0; c < 3; ++c) {
        float sum = 0.0f;
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) {
            sum += cast.at(
                std::clamp(x + dx, 0, cast.width - 1), std::clamp(y + dy, 0, cast.height - 1), c);
          }
        }
        blurred.at(x, y, c) = sum / 9.0f;
      }
    }
  }
  return blurred;
}

// Mean absolute difference of two images of one size.
inline double MeanAbsDifference(const Image& a, const Image& b) {
  double sum = 0.0;
  for (size_t k = 0; k < a.data.size(); ++k)
    sum += std::abs(static_cast<double>(a.data[k]) - b.data[k]);
  return sum / static_cast<double>(a.data.size());
}

}  // namespace posecompass::align_test
