// The rasterizer's hand-written gradients against libtorch autograd through
// the plain per-pixel implementation of the same forward
// (torch_reference_render.h), on tiny images: within 1e-5.
#include <gtest/gtest.h>
#include <torch/types.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <string>
#include <tuple>

#include "posecompass/reconstruct/raster.h"
#include "posecompass/reconstruct/torch_reference_render.h"

namespace posecompass {
namespace {

// Random Gaussians in front of the identity camera; `opaque` raises the
// opacities so that pixels reach the 0.99 cap and the 1e-4 stop.
GaussianScene TinyScene(std::uint32_t seed, int n, int degree, bool opaque) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const auto uniform = [&](double a, double b) { return a + (b - a) * unit(rng); };
  GaussianScene scene;
  scene.sh_degree = degree;
  scene.Resize(static_cast<size_t>(n));
  const int k = scene.sh_coefficients();
  for (int i = 0; i < n; ++i) {
    const double z = uniform(1.5, 3.5);
    scene.positions[3 * i] = static_cast<float>(uniform(-0.4, 0.4) * z);
    scene.positions[3 * i + 1] = static_cast<float>(uniform(-0.3, 0.3) * z);
    scene.positions[3 * i + 2] = static_cast<float>(z);
    for (int a = 0; a < 3; ++a) {
      scene.log_scales[3 * i + a] = static_cast<float>(std::log(uniform(0.05, 0.3) * z / 2.5));
    }
    for (int a = 0; a < 4; ++a) scene.rotations[4 * i + a] = static_cast<float>(uniform(-1, 1));
    scene.opacity_logits[i] = static_cast<float>(opaque ? uniform(2.0, 7.0) : uniform(-1.5, 2.0));
    for (int c = 0; c < 3; ++c) {
      scene.sh[(3 * i + c) * k] = static_cast<float>(uniform(-0.5, 1.5));
      for (int j = 1; j < k; ++j)
        scene.sh[(3 * i + c) * k + j] = static_cast<float>(uniform(-0.3, 0.3));
    }
  }
  return scene;
}

// Largest |a - b| / max(1, |b|) over the components.
double MaxError(const std::vector<float>& a, const torch::Tensor& b) {
  const torch::Tensor flat = b.contiguous().view({-1});
  EXPECT_EQ(static_cast<int64_t>(a.size()), flat.numel());
  const double* values = flat.data_ptr<double>();
  double worst = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    worst = std::max(worst, std::abs(a[i] - values[i]) / std::max(1.0, std::abs(values[i])));
  }
  return worst;
}

// (SH degree, opaque).
class RasterAutogradTest : public ::testing::TestWithParam<std::tuple<int, bool>> {};

TEST_P(RasterAutogradTest, GradientsEqualLibtorchAutograd) {
  const auto [degree, opaque] = GetParam();
  Intrinsics camera;
  camera.width = 12;
  camera.height = 9;
  camera.fx = camera.fy = 13.0;
  camera.cx = 6.2;
  camera.cy = 4.4;
  Pose pose;
  pose.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.05, Eigen::Vector3d(1, 2, 0.5).normalized()));
  const GaussianScene scene = TinyScene(21 + degree, 18, degree, opaque);
  const std::array<float, 3> background = {0.3f, 0.1f, 0.6f};

  std::mt19937 rng(8);
  std::uniform_real_distribution<float> weight(-1.0f, 1.0f);
  const size_t pixels = static_cast<size_t>(camera.width) * camera.height;
  std::vector<float> w_rgb(3 * pixels), w_alpha(pixels), w_depth(pixels);
  for (float& v : w_rgb) v = weight(rng);
  for (float& v : w_alpha) v = weight(rng);
  for (float& v : w_depth) v = 0.2f * weight(rng);

  RasterOptions options;
  options.background = background;
  DifferentiableRasterizer raster(options);
  RasterImages images;
  raster.Forward(scene, degree, pose, camera, &images);
  SceneGradients g;
  raster.Backward(w_rgb.data(), w_alpha.data(), w_depth.data(), &g);

  const TorchGaussians t = ToTorch(scene);
  const TorchRender render =
      TorchReferenceRender(t, degree, pose, camera, {background[0], background[1], background[2]});
  const auto as_tensor = [](std::vector<float>& v, std::vector<int64_t> shape) {
    return torch::from_blob(v.data(), shape, torch::kFloat32).to(torch::kFloat64);
  };
  const torch::Tensor loss =
      (render.rgb * as_tensor(w_rgb, {camera.height, camera.width, 3})).sum() +
      (render.alpha * as_tensor(w_alpha, {camera.height, camera.width})).sum() +
      (render.depth * as_tensor(w_depth, {camera.height, camera.width})).sum();
  loss.backward();

  // The forward agrees first: otherwise the two differentiate different images.
  const torch::Tensor rgb = render.rgb.detach().contiguous();
  double forward_error = 0.0;
  for (size_t i = 0; i < 3 * pixels; ++i) {
    forward_error =
        std::max(forward_error, std::abs(images.rgb.data[i] - rgb.data_ptr<double>()[i]));
  }
  EXPECT_LT(forward_error, 1e-6);

  EXPECT_LE(MaxError(g.positions, t.positions.grad()), 1e-5);
  EXPECT_LE(MaxError(g.log_scales, t.log_scales.grad()), 1e-5);
  EXPECT_LE(MaxError(g.rotations, t.rotations.grad()), 1e-5);
  EXPECT_LE(MaxError(g.opacity_logits, t.opacity_logits.grad()), 1e-5);
  EXPECT_LE(MaxError(g.sh, t.sh.grad()), 1e-5);
  // Not vacuous: the scene does move the loss.
  EXPECT_GT(t.positions.grad().abs().max().item<double>(), 1e-3);
}

INSTANTIATE_TEST_SUITE_P(Scenes,
                         RasterAutogradTest,
                         ::testing::Combine(::testing::Values(0, 1, 2, 3), ::testing::Bool()));

}  // namespace
}  // namespace posecompass
