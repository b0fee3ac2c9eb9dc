#include "posecompass/image/image_maps.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

// Fixed-point scale of the n log2 n terms of the entropy.
constexpr double kEntropyScale = 0x1p40;
constexpr int kMaxEntropySamples = 4096;
constexpr int kWindowSamples = kEntropyWindow * kEntropyWindow;

int64_t FixedNLog2N(int n) {
  if (n <= 1) return 0;
  return std::llround(n * std::log2(static_cast<double>(n)) * kEntropyScale);
}

// (T(total) - sum) / (total * 2^40) with T(total) = FixedNLog2N(total): the
// entropy in bits from the fixed-point sum of n log2 n over the bins. One
// expression for every caller.
double EntropyFromSum(int64_t sum, int total, int64_t total_term) {
  return static_cast<double>(total_term - sum) / (static_cast<double>(total) * kEntropyScale);
}

// Table of FixedNLog2N for the counts a 9x9 window can hold.
const std::array<int64_t, kWindowSamples + 1>& NLog2NTable() {
  static const std::array<int64_t, kWindowSamples + 1> table = [] {
    std::array<int64_t, kWindowSamples + 1> t{};
    for (int n = 0; n <= kWindowSamples; ++n) t[n] = FixedNLog2N(n);
    return t;
  }();
  return table;
}

void CheckGray(const Image& image, const char* what) {
  PC_CHECK_INPUT(image.channels == 1 && !image.empty(),
                 "{} needs a non-empty 1-channel image, got {}x{}x{}",
                 what,
                 image.width,
                 image.height,
                 image.channels);
}

void CheckSameSize(const Image& a, const Image& b, const char* what) {
  CheckGray(a, what);
  CheckGray(b, what);
  PC_CHECK_INPUT(a.width == b.width && a.height == b.height,
                 "{} needs images of the same size, got {}x{} and {}x{}",
                 what,
                 a.width,
                 a.height,
                 b.width,
                 b.height);
}

// sum + a * b rounded as the compiler has always built `sum += a * b` here:
// GCC contracts it to one fused multiply-add on FMA hardware (C++'s default
// -ffp-contract=fast), and only if the product has no other use. Written out
// so that keeping the means beside it cannot change f_gs's bits.
inline double AddProduct(double sum, double a, double b) {
#if defined(__FMA__)
  return std::fma(a, b, sum);
#else
  return sum + a * b;
#endif
}

int Clamp(int i, int n) { return i < 0 ? 0 : (i >= n ? n - 1 : i); }

// Sobel magnitude at column x given its left and right neighbour columns.
inline float SobelAt(const float* up, const float* mid, const float* down, int l, int x, int r) {
  const float gx = (up[r] - up[l]) + 2.0f * (mid[r] - mid[l]) + (down[r] - down[l]);
  const float gy = (down[l] + 2.0f * down[x] + down[r]) - (up[l] + 2.0f * up[x] + up[r]);
  return std::sqrt(gx * gx + gy * gy);
}

// Sobel magnitude of one row from the (clamped) rows above, at and below it.
// The interior loop has no clamping, so it vectorises.
void SobelRow(
    const float* up, const float* mid, const float* down, int width, float* __restrict out) {
  out[0] = SobelAt(up, mid, down, 0, 0, std::min(1, width - 1));
  for (int x = 1; x < width - 1; ++x) out[x] = SobelAt(up, mid, down, x - 1, x, x + 1);
  if (width > 1) out[width - 1] = SobelAt(up, mid, down, width - 2, width - 1, width - 1);
}

// Sobel magnitude of the whole image; returns the mean magnitude (double sum
// in row-major order).
double SobelInto(const Image& gray, Image* magnitude) {
  const int w = gray.width;
  const int h = gray.height;
  *magnitude = Image(w, h, 1);
  double sum = 0.0;
  for (int y = 0; y < h; ++y) {
    const float* base = gray.data.data();
    float* out = magnitude->data.data() + static_cast<size_t>(y) * w;
    SobelRow(base + static_cast<size_t>(Clamp(y - 1, h)) * w,
             base + static_cast<size_t>(y) * w,
             base + static_cast<size_t>(Clamp(y + 1, h)) * w,
             w,
             out);
    for (int x = 0; x < w; ++x) sum += out[x];
  }
  return sum / static_cast<double>(gray.pixels());
}

float NormalizeGradient(float magnitude, double mean) {
  return static_cast<float>(magnitude / (mean + 1e-8));
}

// The histogram bins of an image padded by the window radius on each side with
// replicated borders: [H + 8, W + 8].
class PaddedBins {
 public:
  explicit PaddedBins(const Image& gray)
      : width_(gray.width + 2 * kEntropyRadius),
        bins_(static_cast<size_t>(width_) * (gray.height + 2 * kEntropyRadius)) {
    const int height = gray.height + 2 * kEntropyRadius;
    for (int y = 0; y < height; ++y) {
      const int sy = Clamp(y - kEntropyRadius, gray.height);
      for (int x = 0; x < width_; ++x) {
        const int sx = Clamp(x - kEntropyRadius, gray.width);
        bins_[static_cast<size_t>(y) * width_ + x] =
            static_cast<uint8_t>(EntropyBin(gray.at(sx, sy)));
      }
    }
  }

  // Entropy of every window of image row `y` into `out` [W]: a histogram slides
  // along the row, and the sum of n log2 n follows it exactly in integers.
  void EntropyRow(int y, float* out) const {
    const std::array<int64_t, kWindowSamples + 1>& table = NLog2NTable();
    std::array<int, kEntropyBins> counts{};
    const uint8_t* top = bins_.data() + static_cast<size_t>(y) * width_;
    for (int dy = 0; dy < kEntropyWindow; ++dy) {
      for (int dx = 0; dx < kEntropyWindow; ++dx) ++counts[top[dy * width_ + dx]];
    }
    int64_t sum = 0;
    for (int n : counts) sum += table[n];
    const int64_t total_term = table[kWindowSamples];
    const int image_width = width_ - 2 * kEntropyRadius;
    for (int x = 0;; ++x) {
      out[x] = static_cast<float>(EntropyFromSum(sum, kWindowSamples, total_term));
      if (x + 1 == image_width) break;
      for (int dy = 0; dy < kEntropyWindow; ++dy) {
        const uint8_t* row = top + static_cast<ptrdiff_t>(dy) * width_;
        const int leaving = row[x];
        const int entering = row[x + kEntropyWindow];
        if (leaving == entering) continue;  // common in smooth or flat regions
        const int was_leaving = counts[leaving]--;
        const int was_entering = counts[entering]++;
        sum += (table[was_leaving - 1] - table[was_leaving]) +
               (table[was_entering + 1] - table[was_entering]);
      }
    }
  }

 private:
  int width_;
  std::vector<uint8_t> bins_;
};

}  // namespace

Image Luminance(const Image& color) {
  PC_CHECK_INPUT(color.channels == 1 || color.channels == 3 || color.channels == 4,
                 "luminance needs 1, 3 or 4 channels, got {}",
                 color.channels);
  Image y(color.width, color.height, 1);
  const float* in = color.data.data();
  for (size_t i = 0; i < y.data.size(); ++i, in += color.channels) {
    const double value =
        color.channels == 1 ? in[0] : 0.299 * in[0] + 0.587 * in[1] + 0.114 * in[2];
    y.data[i] = value > 0.0 ? (value < 1.0 ? static_cast<float>(value) : 1.0f) : 0.0f;
  }
  return y;
}

Image SobelMagnitude(const Image& gray) {
  CheckGray(gray, "Sobel gradient");
  Image magnitude;
  SobelInto(gray, &magnitude);
  return magnitude;
}

Image NormalizedGradient(const Image& gray) {
  CheckGray(gray, "normalised gradient");
  Image magnitude;
  const double mean = SobelInto(gray, &magnitude);
  for (float& value : magnitude.data) value = NormalizeGradient(value, mean);
  return magnitude;
}

int EntropyBin(float y) {
  if (!(y > 0.0f)) return 0;
  if (y >= 1.0f) return kEntropyBins - 1;
  return static_cast<int>(std::lround(static_cast<double>(y) * 255.0));
}

double HistogramEntropyBits(const std::array<int, kEntropyBins>& counts) {
  int total = 0;
  int64_t sum = 0;
  for (int n : counts) {
    total += n;
    sum += FixedNLog2N(n);
  }
  PC_CHECK_INPUT(total > 0 && total <= kMaxEntropySamples,
                 "histogram entropy needs 1 to {} samples, got {}",
                 kMaxEntropySamples,
                 total);
  return EntropyFromSum(sum, total, FixedNLog2N(total));
}

Image LocalEntropy(const Image& gray) {
  CheckGray(gray, "local entropy");
  const PaddedBins bins(gray);
  Image entropy(gray.width, gray.height, 1);
  for (int y = 0; y < gray.height; ++y) {
    bins.EntropyRow(y, entropy.data.data() + static_cast<size_t>(y) * gray.width);
  }
  return entropy;
}

float StereoRatio(float plus, float minus) {
  return std::fabs(plus - minus) / (std::fabs(plus) + std::fabs(minus) + 1e-8f);
}

Image StereoRatio(const Image& plus, const Image& minus) {
  CheckSameSize(plus, minus, "stereo ratio");
  Image ratio(plus.width, plus.height, 1);
  for (size_t i = 0; i < ratio.data.size(); ++i) {
    ratio.data[i] = StereoRatio(plus.data[i], minus.data[i]);
  }
  return ratio;
}

double Gate(double z) { return 1.0 / (1.0 + std::exp(-10.0 * z)); }

GateValues ObservabilityGates(double opacity,
                              double luminance,
                              double entropy_bits,
                              const GateThresholds& gates) {
  GateValues values;
  values.opacity = Gate(opacity - gates.opacity);
  values.luminance = Gate(luminance - gates.luminance);
  values.entropy = Gate(entropy_bits - gates.entropy_bits);
  return values;
}

double ObservabilityWeight(double opacity,
                           double luminance,
                           double entropy_bits,
                           const GateThresholds& gates) {
  return ObservabilityGates(opacity, luminance, entropy_bits, gates).Weight();
}

Image ObservabilityWeight(const Image& opacity,
                          const Image& luminance,
                          const Image& entropy,
                          const GateThresholds& gates) {
  CheckSameSize(opacity, luminance, "observability weight");
  CheckSameSize(opacity, entropy, "observability weight");
  Image weight(opacity.width, opacity.height, 1);
  for (size_t i = 0; i < weight.data.size(); ++i) {
    weight.data[i] = static_cast<float>(
        ObservabilityWeight(opacity.data[i], luminance.data[i], entropy.data[i], gates));
  }
  return weight;
}

ObservabilityMaps ComputeObservabilityMaps(const Image& center,
                                           const Image& plus,
                                           const Image& minus,
                                           const Image& opacity,
                                           bool keep_maps,
                                           const GateThresholds& gates,
                                           ObservabilityMeans* means) {
  CheckSameSize(center, plus, "observability maps");
  CheckSameSize(center, minus, "observability maps");
  CheckSameSize(center, opacity, "observability maps");
  const int w = center.width;
  const int h = center.height;
  ObservabilityMaps maps;
  Image magnitude;
  const double mean_magnitude = SobelInto(center, &magnitude);
  const PaddedBins bins(center);
  if (keep_maps) {
    maps.ratio = Image(w, h, 1);
    maps.entropy = Image(w, h, 1);
    maps.weight = Image(w, h, 1);
  }
  std::vector<float> entropy_row(w);
  double sum = 0.0;
  ObservabilityMeans sums;
  // Every pixel's weight is needed for the maps and the means.
  const bool every_pixel = keep_maps || means != nullptr;
  for (int y = 0; y < h; ++y) {
    bins.EntropyRow(y, entropy_row.data());
    const size_t row = static_cast<size_t>(y) * w;
    for (int x = 0; x < w; ++x) {
      const size_t i = row + x;
      const float gradient = NormalizeGradient(magnitude.data[i], mean_magnitude);
      const float ratio = StereoRatio(plus.data[i], minus.data[i]);
      if (means != nullptr) sums.raw_gradient += magnitude.data[i];
      magnitude.data[i] = gradient;
      // A zero factor adds exactly 0 (+0.0 leaves the sum's bits as they are):
      // the (costly) weight is not needed then.
      if (!every_pixel && (gradient == 0.0f || ratio == 0.0f)) continue;
      const GateValues gate =
          ObservabilityGates(opacity.data[i], center.data[i], entropy_row[x], gates);
      const float weight = static_cast<float>(gate.Weight());
      sum = AddProduct(sum, static_cast<double>(weight) * gradient, ratio);
      if (means != nullptr) {
        sums.opacity_gate += gate.opacity;
        sums.luminance_gate += gate.luminance;
        sums.entropy_gate += gate.entropy;
        sums.weight += weight;
        sums.gradient += gradient;
        sums.ratio += ratio;
        sums.gradient_ratio += static_cast<double>(gradient) * ratio;
        sums.opacity += opacity.data[i];
        sums.luminance += center.data[i];
        sums.entropy_bits += entropy_row[x];
      }
      if (keep_maps) {
        maps.ratio.data[i] = ratio;
        maps.entropy.data[i] = entropy_row[x];
        maps.weight.data[i] = weight;
      }
    }
  }
  if (keep_maps) maps.gradient = std::move(magnitude);
  const double pixels = static_cast<double>(center.pixels());
  maps.weighted_mean = sum / pixels;
  if (means != nullptr) {
    for (double* value : {&sums.opacity_gate,
                          &sums.luminance_gate,
                          &sums.entropy_gate,
                          &sums.weight,
                          &sums.gradient,
                          &sums.ratio,
                          &sums.gradient_ratio,
                          &sums.raw_gradient,
                          &sums.opacity,
                          &sums.luminance,
                          &sums.entropy_bits}) {
      *value /= pixels;
    }
    sums.weighted = maps.weighted_mean;  // the one sum of w g_hat r
    *means = sums;
  }
  return maps;
}

}  // namespace posecompass
