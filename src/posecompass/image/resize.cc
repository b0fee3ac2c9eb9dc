#include "posecompass/image/resize.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

// One output sample along an axis as a weighted sum of input samples.
struct Tap {
  int index;
  double weight;
};
using AxisTaps = std::vector<std::vector<Tap>>;  // [output size][taps]

AxisTaps AreaTaps(int in, int out) {
  AxisTaps taps(out);
  const double scale = static_cast<double>(in) / out;
  for (int o = 0; o < out; ++o) {
    const double lo = o * scale;
    const double hi = (o + 1) * scale;
    const int first = static_cast<int>(std::floor(lo));
    const int last = std::min(in - 1, static_cast<int>(std::ceil(hi)) - 1);
    for (int i = first; i <= last; ++i) {
      const double covered = std::min(hi, i + 1.0) - std::max(lo, static_cast<double>(i));
      if (covered > 0.0) taps[o].push_back({i, covered / scale});
    }
  }
  return taps;
}

AxisTaps BilinearTaps(int in, int out) {
  AxisTaps taps(out);
  const double scale = static_cast<double>(in) / out;
  for (int o = 0; o < out; ++o) {
    const double u = std::clamp((o + 0.5) * scale - 0.5, 0.0, static_cast<double>(in - 1));
    const int i0 = static_cast<int>(std::floor(u));
    const int i1 = std::min(i0 + 1, in - 1);
    const double t = u - i0;
    taps[o].push_back({i0, 1.0 - t});
    if (i1 != i0 && t > 0.0) taps[o].push_back({i1, t});
  }
  return taps;
}

// Separable resampling: rows first (into double), then columns.
Image Resample(const Image& image, const AxisTaps& x_taps, const AxisTaps& y_taps) {
  const int out_w = static_cast<int>(x_taps.size());
  const int out_h = static_cast<int>(y_taps.size());
  const int c = image.channels;
  std::vector<double> rows(static_cast<size_t>(image.height) * out_w * c, 0.0);  // [H, w, C]
  for (int y = 0; y < image.height; ++y) {
    double* out = rows.data() + static_cast<size_t>(y) * out_w * c;
    for (int x = 0; x < out_w; ++x) {
      for (const Tap& tap : x_taps[x]) {
        const float* in = &image.data[(static_cast<size_t>(y) * image.width + tap.index) * c];
        for (int k = 0; k < c; ++k) out[x * c + k] += tap.weight * in[k];
      }
    }
  }
  Image result(out_w, out_h, c);
  const size_t row_size = static_cast<size_t>(out_w) * c;
  std::vector<double> accumulator(row_size);
  for (int y = 0; y < out_h; ++y) {
    std::fill(accumulator.begin(), accumulator.end(), 0.0);
    for (const Tap& tap : y_taps[y]) {
      const double* in = rows.data() + static_cast<size_t>(tap.index) * row_size;
      for (size_t i = 0; i < row_size; ++i) accumulator[i] += tap.weight * in[i];
    }
    float* out = result.data.data() + static_cast<size_t>(y) * row_size;
    for (size_t i = 0; i < row_size; ++i) out[i] = static_cast<float>(accumulator[i]);
  }
  return result;
}

void CheckResize(const Image& image, int width, int height) {
  PC_CHECK_INPUT(!image.empty() && image.data.size() == image.pixels() * image.channels,
                 "cannot resize an empty or inconsistent {}x{}x{} image",
                 image.width,
                 image.height,
                 image.channels);
  PC_CHECK_INPUT(
      width > 0 && height > 0, "resize target {}x{} must be at least 1x1", width, height);
}

}  // namespace

Image ResizeArea(const Image& image, int width, int height) {
  CheckResize(image, width, height);
  return Resample(image, AreaTaps(image.width, width), AreaTaps(image.height, height));
}

Image ResizeBilinear(const Image& image, int width, int height) {
  CheckResize(image, width, height);
  return Resample(image, BilinearTaps(image.width, width), BilinearTaps(image.height, height));
}

}  // namespace posecompass
