#include "posecompass/image/ssim.h"

#include <array>
#include <cmath>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

using K = SsimConstants;

// The five filtered quantities of SSIM: E[a], E[b], E[a^2], E[b^2], E[ab].
enum Plane { kA = 0, kB, kAA, kBB, kAB, kPlaneCount };
using PlaneMask = std::array<bool, kPlaneCount>;

constexpr PlaneMask kAllPlanes = {true, true, true, true, true};
constexpr PlaneMask kOtherPlanes = {false, true, false, true, true};
constexpr PlaneMask kReferencePlanes = {true, false, true, false, false};

// scipy.ndimage 'reflect': d c b a | a b c d | d c b a. One reflection is
// enough because images are at least kWindow pixels wide and high.
int Reflect(int i, int n) {
  if (i < 0) return -i - 1;
  if (i >= n) return 2 * n - i - 1;
  return i;
}

const std::array<double, K::kWindow>& Weights() {
  static const std::array<double, K::kWindow> weights = [] {
    std::array<double, K::kWindow> w{};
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

// Output rectangle [x0, x1) x [y0, y1) of the filtered planes.
struct Region {
  int x0, x1, y0, y1;
  int cols() const { return x1 - x0; }
  int rows() const { return y1 - y0; }
};

Region Interior(const Image& image) {
  return {K::kRadius, image.width - K::kRadius, K::kRadius, image.height - K::kRadius};
}

// Separable Gaussian filtering of the selected planes over a region: the
// horizontal pass runs once for every input row the region needs; the vertical
// pass is done one output row at a time so callers can combine the planes of a
// row while it is in cache.
class MomentFilter {
 public:
  MomentFilter(const Image& a, const Image& b, const Region& region, const PlaneMask& mask)
      : a_(a), b_(b), region_(region), mask_(mask) {
    row_lo_ = std::max(0, region.y0 - K::kRadius);
    row_hi_ = std::min(a.height, region.y1 + K::kRadius);
    const size_t cols = region.cols();
    const size_t rows = row_hi_ - row_lo_;
    for (int k = 0; k < kPlaneCount; ++k) {
      if (mask_[k]) horizontal_[k].assign(rows * cols, 0.0);
    }
    HorizontalPass();
  }

  // Writes plane `k` of output row `y` (image coordinates) to `out` [cols].
  void VerticalRow(int k, int y, double* out) const {
    const std::array<double, K::kWindow>& w = Weights();
    const int cols = region_.cols();
    const double* plane = horizontal_[k].data();
    for (int x = 0; x < cols; ++x) out[x] = 0.0;
    for (int j = 0; j < K::kWindow; ++j) {
      const int source = Reflect(y - K::kRadius + j, a_.height) - row_lo_;
      const double* row = plane + static_cast<size_t>(source) * cols;
      const double wj = w[j];
      for (int x = 0; x < cols; ++x) out[x] += wj * row[x];
    }
  }

 private:
  void HorizontalPass() {
    const std::array<double, K::kWindow>& w = Weights();
    const int cols = region_.cols();
    const int padded = cols + 2 * K::kRadius;
    std::array<std::vector<double>, kPlaneCount> source;
    for (int k = 0; k < kPlaneCount; ++k) {
      if (mask_[k]) source[k].resize(padded);
    }
    for (int y = row_lo_; y < row_hi_; ++y) {
      const float* row_a = a_.data.data() + static_cast<size_t>(y) * a_.width;
      const float* row_b = b_.data.data() + static_cast<size_t>(y) * b_.width;
      for (int i = 0; i < padded; ++i) {
        const int x = Reflect(region_.x0 - K::kRadius + i, a_.width);
        const double va = row_a[x];
        const double vb = row_b[x];
        if (mask_[kA]) source[kA][i] = va;
        if (mask_[kB]) source[kB][i] = vb;
        if (mask_[kAA]) source[kAA][i] = va * va;
        if (mask_[kBB]) source[kBB][i] = vb * vb;
        if (mask_[kAB]) source[kAB][i] = va * vb;
      }
      for (int k = 0; k < kPlaneCount; ++k) {
        if (!mask_[k]) continue;
        double* out = horizontal_[k].data() + static_cast<size_t>(y - row_lo_) * cols;
        const double* in = source[k].data();
        for (int j = 0; j < K::kWindow; ++j) {
          const double wj = w[j];
          for (int x = 0; x < cols; ++x) out[x] += wj * in[x + j];
        }
      }
    }
  }

  const Image& a_;
  const Image& b_;
  Region region_;
  PlaneMask mask_;
  int row_lo_ = 0;
  int row_hi_ = 0;
  std::array<std::vector<double>, kPlaneCount> horizontal_;  // [rows, cols] each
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

// Sum of the SSIM map over the interior, given the reference planes for every
// interior row (`mean`, `square`: [rows, cols]) and a filter of the others.
double InteriorSum(const MomentFilter& filter,
                   const Region& region,
                   const double* mean,
                   const double* square) {
  const int cols = region.cols();
  std::vector<double> ub(cols), ubb(cols), uab(cols);
  double sum = 0.0;
  for (int y = region.y0; y < region.y1; ++y) {
    filter.VerticalRow(kB, y, ub.data());
    filter.VerticalRow(kBB, y, ubb.data());
    filter.VerticalRow(kAB, y, uab.data());
    const size_t offset = static_cast<size_t>(y - region.y0) * cols;
    const double* ua = mean + offset;
    const double* uaa = square + offset;
    double row_sum = 0.0;
    for (int x = 0; x < cols; ++x) row_sum += SsimValue(ua[x], ub[x], uaa[x], ubb[x], uab[x]);
    sum += row_sum;
  }
  return sum;
}

// Filtered mean and second moment of `image` over `region`, [rows, cols] each.
void ReferenceMoments(const Image& image,
                      const Region& region,
                      std::vector<double>* mean,
                      std::vector<double>* square) {
  const MomentFilter filter(image, image, region, kReferencePlanes);
  const size_t cols = region.cols();
  mean->resize(cols * region.rows());
  square->resize(cols * region.rows());
  for (int y = region.y0; y < region.y1; ++y) {
    const size_t offset = (y - region.y0) * cols;
    filter.VerticalRow(kA, y, mean->data() + offset);
    filter.VerticalRow(kAA, y, square->data() + offset);
  }
}

}  // namespace

std::vector<double> SsimGaussianWeights() {
  const std::array<double, K::kWindow>& w = Weights();
  return {w.begin(), w.end()};
}

double Ssim(const Image& a, const Image& b) {
  CheckPair(a, b);
  const Region region = Interior(a);
  const MomentFilter filter(a, b, region, kAllPlanes);
  const int cols = region.cols();
  std::vector<double> ua(cols), ub(cols), uaa(cols), ubb(cols), uab(cols);
  double sum = 0.0;
  for (int y = region.y0; y < region.y1; ++y) {
    filter.VerticalRow(kA, y, ua.data());
    filter.VerticalRow(kB, y, ub.data());
    filter.VerticalRow(kAA, y, uaa.data());
    filter.VerticalRow(kBB, y, ubb.data());
    filter.VerticalRow(kAB, y, uab.data());
    double row_sum = 0.0;
    for (int x = 0; x < cols; ++x) row_sum += SsimValue(ua[x], ub[x], uaa[x], ubb[x], uab[x]);
    sum += row_sum;
  }
  return sum / (static_cast<double>(cols) * region.rows());
}

Image SsimMap(const Image& a, const Image& b) {
  CheckPair(a, b);
  const Region region{0, a.width, 0, a.height};
  const MomentFilter filter(a, b, region, kAllPlanes);
  const int cols = region.cols();
  std::vector<double> ua(cols), ub(cols), uaa(cols), ubb(cols), uab(cols);
  Image map(a.width, a.height, 1);
  for (int y = 0; y < a.height; ++y) {
    filter.VerticalRow(kA, y, ua.data());
    filter.VerticalRow(kB, y, ub.data());
    filter.VerticalRow(kAA, y, uaa.data());
    filter.VerticalRow(kBB, y, ubb.data());
    filter.VerticalRow(kAB, y, uab.data());
    for (int x = 0; x < cols; ++x) {
      map.at(x, y) = static_cast<float>(SsimValue(ua[x], ub[x], uaa[x], ubb[x], uab[x]));
    }
  }
  return map;
}

SsimReference::SsimReference(const Image& reference) : reference_(reference) {
  CheckPair(reference_, reference_);
  ReferenceMoments(reference_, Interior(reference_), &mean_, &square_);
}

double SsimReference::Compare(const Image& other) const {
  CheckPair(reference_, other);
  const Region region = Interior(reference_);
  const MomentFilter filter(reference_, other, region, kOtherPlanes);
  const double sum = InteriorSum(filter, region, mean_.data(), square_.data());
  return sum / (static_cast<double>(region.cols()) * region.rows());
}

}  // namespace posecompass
