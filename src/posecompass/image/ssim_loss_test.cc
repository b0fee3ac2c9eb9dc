#include "posecompass/image/ssim_loss.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "posecompass/image/ssim_loss_test_images.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

constexpr double kC1 = 0.01 * 0.01;
constexpr double kC2 = 0.03 * 0.03;

// The 1D window [11] in double: exp(-x^2 / 4.5) for x = -5..5, normalised.
std::array<double, 11> Window1d() {
  std::array<double, 11> w{};
  double sum = 0.0;
  for (int i = 0; i < 11; ++i) {
    w[i] = std::exp(-(i - 5.0) * (i - 5.0) / 4.5);
    sum += w[i];
  }
  for (double& v : w) v /= sum;
  return w;
}

// A double-precision image [H, W, C] that the finite differences perturb.
struct DoubleImage {
  int width = 0;
  int height = 0;
  int channels = 0;
  std::vector<double> data;  // [H, W, C]

  explicit DoubleImage(const Image& image)
      : width(image.width),
        height(image.height),
        channels(image.channels),
        data(image.data.begin(), image.data.end()) {}
  double at(int x, int y, int c) const { return data[(y * width + x) * channels + c]; }
};

// The straightforward definition: at pixel (px, py) of channel c, the 11x11
// window (outer product of Window1d) over the image, zero outside, in double.
double ReferenceMapValue(const DoubleImage& x, const DoubleImage& y, int px, int py, int c) {
  static const std::array<double, 11> w = Window1d();
  double mx = 0, my = 0, mxx = 0, myy = 0, mxy = 0;
  for (int dy = -5; dy <= 5; ++dy) {
    for (int dx = -5; dx <= 5; ++dx) {
      const int u = px + dx;
      const int v = py + dy;
      if (u < 0 || v < 0 || u >= x.width || v >= x.height) continue;
      const double g = w[dy + 5] * w[dx + 5];
      const double a = x.at(u, v, c);
      const double b = y.at(u, v, c);
      mx += g * a;
      my += g * b;
      mxx += g * a * a;
      myy += g * b * b;
      mxy += g * a * b;
    }
  }
  const double sxx = mxx - mx * mx;
  const double syy = myy - my * my;
  const double sxy = mxy - mx * my;
  return ((2 * mx * my + kC1) * (2 * sxy + kC2)) / ((mx * mx + my * my + kC1) * (sxx + syy + kC2));
}

// Sum of the map of channel c over [x0, x1) x [y0, y1), clipped to the image.
double ReferenceMapSum(
    const DoubleImage& x, const DoubleImage& y, int c, int x0, int x1, int y0, int y1) {
  double sum = 0.0;
  for (int py = std::max(0, y0); py < std::min(x.height, y1); ++py) {
    for (int px = std::max(0, x0); px < std::min(x.width, x1); ++px) {
      sum += ReferenceMapValue(x, y, px, py, c);
    }
  }
  return sum;
}

TrainingLoss ReferenceLoss(const DoubleImage& x, const DoubleImage& y, double lambda) {
  const double count = static_cast<double>(x.data.size());
  TrainingLoss result;
  for (size_t i = 0; i < x.data.size(); ++i) result.l1 += std::abs(x.data[i] - y.data[i]);
  for (int c = 0; c < x.channels; ++c)
    result.ssim += ReferenceMapSum(x, y, c, 0, x.width, 0, x.height);
  result.l1 /= count;
  result.ssim /= count;
  result.loss = (1 - lambda) * result.l1 + lambda * (1 - result.ssim);
  return result;
}

// Central finite differences of ReferenceLoss with respect to every value of
// x. Moving one value changes |x - y| there and the map of its channel within
// 5 pixels, so only those terms of the loss are evaluated (the other terms
// cancel exactly in the difference).
std::vector<double> FiniteDifferenceGradient(DoubleImage x, const DoubleImage& y, double lambda) {
  constexpr double kStep = 1e-4;
  const double count = static_cast<double>(x.data.size());
  std::vector<double> gradient(x.data.size());
  for (int py = 0; py < x.height; ++py) {
    for (int px = 0; px < x.width; ++px) {
      for (int c = 0; c < x.channels; ++c) {
        const size_t i = (static_cast<size_t>(py) * x.width + px) * x.channels + c;
        const double original = x.data[i];
        const auto local_loss = [&](double value) {
          x.data[i] = value;
          const double l1 = std::abs(value - y.data[i]);
          const double ssim = ReferenceMapSum(x, y, c, px - 5, px + 6, py - 5, py + 6);
          return ((1 - lambda) * l1 - lambda * ssim) / count;
        };
        const double plus = local_loss(original + kStep);
        const double minus = local_loss(original - kStep);
        x.data[i] = original;
        gradient[i] = (plus - minus) / (2 * kStep);
      }
    }
  }
  return gradient;
}

struct GradientAgreement {
  double within_relative = 0;   // fraction of components with relative error <= 1e-3
  double max_other_abs = 0;     // largest absolute error among the others
  double max_relative = 0;      // largest relative error over all components
  double max_abs_over_max = 0;  // largest absolute error / largest |reference|
};

GradientAgreement Compare(const Image& gradient, const std::vector<double>& reference) {
  GradientAgreement agreement;
  double max_reference = 0;
  for (double v : reference) max_reference = std::max(max_reference, std::abs(v));
  int within = 0;
  for (size_t i = 0; i < reference.size(); ++i) {
    const double error = std::abs(gradient.data[i] - reference[i]);
    const double relative = error / std::abs(reference[i]);
    agreement.max_relative = std::max(agreement.max_relative, relative);
    agreement.max_abs_over_max = std::max(agreement.max_abs_over_max, error / max_reference);
    if (relative <= 1e-3) {
      ++within;
    } else {
      agreement.max_other_abs = std::max(agreement.max_other_abs, error);
    }
  }
  agreement.within_relative = static_cast<double>(within) / reference.size();
  return agreement;
}

void ExpectGradientMatchesFiniteDifferences(const Image& render, const Image& target) {
  Image gradient;
  const TrainingLoss loss = ComputeTrainingLoss(render, target, kGraphdecoLambdaDssim, &gradient);
  const DoubleImage x(render);
  const DoubleImage y(target);
  const TrainingLoss reference = ReferenceLoss(x, y, kGraphdecoLambdaDssim);
  EXPECT_NEAR(loss.loss, reference.loss, 1e-6);
  EXPECT_NEAR(loss.l1, reference.l1, 1e-12);
  EXPECT_NEAR(loss.ssim, reference.ssim, 1e-6);
  ASSERT_EQ(gradient.width, render.width);
  ASSERT_EQ(gradient.height, render.height);
  ASSERT_EQ(gradient.channels, render.channels);
  const GradientAgreement agreement =
      Compare(gradient, FiniteDifferenceGradient(x, y, kGraphdecoLambdaDssim));
  EXPECT_GE(agreement.within_relative, 0.99);
  EXPECT_LE(agreement.max_other_abs, 1e-6);
  std::printf(
      "%dx%dx%d: loss error %.2e, %.2f%% within 1e-3 relative, max relative %.2e, "
      "max abs error / max |gradient| %.2e\n",
      render.width,
      render.height,
      render.channels,
      std::abs(loss.loss - reference.loss),
      100 * agreement.within_relative,
      agreement.max_relative,
      agreement.max_abs_over_max);
}

TEST(TrainingLoss, IdenticalImagesGiveSsimOneAndLossZero) {
  const auto [render, unused] = RandomLossPair(20, 15, 3, 1);
  Image gradient;
  const TrainingLoss loss = ComputeTrainingLoss(render, render, kGraphdecoLambdaDssim, &gradient);
  EXPECT_EQ(loss.l1, 0.0);
  EXPECT_NEAR(loss.ssim, 1.0, 1e-7);
  EXPECT_NEAR(loss.loss, 0.0, 1e-7);
  // SSIM is at its maximum and sign(0) = 0: the gradient vanishes.
  float largest = 0.0f;
  for (float g : gradient.data) largest = std::max(largest, std::abs(g));
  EXPECT_LE(largest, 1e-8f);
}

// One pixel: only the window's centre weight g lies inside the image, so
// mu = g x, E[x^2] = g x^2, sigma_x^2 = g (1 - g) x^2, and so on.
TEST(TrainingLoss, OnePixelByHand) {
  const double w = Window1d()[5];
  const double g = w * w;
  const double x = 0.3;
  const double y = 0.7;
  const double a1 = 2 * g * g * x * y + kC1;
  const double a2 = 2 * g * (1 - g) * x * y + kC2;
  const double b1 = g * g * (x * x + y * y) + kC1;
  const double b2 = g * (1 - g) * (x * x + y * y) + kC2;
  const double ssim = a1 * a2 / (b1 * b2);
  EXPECT_NEAR(w, 0.266012, 1e-6);  // 1 / sum_k exp(-k^2 / 4.5)
  EXPECT_NEAR(ssim, 0.53569, 1e-5);
  const TrainingLoss loss =
      ComputeTrainingLoss(Image(1, 1, 1, 0.3f), Image(1, 1, 1, 0.7f), 0.2, nullptr);
  EXPECT_NEAR(loss.l1, 0.4, 1e-7);
  EXPECT_NEAR(loss.ssim, ssim, 1e-6);
  EXPECT_NEAR(loss.loss, 0.8 * 0.4 + 0.2 * (1 - ssim), 1e-6);
}

TEST(TrainingLoss, GradientMatchesFiniteDifferences) {
  {
    const auto [render, target] = RandomLossPair(13, 9, 3, 7);
    ExpectGradientMatchesFiniteDifferences(render, target);
  }
  {
    const auto [render, target] = RandomLossPair(24, 17, 3, 8);
    ExpectGradientMatchesFiniteDifferences(render, target);
  }
}

// Flat areas, where float's rounding of sigma^2 weighs most.
TEST(TrainingLoss, GradientMatchesFiniteDifferencesOnSmoothImages) {
  const auto [render, target] = SmoothLossPair(30, 22, 3);
  ExpectGradientMatchesFiniteDifferences(render, target);
}

TEST(TrainingLoss, ImagesSmallerThanTheWindow) {
  for (const auto& [w, h] : {std::pair{1, 1}, {2, 3}, {5, 1}, {7, 12}}) {
    const auto [render, target] = RandomLossPair(w, h, 2, 3);
    ExpectGradientMatchesFiniteDifferences(render, target);
  }
}

TEST(TrainingLoss, LambdaWeighsTheTerms) {
  const auto [render, target] = RandomLossPair(16, 12, 3, 4);
  const TrainingLoss l1_only = ComputeTrainingLoss(render, target, 0.0, nullptr);
  const TrainingLoss ssim_only = ComputeTrainingLoss(render, target, 1.0, nullptr);
  EXPECT_DOUBLE_EQ(l1_only.loss, l1_only.l1);
  EXPECT_DOUBLE_EQ(ssim_only.loss, 1.0 - ssim_only.ssim);
  EXPECT_DOUBLE_EQ(GraphdecoSsim(render, target), ssim_only.ssim);
  // The map is symmetric in its two images (up to rounding: the compiler may
  // fuse a multiply and an add on one side of a sum and not the other).
  EXPECT_NEAR(GraphdecoSsim(render, target), GraphdecoSsim(target, render), 1e-7);
}

TEST(TrainingLoss, SameBytesForAnyThreadCountAndWorkspace) {
  const auto [render, target] = RandomLossPair(320, 240, 3, 5);
  const auto [small_render, small_target] = RandomLossPair(13, 9, 3, 6);
  Image parallel;
  const TrainingLoss a = ComputeTrainingLoss(render, target, 0.2, &parallel);
  Image serial;
  TrainingLoss b;
  {
    const tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
    // A workspace used for another size first, and a gradient of another shape.
    TrainingLossWorkspace workspace;
    ComputeTrainingLoss(small_render, small_target, 0.2, &serial, &workspace);
    b = ComputeTrainingLoss(render, target, 0.2, &serial, &workspace);
  }
  EXPECT_EQ(a.loss, b.loss);
  EXPECT_EQ(a.l1, b.l1);
  EXPECT_EQ(a.ssim, b.ssim);
  EXPECT_EQ(parallel.data, serial.data);
  EXPECT_EQ(serial.width, 320);
  EXPECT_EQ(serial.height, 240);
  EXPECT_EQ(serial.channels, 3);
}

TEST(TrainingLoss, BadInputThrows) {
  const Image rgb(4, 3, 3, 0.5f);
  const Image gray(4, 3, 1, 0.5f);
  try {
    ComputeTrainingLoss(rgb, gray, 0.2, nullptr);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("4x3x3"), std::string::npos) << message;
    EXPECT_NE(message.find("4x3x1"), std::string::npos) << message;
  }
  EXPECT_THROW(GraphdecoSsim(rgb, Image(3, 4, 3)), InputError);
  EXPECT_THROW(GraphdecoSsim(Image(), Image()), InputError);
  EXPECT_THROW(ComputeTrainingLoss(rgb, rgb, 1.5, nullptr), InputError);
  EXPECT_THROW(ComputeTrainingLoss(rgb, rgb, -0.1, nullptr), InputError);
  EXPECT_THROW(ComputeTrainingLoss(rgb, rgb, std::nan(""), nullptr), InputError);
  Image same = rgb;
  EXPECT_THROW(ComputeTrainingLoss(same, rgb, 0.2, &same), InputError);
  Image broken = rgb;
  broken.data.pop_back();
  EXPECT_THROW(ComputeTrainingLoss(broken, rgb, 0.2, nullptr), InputError);
}

}  // namespace
}  // namespace posecompass
