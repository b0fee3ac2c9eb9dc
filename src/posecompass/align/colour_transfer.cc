#include "posecompass/align/colour_transfer.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "posecompass/util/error.h"

namespace posecompass {

namespace {

// D65 reference white, XYZ with Y = 1.
constexpr double kWhite[3] = {0.95047, 1.0, 1.08883};
constexpr double kEpsilon = 216.0 / 24389.0;  // (6/29)^3
constexpr double kKappa = 24389.0 / 27.0;

double SrgbToLinear(double v) {
  return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
}
double LinearToSrgb(double v) {
  return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
}
double LabF(double t) { return t > kEpsilon ? std::cbrt(t) : (kKappa * t + 16.0) / 116.0; }
double LabFInverse(double f) {
  const double cube = f * f * f;
  return cube > kEpsilon ? cube : (116.0 * f - 16.0) / kKappa;
}

}  // namespace

void CheckRgbImage(const Image& image, const char* what) {
  PC_CHECK_INPUT(
      image.channels == 3 && !image.empty(), "{} must be a non-empty 3-channel image", what);
}

Image SrgbToLab(const Image& rgb) {
  CheckRgbImage(rgb, "the image to convert to Lab");
  Image lab(rgb.width, rgb.height, 3);
  for (size_t p = 0; p < rgb.pixels(); ++p) {
    const double r = SrgbToLinear(rgb.data[3 * p]);
    const double g = SrgbToLinear(rgb.data[3 * p + 1]);
    const double b = SrgbToLinear(rgb.data[3 * p + 2]);
    const double x = (0.4124564 * r + 0.3575761 * g + 0.1804375 * b) / kWhite[0];
    const double y = (0.2126729 * r + 0.7151522 * g + 0.0721750 * b) / kWhite[1];
    const double z = (0.0193339 * r + 0.1191920 * g + 0.9503041 * b) / kWhite[2];
    const double fx = LabF(x), fy = LabF(y), fz = LabF(z);
    lab.data[3 * p] = static_cast<float>(116.0 * fy - 16.0);
    lab.data[3 * p + 1] = static_cast<float>(500.0 * (fx - fy));
    lab.data[3 * p + 2] = static_cast<float>(200.0 * (fy - fz));
  }
  return lab;
}

Image LabToSrgb(const Image& lab) {
  CheckRgbImage(lab, "the Lab image to convert");
  Image rgb(lab.width, lab.height, 3);
  for (size_t p = 0; p < lab.pixels(); ++p) {
    const double fy = (lab.data[3 * p] + 16.0) / 116.0;
    const double fx = fy + lab.data[3 * p + 1] / 500.0;
    const double fz = fy - lab.data[3 * p + 2] / 200.0;
    const double x = kWhite[0] * LabFInverse(fx);
    const double y = kWhite[1] * LabFInverse(fy);
    const double z = kWhite[2] * LabFInverse(fz);
    const double r = 3.2404542 * x - 1.5371385 * y - 0.4985314 * z;
    const double g = -0.9692660 * x + 1.8760108 * y + 0.0415560 * z;
    const double b = 0.0556434 * x - 0.2040259 * y + 1.0572252 * z;
    rgb.data[3 * p] = static_cast<float>(LinearToSrgb(std::max(0.0, r)));
    rgb.data[3 * p + 1] = static_cast<float>(LinearToSrgb(std::max(0.0, g)));
    rgb.data[3 * p + 2] = static_cast<float>(LinearToSrgb(std::max(0.0, b)));
  }
  return rgb;
}

ChannelStats ComputeChannelStats(const Image& image) {
  CheckRgbImage(image, "the image");
  ChannelStats stats;
  const double n = static_cast<double>(image.pixels());
  for (int c = 0; c < 3; ++c) {
    double sum = 0.0;
    for (size_t p = 0; p < image.pixels(); ++p) sum += image.data[3 * p + static_cast<size_t>(c)];
    const double mean = sum / n;
    double squares = 0.0;
    for (size_t p = 0; p < image.pixels(); ++p) {
      const double d = image.data[3 * p + static_cast<size_t>(c)] - mean;
      squares += d * d;
    }
    stats.mean[static_cast<size_t>(c)] = mean;
    stats.stddev[static_cast<size_t>(c)] = std::sqrt(squares / n);
  }
  return stats;
}

Image ReinhardTransfer(const Image& source, const Image& reference) {
  CheckRgbImage(source, "the render");
  CheckRgbImage(reference, "the reference image");
  Image lab = SrgbToLab(source);
  const ChannelStats from = ComputeChannelStats(lab);
  const ChannelStats to = ComputeChannelStats(SrgbToLab(reference));
  for (size_t c = 0; c < 3; ++c) {
    const double scale = from.stddev[c] > 1e-9 ? to.stddev[c] / from.stddev[c] : 1.0;
    for (size_t p = 0; p < lab.pixels(); ++p) {
      float& v = lab.data[3 * p + c];
      v = static_cast<float>((v - from.mean[c]) * scale + to.mean[c]);
    }
  }
  Image rgb = LabToSrgb(lab);
  for (float& v : rgb.data) v = std::clamp(v, 0.0f, 1.0f);
  return rgb;
}

namespace {

// Distinct values of one channel, ascending, with their cumulative frequency
// (fraction of pixels <= the value).
struct ChannelQuantiles {
  std::vector<float> values;
  std::vector<double> cumulative;
};

ChannelQuantiles Quantiles(const Image& image, int channel) {
  std::vector<float> sorted(image.pixels());
  for (size_t p = 0; p < image.pixels(); ++p)
    sorted[p] = image.data[3 * p + static_cast<size_t>(channel)];
  std::sort(sorted.begin(), sorted.end());
  ChannelQuantiles quantiles;
  const double n = static_cast<double>(sorted.size());
  for (size_t i = 0; i < sorted.size(); ++i) {
    if (i + 1 < sorted.size() && sorted[i + 1] == sorted[i]) continue;
    quantiles.values.push_back(sorted[i]);
    quantiles.cumulative.push_back(static_cast<double>(i + 1) / n);
  }
  return quantiles;
}

// The reference value at cumulative frequency q, linear between its points.
float InterpolateQuantile(const ChannelQuantiles& reference, double q) {
  const auto& cdf = reference.cumulative;
  if (q <= cdf.front()) return reference.values.front();
  if (q >= cdf.back()) return reference.values.back();
  const size_t upper =
      static_cast<size_t>(std::lower_bound(cdf.begin(), cdf.end(), q) - cdf.begin());
  const size_t lower = upper - 1;
  const double t = (q - cdf[lower]) / (cdf[upper] - cdf[lower]);
  return static_cast<float>(reference.values[lower] +
                            t * (reference.values[upper] - reference.values[lower]));
}

}  // namespace

Image MatchHistograms(const Image& source, const Image& reference) {
  CheckRgbImage(source, "the render");
  CheckRgbImage(reference, "the reference image");
  Image matched = source;
  for (int c = 0; c < 3; ++c) {
    const ChannelQuantiles from = Quantiles(source, c);
    const ChannelQuantiles to = Quantiles(reference, c);
    std::vector<float> mapped(from.values.size());
    for (size_t u = 0; u < from.values.size(); ++u)
      mapped[u] = InterpolateQuantile(to, from.cumulative[u]);
    for (size_t p = 0; p < matched.pixels(); ++p) {
      float& v = matched.data[3 * p + static_cast<size_t>(c)];
      const size_t u = static_cast<size_t>(
          std::lower_bound(from.values.begin(), from.values.end(), v) - from.values.begin());
      v = mapped[u];
    }
  }
  return matched;
}

}  // namespace posecompass
