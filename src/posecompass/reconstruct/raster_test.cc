// The differentiable rasterizer: its forward against the double reference
// renderer, its gradients against central finite differences of that
// renderer (per parameter kind), exact zeros where the forward culls or
// clamps, and the same gradient bytes for any thread count.
#include "posecompass/reconstruct/raster.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <string>
#include <tuple>

#include "posecompass/render/reference_renderer.h"

namespace posecompass {
namespace {

Intrinsics SmallCamera(int width, int height) {
  Intrinsics camera;
  camera.width = width;
  camera.height = height;
  camera.fx = camera.fy = 1.1 * width;
  camera.cx = 0.5 * width + 0.3;
  camera.cy = 0.5 * height - 0.2;
  return camera;
}

Pose TiltedPose() {
  Pose pose;
  pose.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d(0.3, 1.0, 0.2).normalized()));
  pose.translation = Eigen::Vector3d(0.05, -0.1, 0.02);
  return pose;
}

// n Gaussians in front of `pose`'s camera: sizes of a few pixels, colours
// away from the max(0, .) clamp. Plain: opacities well inside (1/255, 0.99).
// Dense: opacities up to sigmoid(8), so that pixels reach the 0.99 cap and
// the 1e-4 stop, and a quarter of the Gaussians beyond the Jacobian's x/z
// clamp (outside the view, large enough to reach into it).
GaussianScene RandomScene(
    std::uint32_t seed, int n, int degree, const Pose& pose, bool dense = false) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const auto uniform = [&](double a, double b) { return a + (b - a) * unit(rng); };
  GaussianScene scene;
  scene.sh_degree = degree;
  scene.Resize(static_cast<size_t>(n));
  const int k = scene.sh_coefficients();
  for (int i = 0; i < n; ++i) {
    const double z = uniform(1.5, 4.0);
    const bool outside = dense && i % 4 == 3;
    const double side = unit(rng) < 0.5 ? -1.0 : 1.0;
    const Eigen::Vector3d in_cam(outside ? side * uniform(0.62, 0.7) * z : uniform(-0.35, 0.35) * z,
                                 uniform(-0.3, 0.3) * z,
                                 z);
    const Eigen::Vector3d world = pose * in_cam;
    for (int a = 0; a < 3; ++a) {
      scene.positions[3 * i + a] = static_cast<float>(world[a]);
      scene.log_scales[3 * i + a] =
          static_cast<float>(std::log(uniform(0.04, 0.25) * z / 3.0 * (outside ? 2.5 : 1.0)));
    }
    for (int a = 0; a < 4; ++a) scene.rotations[4 * i + a] = static_cast<float>(uniform(-1, 1));
    scene.opacity_logits[i] = static_cast<float>(dense ? uniform(2.0, 8.0) : uniform(-1.5, 2.0));
    if (dense && i < 4) {
      // A stack of near-opaque Gaussians in front: their centres sit at the
      // 0.99 cap and the pixels behind them at the 1e-4 stop.
      const Eigen::Vector3d stacked =
          pose * Eigen::Vector3d(0.05 * i - 0.1, 0.02 * i, 1.6 + 0.1 * i);
      for (int a = 0; a < 3; ++a) {
        scene.positions[3 * i + a] = static_cast<float>(stacked[a]);
        scene.log_scales[3 * i + a] = static_cast<float>(std::log(0.15));
      }
      scene.opacity_logits[i] = 7.0f;
    }
    for (int c = 0; c < 3; ++c) {
      scene.sh[(3 * i + c) * k] = static_cast<float>(uniform(0.2, 1.5));
      for (int j = 1; j < k; ++j)
        scene.sh[(3 * i + c) * k + j] = static_cast<float>(uniform(-0.2, 0.2));
    }
  }
  return scene;
}

struct Weights {
  std::vector<float> rgb, alpha, depth;
};

Weights RandomWeights(std::uint32_t seed, const Intrinsics& camera) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> w(-1.0f, 1.0f);
  Weights weights;
  const size_t pixels = static_cast<size_t>(camera.width) * camera.height;
  for (size_t i = 0; i < 3 * pixels; ++i) weights.rgb.push_back(w(rng));
  for (size_t i = 0; i < pixels; ++i) weights.alpha.push_back(w(rng));
  for (size_t i = 0; i < pixels; ++i) weights.depth.push_back(0.2f * w(rng));
  return weights;
}

// The weighted sum of the reference render's outputs; *blends receives its
// per-pixel blend counts (the forward's discrete decisions).
double ReferenceLoss(const GaussianScene& scene,
                     const Pose& pose,
                     const Intrinsics& camera,
                     const std::array<double, 3>& background,
                     const Weights& w,
                     std::vector<int>* blends) {
  const ReferenceImage image = ReferenceRender(scene, pose, camera, background);
  *blends = image.blends;
  double loss = 0.0;
  for (size_t i = 0; i < image.rgb.size(); ++i) loss += w.rgb[i] * image.rgb[i];
  for (size_t i = 0; i < image.alpha.size(); ++i) {
    loss += w.alpha[i] * image.alpha[i] + w.depth[i] * image.depth[i];
  }
  return loss;
}

struct Comparison {
  int compared = 0;
  int zero =
      0;  // a derivative that vanishes: both below 1e-9 (e.g. an isotropic Gaussian's rotation)
  int relative = 0;        // within 1e-3 relative
  int passed = 0;          // within 1e-3 relative or 1e-5 absolute
  int near_threshold = 0;  // left out: a step changed which pairs blend
  std::string worst;
};

using LossFunction = std::function<double(std::vector<int>* blends)>;

// Central differences of the reference loss in every component of `values`
// (a parameter array of `scene`), each against analytic[i].
void CompareWithFiniteDifferences(GaussianScene* scene,
                                  std::vector<float>* values,
                                  const std::vector<float>& analytic,
                                  double step,
                                  const LossFunction& loss,
                                  Comparison* result) {
  double worst_error = 0.0;
  std::vector<int> blends, blends_step;
  loss(&blends);
  for (size_t i = 0; i < values->size(); ++i) {
    const float original = (*values)[i];
    // The central difference over +-h (h the float-rounded step actually
    // taken), and false when the step changed which pairs blend.
    bool same_blends = true;
    const auto central = [&](double step_size, double* h) {
      const float up = static_cast<float>(original + step_size);
      const float down = static_cast<float>(original - step_size);
      (*values)[i] = up;
      const double loss_up = loss(&blends_step);
      same_blends = same_blends && blends_step == blends;
      (*values)[i] = down;
      const double loss_down = loss(&blends_step);
      same_blends = same_blends && blends_step == blends;
      (*values)[i] = original;
      *h = 0.5 * (double{up} - double{down});
      return (loss_up - loss_down) / (double{up} - double{down});
    };
    // Richardson's extrapolation of the steps h and h / 2: the O(h^2) term
    // of the central difference cancels.
    double h_full = 0.0, h_half = 0.0;
    const double full = central(step, &h_full);
    const double half = central(0.5 * step, &h_half);
    // A parameter this close to a threshold (alpha 1/255, the 1e-4 stop, the
    // near plane) has no derivative to compare with.
    if (!same_blends) {
      ++result->near_threshold;
      continue;
    }
    const double ratio = (h_full / h_half) * (h_full / h_half);
    const double numeric = half + (half - full) / (ratio - 1.0);
    const double error = std::abs(numeric - analytic[i]);
    const bool within_relative = error <= 1e-3 * std::abs(numeric);
    const bool ok = within_relative || error <= 1e-5;
    ++result->compared;
    if (std::abs(numeric) < 1e-9 && std::abs(analytic[i]) < 1e-9) ++result->zero;
    if (within_relative) ++result->relative;
    if (ok) ++result->passed;
    if (!ok && error > worst_error) {
      worst_error = error;
      result->worst = "component " + std::to_string(i) + ": analytic " +
                      std::to_string(analytic[i]) + " numeric " + std::to_string(numeric);
    }
  }
  (void)scene;
}

// (SH degree, dense scene).
class RasterGradientTest : public ::testing::TestWithParam<std::tuple<int, bool>> {};

TEST_P(RasterGradientTest, MatchesCentralDifferencesOfTheReferenceRenderer) {
  const auto [degree, dense] = GetParam();
  const Intrinsics camera = SmallCamera(24, 18);
  const Pose pose = TiltedPose();
  GaussianScene scene = RandomScene(11 + degree, dense ? 60 : 24, degree, pose, dense);
  const std::array<float, 3> background = {0.2f, 0.4f, 0.1f};
  const std::array<double, 3> background_d = {0.2f, 0.4f, 0.1f};
  const Weights w = RandomWeights(5, camera);

  RasterOptions options;
  options.background = background;
  DifferentiableRasterizer raster(options);
  RasterImages images;
  raster.Forward(scene, degree, pose, camera, &images);
  SceneGradients gradients;
  raster.Backward(w.rgb.data(), w.alpha.data(), w.depth.data(), &gradients);
  ASSERT_GT(raster.stats().blends, 1000u);
  if (dense) {
    // Some pixels come near the 1e-4 stop (which keeps T >= 1e-4).
    EXPECT_GT(*std::max_element(images.alpha.data.begin(), images.alpha.data.end()), 0.999f);
  }

  const LossFunction loss = [&](std::vector<int>* blends) {
    return ReferenceLoss(scene, pose, camera, background_d, w, blends);
  };
  struct Kind {
    const char* name;
    std::vector<float>* values;
    const std::vector<float>* analytic;
    double step;
  };
  const Kind kinds[] = {
      {"positions", &scene.positions, &gradients.positions, 1e-4},
      {"log_scales", &scene.log_scales, &gradients.log_scales, 1e-4},
      {"rotations", &scene.rotations, &gradients.rotations, 1e-4},
      {"opacity_logits", &scene.opacity_logits, &gradients.opacity_logits, 1e-4},
      {"sh", &scene.sh, &gradients.sh, 1e-3},
  };
  for (const Kind& kind : kinds) {
    Comparison result;
    CompareWithFiniteDifferences(&scene, kind.values, *kind.analytic, kind.step, loss, &result);
    // At least 99% of the non-vanishing ones within 1e-3 relative, and every
    // other one within 1e-5.
    EXPECT_GE(result.relative, 0.99 * (result.compared - result.zero))
        << kind.name << ": " << result.relative << " of " << result.compared - result.zero
        << " non-vanishing within 1e-3 relative";
    EXPECT_EQ(result.passed, result.compared)
        << kind.name << ": " << result.passed << " of " << result.compared
        << " within 1e-3 relative or 1e-5 absolute; worst " << result.worst;
    std::printf(
        "%s: %d of %d within 1e-3 relative (%d vanishing), %d within 1e-3 relative or "
        "1e-5 absolute, %d left out near a threshold\n",
        kind.name,
        result.relative,
        result.compared,
        result.zero,
        result.passed,
        result.near_threshold);
    EXPECT_LE(result.near_threshold, result.compared / 10)
        << kind.name << ": " << result.near_threshold << " components near a threshold";
  }
}

INSTANTIATE_TEST_SUITE_P(ShDegrees,
                         RasterGradientTest,
                         ::testing::Combine(::testing::Values(0, 1, 2, 3), ::testing::Bool()));

// Plain and dense scenes (the dense ones hold Gaussians centred outside the
// view that reach into it, which the early cull and the per-row spans must
// keep): the same pixels blend as in the reference.
// (dense, Gaussians): 10,000 spans several of the binning's chunks of depth
// order.
class RasterForwardTest : public ::testing::TestWithParam<std::tuple<bool, int>> {};

TEST_P(RasterForwardTest, MatchesTheReferenceRenderer) {
  const auto [dense, count] = GetParam();
  const Intrinsics camera = SmallCamera(40, 30);
  const Pose pose = TiltedPose();
  const GaussianScene scene = RandomScene(3, count, 3, pose, dense);
  RasterOptions options;
  options.background = {0.1f, 0.2f, 0.3f};
  DifferentiableRasterizer raster(options);
  RasterImages images;
  raster.Forward(scene, 3, pose, camera, &images);
  const ReferenceImage reference = ReferenceRender(scene, pose, camera, {0.1f, 0.2f, 0.3f});
  double max_rgb = 0, max_alpha = 0;
  for (size_t i = 0; i < reference.rgb.size(); ++i) {
    max_rgb = std::max(max_rgb, std::abs(images.rgb.data[i] - reference.rgb[i]));
  }
  for (size_t i = 0; i < reference.alpha.size(); ++i) {
    max_alpha = std::max(max_alpha, std::abs(images.alpha.data[i] - reference.alpha[i]));
  }
  EXPECT_LT(max_rgb, 1e-4);
  EXPECT_LT(max_alpha, 1e-4);
  EXPECT_EQ(raster.stats().blends, reference.total_blends);
}

INSTANTIATE_TEST_SUITE_P(Scenes,
                         RasterForwardTest,
                         ::testing::Combine(::testing::Bool(), ::testing::Values(200, 10000)));

TEST(RasterTest, CulledAndClampedValuesGetExactlyZeroGradient) {
  const Intrinsics camera = SmallCamera(24, 18);
  const Pose pose;
  GaussianScene scene = RandomScene(7, 12, 1, pose);
  // 0: behind the near plane; 1: opacity below 1/255; 2: red channel clamped at 0.
  scene.positions[2] = 0.1f;
  scene.opacity_logits[1] = -6.0f;
  const int k = scene.sh_coefficients();
  scene.sh[(3 * 2 + 0) * k] = -3.0f;
  DifferentiableRasterizer raster;
  RasterImages images;
  raster.Forward(scene, 1, pose, camera, &images);
  const Weights w = RandomWeights(9, camera);
  SceneGradients g;
  raster.Backward(w.rgb.data(), w.alpha.data(), w.depth.data(), &g);
  for (int gaussian = 0; gaussian < 2; ++gaussian) {
    EXPECT_EQ(raster.visible()[gaussian], 0);
    for (int a = 0; a < 3; ++a) EXPECT_EQ(g.positions[3 * gaussian + a], 0.0f);
    for (int a = 0; a < 3; ++a) EXPECT_EQ(g.log_scales[3 * gaussian + a], 0.0f);
    for (int a = 0; a < 4; ++a) EXPECT_EQ(g.rotations[4 * gaussian + a], 0.0f);
    EXPECT_EQ(g.opacity_logits[gaussian], 0.0f);
    for (int j = 0; j < 3 * k; ++j) EXPECT_EQ(g.sh[3 * k * gaussian + j], 0.0f);
  }
  ASSERT_EQ(raster.visible()[2], 1);
  for (int j = 0; j < k; ++j) EXPECT_EQ(g.sh[(3 * 2 + 0) * k + j], 0.0f);
  EXPECT_NE(g.sh[(3 * 2 + 1) * k], 0.0f);
}

TEST(RasterTest, ActiveDegreeLeavesHigherCoefficientsWithoutGradient) {
  const Intrinsics camera = SmallCamera(24, 18);
  const Pose pose;
  const GaussianScene scene = RandomScene(5, 10, 3, pose);
  DifferentiableRasterizer raster;
  RasterImages images;
  raster.Forward(scene, 1, pose, camera, &images);
  const Weights w = RandomWeights(2, camera);
  SceneGradients g;
  raster.Backward(w.rgb.data(), nullptr, nullptr, &g);
  const int k = scene.sh_coefficients();
  bool low_nonzero = false;
  for (size_t i = 0; i < scene.size(); ++i) {
    for (int c = 0; c < 3; ++c) {
      for (int j = 0; j < k; ++j) {
        const float value = g.sh[(3 * i + c) * k + j];
        if (j >= 4) {
          EXPECT_EQ(value, 0.0f);
        }
        if (j < 4 && value != 0.0f) low_nonzero = true;
      }
    }
  }
  EXPECT_TRUE(low_nonzero);
}

// 12,000 Gaussians: several binning chunks and reduction ranges.
class RasterThreadsTest : public ::testing::TestWithParam<int> {};

TEST_P(RasterThreadsTest, GradientsAreTheSameBytesForAnyThreadCount) {
  const Intrinsics camera = SmallCamera(80, 60);
  const Pose pose = TiltedPose();
  const GaussianScene scene = RandomScene(13, GetParam(), 2, pose);
  const Weights w = RandomWeights(4, camera);
  std::vector<SceneGradients> results;
  for (const int threads : {1, 2, 4}) {
    RasterOptions options;
    options.threads = threads;
    DifferentiableRasterizer raster(options);
    RasterImages images;
    raster.Forward(scene, 2, pose, camera, &images);
    SceneGradients g;
    raster.Backward(w.rgb.data(), w.alpha.data(), w.depth.data(), &g);
    results.push_back(g);
  }
  for (size_t r = 1; r < results.size(); ++r) {
    EXPECT_EQ(results[r].positions, results[0].positions);
    EXPECT_EQ(results[r].log_scales, results[0].log_scales);
    EXPECT_EQ(results[r].rotations, results[0].rotations);
    EXPECT_EQ(results[r].opacity_logits, results[0].opacity_logits);
    EXPECT_EQ(results[r].sh, results[0].sh);
    EXPECT_EQ(results[r].mean2d, results[0].mean2d);
  }
}

INSTANTIATE_TEST_SUITE_P(Scenes, RasterThreadsTest, ::testing::Values(400, 12000));

}  // namespace
}  // namespace posecompass
