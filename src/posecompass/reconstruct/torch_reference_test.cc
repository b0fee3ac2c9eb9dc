// The libtorch oracle against the double-precision reference renderer: the
// same forward to 1e-9, and autograd gradients equal to central finite
// differences of ReferenceRender (on its double-parameter overload).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "posecompass/reconstruct/torch_reference_render.h"
#include "posecompass/render/reference_renderer.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

const std::array<double, 3> kBackground = {0.2, 0.5, 0.9};

Intrinsics SmallCamera(int width, int height) {
  Intrinsics camera;
  camera.width = width;
  camera.height = height;
  camera.fx = 1.1 * width;  // tan(fov_x / 2) = 0.45, the Jacobian's clamp at +/-0.59
  camera.fy = 1.15 * width;
  camera.cx = 0.5 * width + 0.3;
  camera.cy = 0.5 * height - 0.2;
  return camera;
}

// A camera that is neither at the origin nor axis-aligned.
Pose TestPose() {
  Pose world_from_cam;
  world_from_cam.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, -1.0, 0.4).normalized()));
  world_from_cam.translation = Eigen::Vector3d(0.4, -0.3, 1.2);
  return world_from_cam;
}

// The Gaussians RandomScene puts behind the near plane or below opacity 1/255.
bool BuiltToBeCulled(int i) { return i % 7 == 3 || i % 5 == 1; }

// `count` Gaussians mostly in front of the camera, some of them beyond the
// Jacobian's clamp; every 7th (from 3) behind the near plane, every 5th (from
// 1) with opacity below 1/255, every 5th (from 2) opaque enough to hit the
// 0.99 cap; DC terms that sometimes make a channel's sum negative (max(0, .)).
GaussianScene RandomScene(
    unsigned seed, int count, int sh_degree, const Pose& world_from_cam, const Intrinsics& camera) {
  std::mt19937 rng(seed);
  const auto uniform = [&](double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng);
  };
  std::normal_distribution<double> normal(0.0, 1.0);
  GaussianScene scene;
  scene.sh_degree = sh_degree;
  scene.Resize(static_cast<size_t>(count));
  const int k = scene.sh_coefficients();
  const double tan_x = camera.width / (2.0 * camera.fx);
  const double tan_y = camera.height / (2.0 * camera.fy);
  for (int i = 0; i < count; ++i) {
    const double z = i % 7 == 3 ? uniform(-0.5, 0.19) : uniform(0.8, 4.0);
    const Eigen::Vector3d p_in_cam(
        uniform(-1.6, 1.6) * tan_x * std::abs(z), uniform(-1.6, 1.6) * tan_y * std::abs(z), z);
    const Eigen::Vector3d p_in_world = world_from_cam * p_in_cam;
    const double rotation_norm = uniform(0.5, 2.0);
    for (int a = 0; a < 3; ++a) {
      scene.positions[3 * i + a] = static_cast<float>(p_in_world[a]);
      scene.log_scales[3 * i + a] = static_cast<float>(uniform(std::log(0.03), std::log(0.3)));
    }
    for (int a = 0; a < 4; ++a) {
      scene.rotations[4 * i + a] = static_cast<float>(rotation_norm * normal(rng));
    }
    const double logit = i % 5 == 1   ? uniform(-9.0, -6.0)
                         : i % 5 == 2 ? uniform(4.7, 7.0)
                                      : uniform(-4.0, 3.0);
    scene.opacity_logits[i] = static_cast<float>(logit);
    for (int c = 0; c < 3; ++c) {
      for (int j = 0; j < k; ++j) {
        scene.sh[(3 * i + c) * k + j] =
            static_cast<float>(j == 0 ? uniform(-2.6, 1.6) : uniform(-0.5, 0.5));
      }
    }
  }
  return scene;
}

// `count` large, nearly opaque Gaussians (opacity 0.95..0.999994) piled in
// front of the camera: many pairs hit the 0.99 cap and many pixels the 1e-4
// stop.
GaussianScene OpaqueScene(unsigned seed, int count, int sh_degree, const Intrinsics& camera) {
  std::mt19937 rng(seed);
  const auto uniform = [&](double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng);
  };
  GaussianScene scene;
  scene.sh_degree = sh_degree;
  scene.Resize(static_cast<size_t>(count));
  const int k = scene.sh_coefficients();
  const double tan_x = camera.width / (2.0 * camera.fx);
  const double tan_y = camera.height / (2.0 * camera.fy);
  for (int i = 0; i < count; ++i) {
    const double z = uniform(1.0, 3.0);
    scene.positions[3 * i] = static_cast<float>(uniform(-0.6, 0.6) * tan_x * z);
    scene.positions[3 * i + 1] = static_cast<float>(uniform(-0.6, 0.6) * tan_y * z);
    scene.positions[3 * i + 2] = static_cast<float>(z);
    for (int a = 0; a < 3; ++a) {
      scene.log_scales[3 * i + a] = static_cast<float>(uniform(std::log(0.4), std::log(1.0)));
    }
    for (int a = 0; a < 4; ++a) scene.rotations[4 * i + a] = static_cast<float>(uniform(-1, 1));
    scene.opacity_logits[i] = static_cast<float>(uniform(3.0, 12.0));
    for (int c = 0; c < 3 * k; ++c) {
      scene.sh[3 * i * k + c] =
          static_cast<float>(c % k == 0 ? uniform(-0.5, 1.5) : uniform(-0.4, 0.4));
    }
  }
  return scene;
}

// Fixed random weights of the loss sum(w_rgb rgb) + sum(w_alpha alpha) + sum(w_depth depth).
struct LossWeights {
  std::vector<double> rgb, alpha, depth;  // [H, W, 3], [H, W], [H, W]
};

LossWeights RandomWeights(unsigned seed, const Intrinsics& camera) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const size_t pixels = static_cast<size_t>(camera.width) * camera.height;
  LossWeights w;
  for (size_t i = 0; i < 3 * pixels; ++i) w.rgb.push_back(uniform(rng));
  for (size_t i = 0; i < pixels; ++i) w.alpha.push_back(uniform(rng));
  for (size_t i = 0; i < pixels; ++i) w.depth.push_back(0.3 * uniform(rng));
  return w;
}

double Loss(const ReferenceImage& image, const LossWeights& w) {
  double sum = 0.0;
  for (size_t i = 0; i < w.rgb.size(); ++i) sum += w.rgb[i] * image.rgb[i];
  for (size_t i = 0; i < w.alpha.size(); ++i) {
    sum += w.alpha[i] * image.alpha[i] + w.depth[i] * image.depth[i];
  }
  return sum;
}

torch::Tensor Tensor(const std::vector<double>& values) {  // [values.size()]
  return torch::tensor(values, torch::TensorOptions().dtype(torch::kFloat64));
}

torch::Tensor Loss(const TorchRender& render, const LossWeights& w) {
  return (render.rgb.reshape({-1}) * Tensor(w.rgb)).sum() +
         (render.alpha.reshape({-1}) * Tensor(w.alpha)).sum() +
         (render.depth.reshape({-1}) * Tensor(w.depth)).sum();
}

// max |a - b| over the elements of `a` (any shape) and `b` (the same, flat).
double MaxDifference(const torch::Tensor& a, const std::vector<double>& b) {
  const torch::Tensor flat = a.detach().contiguous().reshape({-1});
  EXPECT_EQ(static_cast<size_t>(flat.numel()), b.size());
  const double* data = flat.data_ptr<double>();
  double worst = 0.0;
  for (size_t i = 0; i < b.size(); ++i) worst = std::max(worst, std::abs(data[i] - b[i]));
  return worst;
}

struct ForwardDifference {
  double rgb = 0.0, alpha = 0.0, depth = 0.0;
};

ForwardDifference CompareForward(const TorchRender& render, const ReferenceImage& reference) {
  return {MaxDifference(render.rgb, reference.rgb),
          MaxDifference(render.alpha, reference.alpha),
          MaxDifference(render.depth, reference.depth)};
}

TEST(TorchReferenceRender, ForwardEqualsReferenceRender) {
  const Pose pose = TestPose();
  ForwardDifference worst;
  int scenes = 0;
  for (const auto& [width, height] : {std::pair{16, 12}, std::pair{24, 18}}) {
    const Intrinsics camera = SmallCamera(width, height);
    for (int degree = 0; degree <= 3; ++degree) {
      for (unsigned seed = 0; seed < 3; ++seed) {
        const int count = 12 + static_cast<int>(seed * 11 + degree * 7 + width) % 29;
        const GaussianScene scene = RandomScene(100 * seed + degree, count, degree, pose, camera);
        const ReferenceImage reference = ReferenceRender(scene, pose, camera, kBackground);
        const TorchRender render =
            TorchReferenceRender(ToTorch(scene), degree, pose, camera, kBackground);
        const ForwardDifference d = CompareForward(render, reference);
        EXPECT_LE(d.rgb, 1e-9) << width << "x" << height << " degree " << degree;
        EXPECT_LE(d.alpha, 1e-9) << width << "x" << height << " degree " << degree;
        EXPECT_LE(d.depth, 1e-9) << width << "x" << height << " degree " << degree;
        // Not vacuous: Gaussians reach many pixels.
        EXPECT_GT(reference.total_blends, 100u);
        worst = {std::max(worst.rgb, d.rgb),
                 std::max(worst.alpha, d.alpha),
                 std::max(worst.depth, d.depth)};
        ++scenes;
      }
    }
  }
  std::printf("%d scenes: max |torch - reference| rgb %.1e, alpha %.1e, depth %.1e\n",
              scenes,
              worst.rgb,
              worst.alpha,
              worst.depth);
}

// Six capped (0.99) layers over the image centre: the blend stops after two.
TEST(TorchReferenceRender, ForwardStopsWhereTheReferenceStops) {
  const Intrinsics camera = SmallCamera(16, 12);
  GaussianScene scene;
  scene.Resize(6);
  for (int i = 0; i < 6; ++i) {
    const float p[3] = {0.02f * i, -0.01f * i, 1.0f + 0.3f * i};
    const float rotation[4] = {1.0f, 0.1f * i, 0.0f, -0.05f * i};
    for (int a = 0; a < 3; ++a) {
      scene.positions[3 * i + a] = p[a];
      scene.log_scales[3 * i + a] = std::log(0.3f + 0.05f * a);
      scene.sh[3 * i + a] = 0.4f * static_cast<float>(a - i % 3);
    }
    for (int a = 0; a < 4; ++a) scene.rotations[4 * i + a] = rotation[a];
    scene.opacity_logits[i] = 6.0f;
  }
  const ReferenceImage reference = ReferenceRender(scene, Pose::Identity(), camera, kBackground);
  const ForwardDifference d = CompareForward(
      TorchReferenceRender(ToTorch(scene), 0, Pose::Identity(), camera, kBackground), reference);
  EXPECT_LE(d.rgb, 1e-9);
  EXPECT_LE(d.alpha, 1e-9);
  EXPECT_LE(d.depth, 1e-9);
  const size_t centre = static_cast<size_t>(6 * 16 + 8);
  EXPECT_LT(reference.blends[centre], 6);
  EXPECT_GT(reference.alpha[centre], 0.999);
}

// Central differences of the reference's loss against autograd, one
// parameter kind at a time.
struct GradientAgreement {
  int components = 0;      // parameters compared
  int significant = 0;     // with |autograd| > 1e-5, 100 times the absolute tolerance
  int failures = 0;        // beyond the tolerance
  double max_error = 0.0;  // over the components within tolerance, |fd - autograd|
};

constexpr double kStep = 1e-6;

// |fd - autograd| allowed. The finite difference carries the loss's rounding
// (~2000 rounded terms of size ~1, over 2 h) and its truncation error
// (h^2 f''' / 6); the worst measured over every component here is 3e-8.
bool WithinTolerance(double fd, double autograd) {
  return std::abs(fd - autograd) <= 1e-7 + 1e-6 * std::abs(autograd);
}

GradientAgreement CompareGradient(ReferenceGaussians& params,
                                  std::vector<double> ReferenceGaussians::*member,
                                  const torch::Tensor& autograd,
                                  const Pose& pose,
                                  const Intrinsics& camera,
                                  const LossWeights& weights) {
  const torch::Tensor flat = autograd.contiguous().reshape({-1});
  const double* grad = flat.data_ptr<double>();
  std::vector<double>& values = params.*member;
  EXPECT_EQ(static_cast<size_t>(flat.numel()), values.size());
  GradientAgreement agreement;
  for (size_t j = 0; j < values.size(); ++j) {
    const double saved = values[j];
    values[j] = saved + kStep;
    const double plus = Loss(ReferenceRender(params, pose, camera, kBackground), weights);
    const double up = values[j];
    values[j] = saved - kStep;
    const double minus = Loss(ReferenceRender(params, pose, camera, kBackground), weights);
    const double step = up - values[j];
    values[j] = saved;
    const double fd = (plus - minus) / step;
    ++agreement.components;
    if (std::abs(grad[j]) > 1e-5) ++agreement.significant;
    if (WithinTolerance(fd, grad[j])) {
      agreement.max_error = std::max(agreement.max_error, std::abs(fd - grad[j]));
    } else {
      ++agreement.failures;
    }
  }
  return agreement;
}

// A finite difference whose +/- step straddles a discrete decision (the 1/255
// skip, the 1e-4 stop: jumps; the 0.99 cap, a clamp, max(0, .): kinks) is not
// a derivative; on these scenes that is rare, so at most 1% of each kind may
// disagree (the fixed seeds give none; see the printed counts). `culled`
// marks the Gaussians whose gradient must be exactly zero.
void ExpectGradientsMatchFiniteDifferences(const char* label,
                                           const GaussianScene& scene,
                                           const Pose& pose,
                                           const Intrinsics& camera,
                                           unsigned seed,
                                           const std::vector<bool>& culled) {
  const int degree = scene.sh_degree;
  const int count = static_cast<int>(scene.size());
  const LossWeights weights = RandomWeights(seed + 1, camera);
  const TorchGaussians g = ToTorch(scene);
  Loss(TorchReferenceRender(g, degree, pose, camera, kBackground), weights).backward();
  ReferenceGaussians params = ToReferenceGaussians(scene);

  const struct {
    const char* name;
    std::vector<double> ReferenceGaussians::*member;
    torch::Tensor grad;
  } kinds[] = {{"positions", &ReferenceGaussians::positions, g.positions.grad()},
               {"log_scales", &ReferenceGaussians::log_scales, g.log_scales.grad()},
               {"rotations", &ReferenceGaussians::rotations, g.rotations.grad()},
               {"opacity_logits", &ReferenceGaussians::opacity_logits, g.opacity_logits.grad()},
               {"sh", &ReferenceGaussians::sh, g.sh.grad()}};
  for (const auto& kind : kinds) {
    ASSERT_TRUE(kind.grad.defined()) << kind.name;
    const GradientAgreement a =
        CompareGradient(params, kind.member, kind.grad, pose, camera, weights);
    std::printf(
        "%s degree %d %-14s %4d components, %4d with |grad| > 1e-5, %d beyond tolerance, "
        "max error within %.1e\n",
        label,
        degree,
        kind.name,
        a.components,
        a.significant,
        a.failures,
        a.max_error);
    EXPECT_LE(a.failures, a.components / 100) << kind.name << ", degree " << degree;
    EXPECT_GE(a.significant, a.components / 5) << kind.name << ", degree " << degree;

    // Culled Gaussians get exactly zero gradient.
    const torch::Tensor rows = kind.grad.reshape({count, -1});
    for (int i = 0; i < count; ++i) {
      if (culled[i]) {
        EXPECT_EQ(rows[i].abs().max().item<double>(), 0.0) << kind.name << ", Gaussian " << i;
      }
    }
  }
}

// Random scenes with culled Gaussians (behind the near plane, below opacity
// 1/255), Gaussians beyond the Jacobian's clamp and negative colour sums.
void ExpectRandomSceneGradientsMatch(unsigned seed, int count, int degree) {
  const Pose pose = TestPose();
  const Intrinsics camera = SmallCamera(24, 18);
  std::vector<bool> culled;
  for (int i = 0; i < count; ++i) culled.push_back(BuiltToBeCulled(i));
  ExpectGradientsMatchFiniteDifferences(
      "random", RandomScene(seed, count, degree, pose, camera), pose, camera, seed, culled);
}

TEST(TorchReferenceRender, GradientsMatchFiniteDifferencesDegree0) {
  ExpectRandomSceneGradientsMatch(11, 40, 0);
}
TEST(TorchReferenceRender, GradientsMatchFiniteDifferencesDegree1) {
  ExpectRandomSceneGradientsMatch(12, 30, 1);
}
TEST(TorchReferenceRender, GradientsMatchFiniteDifferencesDegree2) {
  ExpectRandomSceneGradientsMatch(13, 20, 2);
}
TEST(TorchReferenceRender, GradientsMatchFiniteDifferencesDegree3) {
  ExpectRandomSceneGradientsMatch(14, 16, 3);
}

// Through the 0.99 cap and the 1e-4 stop.
TEST(TorchReferenceRender, GradientsMatchFiniteDifferencesOnOpaqueScenes) {
  const Intrinsics camera = SmallCamera(16, 12);
  const GaussianScene scene = OpaqueScene(21, 16, 1, camera);
  const ReferenceImage reference = ReferenceRender(scene, Pose::Identity(), camera, kBackground);
  // Over a quarter of the pixels end with T < 1e-3, where the stop acts (at
  // this seed 147 of the 192 pixels stop and 33 pairs are capped).
  const auto opaque = std::count_if(
      reference.alpha.begin(), reference.alpha.end(), [](double a) { return a > 0.999; });
  EXPECT_GT(opaque, static_cast<long>(reference.alpha.size() / 4));
  ExpectGradientsMatchFiniteDifferences(
      "opaque", scene, Pose::Identity(), camera, 21, std::vector<bool>(scene.size(), false));
}

// Only the first (active + 1)^2 coefficients of each channel are read.
TEST(TorchReferenceRender, CoefficientsAboveTheActiveDegreeAreIgnored) {
  const Pose pose = TestPose();
  const Intrinsics camera = SmallCamera(16, 12);
  const GaussianScene scene = RandomScene(7, 24, 3, pose, camera);
  for (int active = 0; active < 3; ++active) {
    GaussianScene truncated = scene;
    truncated.sh_degree = active;
    const int k = truncated.sh_coefficients();
    truncated.sh.clear();
    for (size_t row = 0; row < 3 * scene.size(); ++row) {
      const auto first = scene.sh.begin() + static_cast<std::ptrdiff_t>(16 * row);
      truncated.sh.insert(truncated.sh.end(), first, first + k);
    }
    const TorchGaussians g = ToTorch(scene);
    const TorchRender render = TorchReferenceRender(g, active, pose, camera, kBackground);
    const ForwardDifference d =
        CompareForward(render, ReferenceRender(truncated, pose, camera, kBackground));
    EXPECT_LE(d.rgb, 1e-9) << "active degree " << active;
    render.rgb.sum().backward();
    EXPECT_GT(g.sh.grad().narrow(2, 0, k).abs().max().item<double>(), 0.0);
    EXPECT_EQ(g.sh.grad().narrow(2, k, 16 - k).abs().max().item<double>(), 0.0);
  }
}

TEST(TorchReferenceRender, MalformedInputIsAnInputError) {
  const Pose pose = TestPose();
  const Intrinsics camera = SmallCamera(16, 12);
  const TorchGaussians g = ToTorch(RandomScene(3, 12, 1, pose, camera));
  EXPECT_THROW(TorchReferenceRender(g, 2, pose, camera), InputError);
  EXPECT_THROW(TorchReferenceRender(g, -1, pose, camera), InputError);
  TorchGaussians bad = g;
  bad.positions = g.positions.narrow(1, 0, 2);
  EXPECT_THROW(TorchReferenceRender(bad, 1, pose, camera), InputError);
  bad = g;
  bad.sh = torch::zeros({12, 3, 5}, torch::TensorOptions().dtype(torch::kFloat64));
  EXPECT_THROW(TorchReferenceRender(bad, 1, pose, camera), InputError);
  bad = g;
  bad.rotations = g.rotations.detach().to(torch::kFloat32);
  EXPECT_THROW(TorchReferenceRender(bad, 1, pose, camera), InputError);
  bad = g;
  bad.opacity_logits = torch::Tensor();
  EXPECT_THROW(TorchReferenceRender(bad, 1, pose, camera), InputError);
}

}  // namespace
}  // namespace posecompass
