// ComputeTrainingLoss against graphdeco's loss written in libtorch, as
// utils/loss_utils.py has it: l1_loss = |x - y|.mean() and ssim() with
// F.conv2d(img, window [C, 1, 11, 11], padding=5, groups=C), differentiated by
// autograd. In a target of its own so that image_test does not link libtorch.
#include <gtest/gtest.h>
#include <torch/nn/functional/conv.h>
#include <torch/types.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "posecompass/image/ssim_loss.h"
#include "posecompass/image/ssim_loss_test_images.h"

namespace posecompass {
namespace {

namespace F = torch::nn::functional;

// graphdeco's create_window(11, C): gaussian(11, 1.5) built from Python floats,
// then held in `dtype`, normalised, and its outer product expanded to [C, 1, 11, 11].
torch::Tensor Window(int channels, torch::Dtype dtype) {
  std::vector<double> values;
  for (int x = 0; x < 11; ++x) values.push_back(std::exp(-(x - 5.0) * (x - 5.0) / (2 * 1.5 * 1.5)));
  torch::Tensor gauss = torch::tensor(values, torch::dtype(torch::kFloat64)).to(dtype);
  gauss = (gauss / gauss.sum()).unsqueeze(1);                                     // [11, 1]
  const torch::Tensor window_2d = gauss.mm(gauss.t()).unsqueeze(0).unsqueeze(0);  // [1, 1, 11, 11]
  return window_2d.expand({channels, 1, 11, 11}).contiguous();
}

// loss_utils._ssim(img1, img2, window, 11, C, size_average=True).
torch::Tensor GraphdecoSsimTorch(const torch::Tensor& img1, const torch::Tensor& img2) {
  const int64_t channels = img1.size(-3);
  const torch::Tensor window = Window(static_cast<int>(channels), img1.scalar_type());
  const auto conv = [&](const torch::Tensor& img) {
    return F::conv2d(img, window, F::Conv2dFuncOptions().padding(5).groups(channels));
  };
  const torch::Tensor mu1 = conv(img1);
  const torch::Tensor mu2 = conv(img2);
  const torch::Tensor mu1_sq = mu1.pow(2);
  const torch::Tensor mu2_sq = mu2.pow(2);
  const torch::Tensor mu1_mu2 = mu1 * mu2;
  const torch::Tensor sigma1_sq = conv(img1 * img1) - mu1_sq;
  const torch::Tensor sigma2_sq = conv(img2 * img2) - mu2_sq;
  const torch::Tensor sigma12 = conv(img1 * img2) - mu1_mu2;
  const double c1 = 0.01 * 0.01;
  const double c2 = 0.03 * 0.03;
  const torch::Tensor ssim_map = ((2 * mu1_mu2 + c1) * (2 * sigma12 + c2)) /
                                 ((mu1_sq + mu2_sq + c1) * (sigma1_sq + sigma2_sq + c2));
  return ssim_map.mean();
}

// Image [H, W, C] as a tensor [1, C, H, W] of `dtype`.
torch::Tensor ToTensor(const Image& image, torch::Dtype dtype) {
  torch::Tensor hwc = torch::from_blob(const_cast<float*>(image.data.data()),
                                       {image.height, image.width, image.channels},
                                       torch::kFloat32);
  return hwc.permute({2, 0, 1}).unsqueeze(0).to(dtype).contiguous();
}

struct TorchLoss {
  double loss = 0;
  double ssim = 0;
  std::vector<double> gradient;  // [H, W, C]: dloss/drender
};

TorchLoss GraphdecoLossTorch(const Image& render, const Image& target, torch::Dtype dtype) {
  torch::Tensor x = ToTensor(render, dtype).requires_grad_(true);
  const torch::Tensor y = ToTensor(target, dtype);
  const double lambda = kGraphdecoLambdaDssim;
  const torch::Tensor ssim = GraphdecoSsimTorch(x, y);
  const torch::Tensor loss = (1.0 - lambda) * (x - y).abs().mean() + lambda * (1.0 - ssim);
  loss.backward();
  const torch::Tensor gradient =
      x.grad().squeeze(0).permute({1, 2, 0}).contiguous().to(torch::kFloat64);
  TorchLoss result;
  result.loss = loss.item<double>();
  result.ssim = ssim.item<double>();
  result.gradient.assign(gradient.data_ptr<double>(),
                         gradient.data_ptr<double>() + gradient.numel());
  return result;
}

double MaxError(const std::vector<double>& a, const std::vector<double>& b) {
  double error = 0;
  for (size_t i = 0; i < a.size(); ++i) error = std::max(error, std::abs(a[i] - b[i]));
  return error;
}

// Ours (float) against torch in float32 (what graphdeco trains with) and in
// float64 (the exact value, to within 1e-12); the float32 row also shows how
// far torch's own float32 is from float64.
void ExpectAgreesWithTorch(const Image& render, const Image& target) {
  Image gradient;
  const TrainingLoss ours = ComputeTrainingLoss(render, target, kGraphdecoLambdaDssim, &gradient);
  EXPECT_DOUBLE_EQ(GraphdecoSsim(render, target), ours.ssim);
  const std::vector<double> our_gradient(gradient.data.begin(), gradient.data.end());
  const TorchLoss exact = GraphdecoLossTorch(render, target, torch::kFloat64);
  const TorchLoss float32 = GraphdecoLossTorch(render, target, torch::kFloat32);
  ASSERT_EQ(exact.gradient.size(), our_gradient.size());
  double max_gradient = 0;
  for (double g : exact.gradient) max_gradient = std::max(max_gradient, std::abs(g));
  for (const TorchLoss* reference : {&exact, &float32}) {
    EXPECT_NEAR(ours.loss, reference->loss, 1e-5);
    EXPECT_NEAR(ours.ssim, reference->ssim, 1e-5);
    EXPECT_LE(MaxError(our_gradient, reference->gradient), 1e-5);
  }
  EXPECT_LE(MaxError(our_gradient, exact.gradient), 1e-4 * max_gradient);
  std::printf(
      "%dx%dx%d, max |gradient| %.2e; error against float64: ours loss %.1e, gradient "
      "%.1e; torch float32 loss %.1e, gradient %.1e\n",
      render.width,
      render.height,
      render.channels,
      max_gradient,
      std::abs(ours.loss - exact.loss),
      MaxError(our_gradient, exact.gradient),
      std::abs(float32.loss - exact.loss),
      MaxError(float32.gradient, exact.gradient));
}

TEST(TrainingLossTorch, RandomImages) {
  const auto [render, target] = RandomLossPair(64, 48, 3, 11);
  ExpectAgreesWithTorch(render, target);
}

TEST(TrainingLossTorch, SmoothImagesAtTrainingSize) {
  const auto [render, target] = SmoothLossPair(160, 120, 3);
  ExpectAgreesWithTorch(render, target);
}

TEST(TrainingLossTorch, OddSizesAndOneChannel) {
  const auto [render, target] = RandomLossPair(7, 30, 1, 12);
  ExpectAgreesWithTorch(render, target);
}

}  // namespace
}  // namespace posecompass
