#include "posecompass/image/ssim.h"

#include <array>
#include <cmath>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

using K = SsimConstants;
using Weights = std::array<double, K::kWindow>;

const Weights& GaussianWeights() {
  static const Weights weights = [] {
    Weights w{};
    double sum = 0.0;
    for (int i = 0; i < K::kWindow; ++i) {
      const double x = i - K::kRadius;
      w[i] = std::exp(-0.5 / (K::kSigma * K::kSigma) * x * x);
      sum += w[i];
    }
    for (double& v : w) v /= sum;
    return w;
  }();
  return weights;
}

// scipy.ndimage 'reflect': d c b a | a b c d | d c b a. One reflection is
// enough because images are at least kWindow pixels wide and high.
int Reflect(int i, int n) {
  if (i < 0) return -i - 1;
  if (i >= n) return 2 * n - i - 1;
  return i;
}

void CheckPair(const Image& a, const Image& b) {
  PC_CHECK_INPUT(a.channels == 1 && b.channels == 1,
                 "SSIM needs 1-channel images, got {} and {} channels",
                 a.channels,
                 b.channels);
  PC_CHECK_INPUT(a.width == b.width && a.height == b.height,
                 "SSIM needs images of the same size, got {}x{} and {}x{}",
                 a.width,
                 a.height,
                 b.width,
                 b.height);
  PC_CHECK_INPUT(a.width >= K::kWindow && a.height >= K::kWindow,
                 "SSIM needs images of at least {}x{} pixels, got {}x{}",
                 K::kWindow,
                 K::kWindow,
                 a.width,
                 a.height);
}

// Output rectangle [x0, x1) x [y0, y1).
struct Region {
  int x0, x1, y0, y1;
  int cols() const { return x1 - x0; }
};

// A filtered quantity: the product of two input images, or one image alone
// (second < 0).
struct PlaneSpec {
  int first;
  int second;
};

// Buffers reused across calls on one thread.
struct Scratch {
  std::vector<double> padded;   // [images, cols + 2R]: input rows as double
  std::vector<double> product;  // [cols + 2R]
  std::vector<double> ring;     // [planes, kWindow, cols]: horizontally filtered rows
  std::vector<double> rows;     // [planes, cols]: fully filtered output row
};

Scratch& ThreadScratch() {
  static thread_local Scratch scratch;
  return scratch;
}

// Separable Gaussian filtering of several planes, streamed over the output
// rows in increasing order: each input row is filtered horizontally once into
// a ring of kWindow rows (input row r in slot r % kWindow; the rows an output
// row needs always span at most kWindow consecutive rows, reflection
// included), then each output row is filtered vertically from the ring.
class StreamingFilter {
 public:
  StreamingFilter(const std::vector<const Image*>& images,
                  const std::vector<PlaneSpec>& planes,
                  const Region& region)
      : images_(images),
        planes_(planes),
        region_(region),
        width_(images[0]->width),
        height_(images[0]->height),
        cols_(region.cols()),
        padded_cols_(region.cols() + 2 * K::kRadius),
        scratch_(ThreadScratch()) {
    scratch_.padded.resize(images.size() * padded_cols_);
    scratch_.product.resize(padded_cols_);
    scratch_.ring.resize(planes.size() * K::kWindow * cols_);
    scratch_.rows.resize(planes.size() * cols_);
    next_input_row_ = std::max(0, region.y0 - K::kRadius);
  }

  // Filters output row `y`; then Row(k) holds plane k of it [cols].
  void FilterRow(int y) {
    const int last_needed = std::min(height_ - 1, y + K::kRadius);
    while (next_input_row_ <= last_needed) HorizontalRow(next_input_row_++);
    const Weights& w = GaussianWeights();
    for (size_t k = 0; k < planes_.size(); ++k) {
      // The 11 source rows as separate pointers, so the taps are unrolled
      // with the sum in a register per x and the loop over x vectorises.
      static_assert(K::kWindow == 11);
      const double* r0 = RingRow(k, Reflect(y - 5, height_));
      const double* r1 = RingRow(k, Reflect(y - 4, height_));
      const double* r2 = RingRow(k, Reflect(y - 3, height_));
      const double* r3 = RingRow(k, Reflect(y - 2, height_));
      const double* r4 = RingRow(k, Reflect(y - 1, height_));
      const double* r5 = RingRow(k, y);
      const double* r6 = RingRow(k, Reflect(y + 1, height_));
      const double* r7 = RingRow(k, Reflect(y + 2, height_));
      const double* r8 = RingRow(k, Reflect(y + 3, height_));
      const double* r9 = RingRow(k, Reflect(y + 4, height_));
      const double* r10 = RingRow(k, Reflect(y + 5, height_));
      double* __restrict out = scratch_.rows.data() + k * cols_;  // never overlaps the ring
      for (int x = 0; x < cols_; ++x) {
        double sum = w[0] * r0[x];
        sum += w[1] * r1[x];
        sum += w[2] * r2[x];
        sum += w[3] * r3[x];
        sum += w[4] * r4[x];
        sum += w[5] * r5[x];
        sum += w[6] * r6[x];
        sum += w[7] * r7[x];
        sum += w[8] * r8[x];
        sum += w[9] * r9[x];
        sum += w[10] * r10[x];
        out[x] = sum;
      }
    }
  }

  const double* Row(size_t k) const { return scratch_.rows.data() + k * cols_; }

 private:
  double* RingRow(size_t k, int input_row) {
    return scratch_.ring.data() + (k * K::kWindow + input_row % K::kWindow) * cols_;
  }

  void HorizontalRow(int y) {
    for (size_t i = 0; i < images_.size(); ++i) {
      const float* row = images_[i]->data.data() + static_cast<size_t>(y) * width_;
      double* padded = scratch_.padded.data() + i * padded_cols_;
      for (int p = 0; p < padded_cols_; ++p) {
        padded[p] = row[Reflect(region_.x0 - K::kRadius + p, width_)];
      }
    }
    const Weights& w = GaussianWeights();
    for (size_t k = 0; k < planes_.size(); ++k) {
      const double* first =
          scratch_.padded.data() + static_cast<size_t>(planes_[k].first) * padded_cols_;
      const double* in = first;
      if (planes_[k].second >= 0) {
        const double* second =
            scratch_.padded.data() + static_cast<size_t>(planes_[k].second) * padded_cols_;
        double* product = scratch_.product.data();
        for (int p = 0; p < padded_cols_; ++p) product[p] = first[p] * second[p];
        in = product;
      }
      double* out = RingRow(k, y);
      for (int x = 0; x < cols_; ++x) {
        double sum = w[0] * in[x];
        for (int j = 1; j < K::kWindow; ++j) sum += w[j] * in[x + j];
        out[x] = sum;
      }
    }
  }

  const std::vector<const Image*>& images_;
  const std::vector<PlaneSpec>& planes_;
  Region region_;
  int width_;
  int height_;
  int cols_;
  int padded_cols_;
  Scratch& scratch_;
  int next_input_row_ = 0;
};

// SSIM of one pixel from its filtered moments, in scikit-image's order of operations.
inline double SsimValue(double ux, double uy, double uxx, double uyy, double uxy) {
  const double vx = uxx - ux * ux;
  const double vy = uyy - uy * uy;
  const double vxy = uxy - ux * uy;
  const double a1 = 2.0 * ux * uy + K::kC1;
  const double a2 = 2.0 * vxy + K::kC2;
  const double b1 = ux * ux + uy * uy + K::kC1;
  const double b2 = vx + vy + K::kC2;
  return (a1 * a2) / (b1 * b2);
}

// Sum of `values` [n] in a fixed order that vectorises: kLanes interleaved
// partial sums, then the lanes in order and the tail.
double LaneSum(const double* __restrict values, int n) {
  constexpr int kLanes = 8;
  std::array<double, kLanes> lanes{};
  int x = 0;
  for (; x + kLanes <= n; x += kLanes) {
    for (int l = 0; l < kLanes; ++l) lanes[l] += values[x + l];
  }
  double sum = 0.0;
  for (double lane : lanes) sum += lane;
  for (; x < n; ++x) sum += values[x];
  return sum;
}

// Planes for image 0 (the reference) against images 1..count: [a, a^2] and
// then [b, b^2, ab] for each other image b.
std::vector<PlaneSpec> ReferencePlanes(int count) {
  std::vector<PlaneSpec> planes = {{0, -1}, {0, 0}};
  for (int i = 1; i <= count; ++i) {
    planes.push_back({i, -1});
    planes.push_back({i, i});
    planes.push_back({0, i});
  }
  return planes;
}

}  // namespace

std::vector<double> SsimGaussianWeights() {
  const Weights& w = GaussianWeights();
  return {w.begin(), w.end()};
}

std::vector<double> SsimAgainst(const Image& reference, const std::vector<const Image*>& others) {
  std::vector<const Image*> images = {&reference};
  for (const Image* other : others) {
    CheckPair(reference, *other);
    images.push_back(other);
  }
  CheckPair(reference, reference);
  const int count = static_cast<int>(others.size());
  const std::vector<PlaneSpec> planes = ReferencePlanes(count);
  // Only pixels whose window lies inside the image enter the mean.
  const Region region{
      K::kRadius, reference.width - K::kRadius, K::kRadius, reference.height - K::kRadius};
  StreamingFilter filter(images, planes, region);
  std::vector<double> sums(count, 0.0);
  const int cols = region.cols();
  std::vector<double> values(cols);
  for (int y = region.y0; y < region.y1; ++y) {
    filter.FilterRow(y);
    const double* ua = filter.Row(0);
    const double* uaa = filter.Row(1);
    for (int i = 0; i < count; ++i) {
      const double* ub = filter.Row(2 + 3 * i);
      const double* ubb = filter.Row(3 + 3 * i);
      const double* uab = filter.Row(4 + 3 * i);
      for (int x = 0; x < cols; ++x) values[x] = SsimValue(ua[x], ub[x], uaa[x], ubb[x], uab[x]);
      sums[i] += LaneSum(values.data(), cols);
    }
  }
  const double pixels = static_cast<double>(cols) * (region.y1 - region.y0);
  for (double& sum : sums) sum /= pixels;
  return sums;
}

double Ssim(const Image& a, const Image& b) { return SsimAgainst(a, {&b})[0]; }

Image SsimMap(const Image& a, const Image& b) {
  CheckPair(a, b);
  const std::vector<const Image*> images = {&a, &b};
  const std::vector<PlaneSpec> planes = ReferencePlanes(1);
  StreamingFilter filter(images, planes, Region{0, a.width, 0, a.height});
  Image map(a.width, a.height, 1);
  for (int y = 0; y < a.height; ++y) {
    filter.FilterRow(y);
    const double* ua = filter.Row(0);
    const double* uaa = filter.Row(1);
    const double* ub = filter.Row(2);
    const double* ubb = filter.Row(3);
    const double* uab = filter.Row(4);
    float* __restrict out = map.data.data() + static_cast<size_t>(y) * a.width;
    for (int x = 0; x < a.width; ++x) {
      out[x] = static_cast<float>(SsimValue(ua[x], ub[x], uaa[x], ubb[x], uab[x]));
    }
  }
  return map;
}

}  // namespace posecompass
