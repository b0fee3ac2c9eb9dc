#include "posecompass/image/ssim_loss.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

constexpr int kRadius = 5;
constexpr int kWindow = 2 * kRadius + 1;
constexpr double kSigma = 1.5;
constexpr float kC1 = 0.01f * 0.01f;
constexpr float kC2 = 0.03f * 0.03f;
// Output columns handled at once: the vertical sums of a row segment live in
// small stack arrays, so no pass allocates.
constexpr int kChunk = 256;
constexpr int kRowsPerTask = 8;

using LossWeights = std::array<float, kWindow>;

// graphdeco's gaussian(11, 1.5): exp(-(x - 5)^2 / (2 sigma^2)), normalised.
const LossWeights& LossGaussianWeights() {
  static const LossWeights weights = [] {
    std::array<double, kWindow> w{};
    double sum = 0.0;
    for (int i = 0; i < kWindow; ++i) {
      const double x = i - kRadius;
      w[i] = std::exp(-x * x / (2.0 * kSigma * kSigma));
      sum += w[i];
    }
    LossWeights out{};
    for (int i = 0; i < kWindow; ++i) out[i] = static_cast<float>(w[i] / sum);
    return out;
  }();
  return weights;
}

// out[i] = sum_j w[j] in[i + j] for i in [0, n): `in` starts kRadius columns
// left of the first output column.
void HorizontalSum(const float* __restrict in, int n, float* __restrict out) {
  const LossWeights& w = LossGaussianWeights();
  for (int i = 0; i < n; ++i) {
    float sum = w[0] * in[i];
    for (int j = 1; j < kWindow; ++j) sum += w[j] * in[i + j];
    out[i] = sum;
  }
}

// out[i] = sum_j w[j] rows[j][x0 + i] for i in [0, n). The 11 rows as separate
// pointers keep the sum in a register per column and let the loop vectorise.
void VerticalSum(const float* const* rows, int x0, int n, float* __restrict out) {
  static_assert(kWindow == 11);
  const LossWeights& w = LossGaussianWeights();
  const float* r0 = rows[0] + x0;
  const float* r1 = rows[1] + x0;
  const float* r2 = rows[2] + x0;
  const float* r3 = rows[3] + x0;
  const float* r4 = rows[4] + x0;
  const float* r5 = rows[5] + x0;
  const float* r6 = rows[6] + x0;
  const float* r7 = rows[7] + x0;
  const float* r8 = rows[8] + x0;
  const float* r9 = rows[9] + x0;
  const float* r10 = rows[10] + x0;
  for (int i = 0; i < n; ++i) {
    float sum = w[0] * r0[i];
    sum += w[1] * r1[i];
    sum += w[2] * r2[i];
    sum += w[3] * r3[i];
    sum += w[4] * r4[i];
    sum += w[5] * r5[i];
    sum += w[6] * r6[i];
    sum += w[7] * r7[i];
    sum += w[8] * r8[i];
    sum += w[9] * r9[i];
    sum += w[10] * r10[i];
    out[i] = sum;
  }
}

// Sum of `values` [n] in double, in a fixed order that vectorises.
double LaneSum(const float* __restrict values, int n) {
  constexpr int kLanes = 8;
  std::array<double, kLanes> lanes{};
  int i = 0;
  for (; i + kLanes <= n; i += kLanes) {
    for (int l = 0; l < kLanes; ++l) lanes[l] += values[i + l];
  }
  double sum = 0.0;
  for (double lane : lanes) sum += lane;
  for (; i < n; ++i) sum += values[i];
  return sum;
}

// Sum of |a - b| over [n] in double (each term exact), in the same fixed
// order as LaneSum: a serial double sum would cost an add latency per value.
double AbsDifferenceSum(const float* __restrict a, const float* __restrict b, int n) {
  constexpr int kLanes = 8;
  std::array<double, kLanes> lanes{};
  int i = 0;
  for (; i + kLanes <= n; i += kLanes) {
    for (int l = 0; l < kLanes; ++l) {
      lanes[l] += std::abs(static_cast<double>(a[i + l]) - static_cast<double>(b[i + l]));
    }
  }
  double sum = 0.0;
  for (double lane : lanes) sum += lane;
  for (; i < n; ++i) sum += std::abs(static_cast<double>(a[i]) - static_cast<double>(b[i]));
  return sum;
}

void CheckLossPair(const Image& a, const Image& b) {
  PC_CHECK_INPUT(a.width == b.width && a.height == b.height && a.channels == b.channels,
                 "training loss: the render is {}x{}x{} and the target {}x{}x{} (width x height "
                 "x channels); they must be the same",
                 a.width,
                 a.height,
                 a.channels,
                 b.width,
                 b.height,
                 b.channels);
  PC_CHECK_INPUT(a.width > 0 && a.height > 0 && a.channels > 0,
                 "training loss: the images are {}x{}x{}; they need at least one value",
                 a.width,
                 a.height,
                 a.channels);
  const size_t count = a.pixels() * a.channels;
  PC_CHECK_INPUT(a.data.size() == count && b.data.size() == count,
                 "training loss: {}x{}x{} images need {} values, the render has {} and the "
                 "target {}",
                 a.width,
                 a.height,
                 a.channels,
                 count,
                 a.data.size(),
                 b.data.size());
}

}  // namespace

// Planes of one channel. "Padded" planes are [height, width + 2 kRadius] with
// zeros in the kRadius columns on each side (written once, never touched), so
// that a horizontal window never leaves the row; the others are [height, width].
struct TrainingLossWorkspace::Buffers {
  int width = 0;
  int height = 0;
  int stride = 0;                       // width + 2 kRadius
  std::vector<float> x, y;              // padded: render and target
  std::vector<float> d_mu, d_xx, d_xy;  // padded: -lambda/N dS/dmu_x, dS/dE[x^2], dS/dE[xy]
  // Horizontally filtered x, y, x^2, y^2, xy [height, width]; the backward
  // pass reuses the first, third and fifth for d_mu, d_xx and d_xy.
  std::array<std::vector<float>, 5> h;
  std::vector<float> zero_row;             // [width]: the rows above and below the image
  std::vector<double> l1_rows, ssim_rows;  // [height]: per-row sums of one channel

  void Resize(int w, int hgt) {
    if (w == width && hgt == height) return;
    width = w;
    height = hgt;
    stride = w + 2 * kRadius;
    const size_t padded = static_cast<size_t>(hgt) * stride;
    const size_t plain = static_cast<size_t>(hgt) * w;
    for (std::vector<float>* plane : {&x, &y, &d_mu, &d_xx, &d_xy}) plane->assign(padded, 0.0f);
    for (std::vector<float>& plane : h) plane.assign(plain, 0.0f);
    zero_row.assign(w, 0.0f);
    l1_rows.assign(hgt, 0.0);
    ssim_rows.assign(hgt, 0.0);
  }

  float* PaddedRow(std::vector<float>& plane, int row) {
    return plane.data() + static_cast<size_t>(row) * stride;
  }
  // The 11 rows of `plane` [height, width] around `row`, zero rows outside.
  void WindowRows(const std::vector<float>& plane, int row, const float** rows) const {
    for (int j = 0; j < kWindow; ++j) {
      const int r = row + j - kRadius;
      rows[j] =
          r >= 0 && r < height ? plane.data() + static_cast<size_t>(r) * width : zero_row.data();
    }
  }
};

TrainingLossWorkspace::TrainingLossWorkspace() : buffers_(std::make_unique<Buffers>()) {}
TrainingLossWorkspace::~TrainingLossWorkspace() = default;
TrainingLossWorkspace::TrainingLossWorkspace(TrainingLossWorkspace&&) noexcept = default;
TrainingLossWorkspace& TrainingLossWorkspace::operator=(TrainingLossWorkspace&&) noexcept = default;

TrainingLossWorkspace::Buffers& WorkspaceBuffers(TrainingLossWorkspace* workspace) {
  PC_ASSERT(workspace->buffers_ != nullptr, "a moved-from TrainingLossWorkspace was used");
  return *workspace->buffers_;
}

namespace {

using Buffers = TrainingLossWorkspace::Buffers;

template <typename RowFunction>
void ForEachRow(int height, const RowFunction& function) {
  tbb::parallel_for(tbb::blocked_range<int>(0, height, kRowsPerTask),
                    [&](const tbb::blocked_range<int>& rows) {
                      for (int row = rows.begin(); row != rows.end(); ++row) function(row);
                    });
}

// Copies row `row` of channel `c` into the padded planes, sums |x - y| into
// l1_rows and filters x, y, x^2, y^2, xy horizontally.
void LoadAndFilterRow(const Image& render, const Image& target, int c, int row, Buffers& b) {
  const int w = b.width;
  const int channels = render.channels;
  const size_t first = static_cast<size_t>(row) * w * channels + c;
  const float* __restrict render_row = render.data.data() + first;
  const float* __restrict target_row = target.data.data() + first;
  float* __restrict xp = b.PaddedRow(b.x, row) + kRadius;
  float* __restrict yp = b.PaddedRow(b.y, row) + kRadius;
  for (int i = 0; i < w; ++i) {
    xp[i] = render_row[static_cast<size_t>(i) * channels];
    yp[i] = target_row[static_cast<size_t>(i) * channels];
  }
  b.l1_rows[row] = AbsDifferenceSum(xp, yp, w);

  const float* x_in = b.PaddedRow(b.x, row);
  const float* y_in = b.PaddedRow(b.y, row);
  const size_t out = static_cast<size_t>(row) * w;
  std::array<float, kChunk + 2 * kRadius> xx, yy, xy;  // products over one chunk's window span
  for (int x0 = 0; x0 < w; x0 += kChunk) {
    const int n = std::min(kChunk, w - x0);
    for (int i = 0; i < n + 2 * kRadius; ++i) {
      const float a = x_in[x0 + i];
      const float d = y_in[x0 + i];
      xx[i] = a * a;
      yy[i] = d * d;
      xy[i] = a * d;
    }
    HorizontalSum(x_in + x0, n, b.h[0].data() + out + x0);
    HorizontalSum(y_in + x0, n, b.h[1].data() + out + x0);
    HorizontalSum(xx.data(), n, b.h[2].data() + out + x0);
    HorizontalSum(yy.data(), n, b.h[3].data() + out + x0);
    HorizontalSum(xy.data(), n, b.h[4].data() + out + x0);
  }
}

// Filters row `row` vertically and sums the SSIM map over it into ssim_rows.
// With kGradient, also stores `scale` (-lambda / N) times the map's partial
// derivatives with respect to mu_x, E[x^2] and E[xy] in d_mu, d_xx, d_xy.
template <bool kGradient>
void SsimRow(int row, float scale, Buffers& b) {
  const float* rows[5][kWindow];
  for (int k = 0; k < 5; ++k) b.WindowRows(b.h[k], row, rows[k]);
  float* d_mu = b.PaddedRow(b.d_mu, row) + kRadius;
  float* d_xx = b.PaddedRow(b.d_xx, row) + kRadius;
  float* d_xy = b.PaddedRow(b.d_xy, row) + kRadius;
  double sum = 0.0;
  for (int x0 = 0; x0 < b.width; x0 += kChunk) {
    const int n = std::min(kChunk, b.width - x0);
    std::array<std::array<float, kChunk>, 5> m;  // mu_x, mu_y, E[x^2], E[y^2], E[xy]
    for (int k = 0; k < 5; ++k) VerticalSum(rows[k], x0, n, m[k].data());
    std::array<float, kChunk> map;
    for (int i = 0; i < n; ++i) {
      const float mx = m[0][i];
      const float my = m[1][i];
      const float mx2 = mx * mx;
      const float my2 = my * my;
      const float mxmy = mx * my;
      const float a1 = 2.0f * mxmy + kC1;
      const float a2 = 2.0f * (m[4][i] - mxmy) + kC2;
      const float b1 = mx2 + my2 + kC1;
      const float b2 = (m[2][i] - mx2) + (m[3][i] - my2) + kC2;
      const float denominator = b1 * b2;
      const float s = (a1 * a2) / denominator;
      map[i] = s;
      if constexpr (kGradient) {
        const float inv = scale / denominator;
        d_mu[x0 + i] = 2.0f * inv * (my * (a2 - a1) + mx * s * (b1 - b2));
        d_xx[x0 + i] = -scale * s / b2;
        d_xy[x0 + i] = 2.0f * inv * a1;
      }
    }
    sum += LaneSum(map.data(), n);
  }
  b.ssim_rows[row] = sum;
}

// Filters the three derivative planes horizontally (into h[0], h[2], h[4]).
void FilterDerivativesRow(int row, Buffers& b) {
  const size_t out = static_cast<size_t>(row) * b.width;
  HorizontalSum(b.PaddedRow(b.d_mu, row), b.width, b.h[0].data() + out);
  HorizontalSum(b.PaddedRow(b.d_xx, row), b.width, b.h[2].data() + out);
  HorizontalSum(b.PaddedRow(b.d_xy, row), b.width, b.h[4].data() + out);
}

// Filters the derivatives vertically and writes channel `c` of the gradient's
// row: l1_scale sign(x - y) + G*d_mu + 2 x G*d_xx + y G*d_xy.
void GradientRow(int row, int c, float l1_scale, Buffers& b, Image& gradient) {
  const float* rows[3][kWindow];
  b.WindowRows(b.h[0], row, rows[0]);
  b.WindowRows(b.h[2], row, rows[1]);
  b.WindowRows(b.h[4], row, rows[2]);
  const float* xp = b.PaddedRow(b.x, row) + kRadius;
  const float* yp = b.PaddedRow(b.y, row) + kRadius;
  const int channels = gradient.channels;
  float* out = gradient.data.data() + static_cast<size_t>(row) * b.width * channels + c;
  for (int x0 = 0; x0 < b.width; x0 += kChunk) {
    const int n = std::min(kChunk, b.width - x0);
    std::array<std::array<float, kChunk>, 3> g;
    for (int k = 0; k < 3; ++k) VerticalSum(rows[k], x0, n, g[k].data());
    for (int i = 0; i < n; ++i) {
      const float xv = xp[x0 + i];
      const float yv = yp[x0 + i];
      const float sign = static_cast<float>((xv > yv) - (xv < yv));
      out[static_cast<size_t>(x0 + i) * channels] =
          l1_scale * sign + g[0][i] + 2.0f * xv * g[1][i] + yv * g[2][i];
    }
  }
}

double SumRows(const std::vector<double>& rows) {
  double sum = 0.0;
  for (double v : rows) sum += v;
  return sum;
}

TrainingLoss Compute(
    const Image& render, const Image& target, double lambda_dssim, Image* gradient, Buffers& b) {
  const int w = render.width;
  const int h = render.height;
  b.Resize(w, h);
  const double count = static_cast<double>(render.pixels()) * render.channels;
  const float ssim_scale = static_cast<float>(-lambda_dssim / count);
  const float l1_scale = static_cast<float>((1.0 - lambda_dssim) / count);
  if (gradient != nullptr) {
    gradient->width = w;
    gradient->height = h;
    gradient->channels = render.channels;
    gradient->data.resize(render.data.size());
  }
  double l1 = 0.0;
  double ssim = 0.0;
  for (int c = 0; c < render.channels; ++c) {
    ForEachRow(h, [&](int row) { LoadAndFilterRow(render, target, c, row, b); });
    if (gradient == nullptr) {
      ForEachRow(h, [&](int row) { SsimRow<false>(row, 0.0f, b); });
    } else {
      ForEachRow(h, [&](int row) { SsimRow<true>(row, ssim_scale, b); });
      ForEachRow(h, [&](int row) { FilterDerivativesRow(row, b); });
      ForEachRow(h, [&](int row) { GradientRow(row, c, l1_scale, b, *gradient); });
    }
    l1 += SumRows(b.l1_rows);
    ssim += SumRows(b.ssim_rows);
  }
  TrainingLoss result;
  result.l1 = l1 / count;
  result.ssim = ssim / count;
  result.loss = (1.0 - lambda_dssim) * result.l1 + lambda_dssim * (1.0 - result.ssim);
  return result;
}

}  // namespace

TrainingLoss ComputeTrainingLoss(const Image& render,
                                 const Image& target,
                                 double lambda_dssim,
                                 Image* gradient,
                                 TrainingLossWorkspace* workspace) {
  CheckLossPair(render, target);
  PC_CHECK_INPUT(lambda_dssim >= 0.0 && lambda_dssim <= 1.0,
                 "training loss: lambda_dssim is {}, expected a value in [0, 1]",
                 lambda_dssim);
  PC_CHECK_INPUT(gradient != &render && gradient != &target,
                 "training loss: the gradient cannot be written over the render or the target");
  PC_ASSERT(workspace != nullptr, "ComputeTrainingLoss needs a workspace");
  // Isolation keeps this thread from picking up, while it waits for its rows,
  // an outer task that would call here again with the same workspace (the
  // thread's own one below, or a caller's per-thread one).
  return tbb::this_task_arena::isolate(
      [&] { return Compute(render, target, lambda_dssim, gradient, WorkspaceBuffers(workspace)); });
}

TrainingLoss ComputeTrainingLoss(const Image& render,
                                 const Image& target,
                                 double lambda_dssim,
                                 Image* gradient) {
  static thread_local TrainingLossWorkspace workspace;
  return ComputeTrainingLoss(render, target, lambda_dssim, gradient, &workspace);
}

double GraphdecoSsim(const Image& a, const Image& b) {
  return ComputeTrainingLoss(a, b, 1.0, nullptr).ssim;
}

}  // namespace posecompass
