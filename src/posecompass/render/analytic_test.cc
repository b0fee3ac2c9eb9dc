// Hand-computed cases: one Gaussian's profile and cut, near plane, Gaussians
// behind the camera, tile borders, the stop rule, background linearity, SH
// colour of each degree, an off-centre principal point.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "posecompass/render/render_test_util.h"
#include "posecompass/render/renderer.h"

namespace posecompass {
namespace {

using render_test::AddGaussian;
using render_test::LookAt;
using render_test::SingleGaussian;

const double kColor[3] = {0.8, 0.4, 0.2};

RenderResult RenderScene(const GaussianScene& scene,
                         const Intrinsics& camera,
                         const Pose& pose = Pose::Identity(),
                         RenderOptions options = {}) {
  const PreparedScene prepared(scene);
  Renderer renderer(options);
  return renderer.Render(prepared, pose, camera);
}

// A 33x33 camera, focal 40, principal point on the centre of pixel (16, 16),
// and a Gaussian 4 units ahead whose projected variance is exactly 4 px^2
// (3.7 from the scale plus the 0.3 low-pass).
constexpr double kFocal = 40.0, kDepth = 4.0, kOpacity = 0.7, kVariance = 4.0;
Intrinsics CentredCamera() { return Intrinsics{kFocal, kFocal, 16.5, 16.5, 33, 33}; }
double CentredScale() { return std::sqrt(kVariance - 0.3) * kDepth / kFocal; }

TEST(AnalyticTest, CentreIsOpacityTimesColour) {
  const RenderResult r =
      RenderScene(SingleGaussian(0, 0, kDepth, CentredScale(), kOpacity, kColor), CentredCamera());
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(r.rgb.at(16, 16, c), kOpacity * kColor[c], 1e-6);
  EXPECT_NEAR(r.alpha.at(16, 16), kOpacity, 1e-6);
  EXPECT_NEAR(r.depth.at(16, 16), kDepth, 1e-5);
}

TEST(AnalyticTest, FallOffIsGaussianAndCutAtOneOver255) {
  const RenderResult r =
      RenderScene(SingleGaussian(0, 0, kDepth, CentredScale(), kOpacity, kColor), CentredCamera());
  for (int k = 1; k <= 6; ++k) {
    const double expected = kOpacity * std::exp(-0.5 * k * k / kVariance);
    EXPECT_NEAR(r.alpha.at(16 + k, 16), expected, 1e-6 + 1e-5 * expected) << k;
    EXPECT_NEAR(r.alpha.at(16, 16 - k), expected, 1e-6 + 1e-5 * expected) << k;
  }
  // alpha >= 1/255 exactly where r^2 <= 2 sigma^2 ln(255 o) = 41.48...: every
  // pixel with r^2 <= 41 is drawn, every other one is untouched.
  const double cut = 2.0 * kVariance * std::log(255.0 * kOpacity);
  ASSERT_GT(cut, 41.2);
  ASSERT_LT(cut, 41.8);
  int drawn = 0;
  for (int y = 0; y < 33; ++y) {
    for (int x = 0; x < 33; ++x) {
      const int r2 = (x - 16) * (x - 16) + (y - 16) * (y - 16);
      if (r2 <= 41) {
        EXPECT_GE(r.alpha.at(x, y), 1.0f / 255.0f) << x << "," << y;
        ++drawn;
      } else {
        EXPECT_EQ(r.alpha.at(x, y), 0.0f) << x << "," << y;
        EXPECT_EQ(r.rgb.at(x, y, 0), 0.0f) << x << "," << y;
      }
    }
  }
  EXPECT_EQ(r.stats.blends, static_cast<std::uint64_t>(drawn));
}

TEST(AnalyticTest, NearPlaneCullsAtAndBeforeZPointTwo) {
  const Intrinsics camera = CentredCamera();
  for (double z : {0.1, 0.19, 0.2}) {
    const RenderResult r = RenderScene(SingleGaussian(0, 0, z, 0.001, kOpacity, kColor), camera);
    EXPECT_EQ(r.stats.visible, 0u) << z;
    EXPECT_EQ(r.alpha.at(16, 16), 0.0f) << z;
  }
  const RenderResult r = RenderScene(SingleGaussian(0, 0, 0.21, 0.001, kOpacity, kColor), camera);
  EXPECT_EQ(r.stats.visible, 1u);
  EXPECT_NEAR(r.alpha.at(16, 16), kOpacity, 1e-5);
  // A different near plane moves the cut.
  RenderOptions options;
  options.near_plane = 0.5;
  EXPECT_EQ(
      RenderScene(
          SingleGaussian(0, 0, 0.4, 0.001, kOpacity, kColor), camera, Pose::Identity(), options)
          .stats.visible,
      0u);
}

TEST(AnalyticTest, GaussiansBehindTheCameraAreNotDrawn) {
  GaussianScene scene;
  scene.sh_degree = 0;
  AddGaussian(&scene, 0, 0, -3, 0.5, 0.9, kColor);
  AddGaussian(&scene, 0.5, -0.5, -1, 2.0, 0.9, kColor);  // would project into the image
  AddGaussian(&scene, 0, 0, 0, 1.0, 0.9, kColor);        // at the camera centre
  const RenderResult r = RenderScene(scene, CentredCamera());
  EXPECT_EQ(r.stats.visible, 0u);
  for (float a : r.alpha.data) EXPECT_EQ(a, 0.0f);
}

TEST(AnalyticTest, GaussianOnATileCornerIsSymmetricAndTileIndependent) {
  // Mean at (16, 16): the corner shared by four 16x16 tiles.
  const Intrinsics camera{kFocal, kFocal, 16.0, 16.0, 32, 32};
  const GaussianScene scene = SingleGaussian(0, 0, kDepth, CentredScale(), kOpacity, kColor);
  RenderOptions options;
  const RenderResult tiled = RenderScene(scene, camera, Pose::Identity(), options);
  for (int j = 0; j < 8; ++j) {
    for (int i = 0; i < 8; ++i) {
      const float a = tiled.alpha.at(15 - i, 15 - j);
      EXPECT_EQ(a, tiled.alpha.at(16 + i, 16 + j));
      EXPECT_EQ(a, tiled.alpha.at(15 - i, 16 + j));
      EXPECT_EQ(a, tiled.alpha.at(16 + i, 15 - j));
      const double r2 = (i + 0.5) * (i + 0.5) + (j + 0.5) * (j + 0.5);
      const double expected = kOpacity * std::exp(-0.5 * r2 / kVariance);
      if (expected >= 1.01 / 255.0) {
        EXPECT_NEAR(a, expected, 1e-6 + 1e-5 * expected);
      }
    }
  }
  EXPECT_GT(tiled.stats.tile_entries, 3u);
  for (int size : {1, 5, 16, 17, 64}) {
    options.tile_width = options.tile_height = size;
    const RenderResult other = RenderScene(scene, camera, Pose::Identity(), options);
    EXPECT_TRUE(render_test::SameBits(other.rgb, tiled.rgb)) << size;
    EXPECT_TRUE(render_test::SameBits(other.alpha, tiled.alpha)) << size;
  }
}

// Layers of opacity 0.8 on one pixel: T = 0.2^k. The sixth would leave
// T = 6.4e-5 < 1e-4, so it and every later one are not blended.
TEST(AnalyticTest, StopsBeforeTransmittanceFallsBelowOneTenThousandth) {
  const Intrinsics camera{10.0, 10.0, 0.5, 0.5, 1, 1};
  for (int layers : {4, 5, 6, 9}) {
    GaussianScene scene;
    scene.sh_degree = 0;
    // Listed back to front: the renderer must sort them.
    for (int k = layers - 1; k >= 0; --k) {
      const double color[3] = {0.1 * k, 0.5, 1.0 - 0.1 * k};
      AddGaussian(&scene, 0, 0, 1.0 + k, 1e-4, 0.8, color);
    }
    const RenderResult r = RenderScene(scene, camera);
    const int blended = std::min(layers, 5);
    EXPECT_EQ(r.stats.blends, static_cast<std::uint64_t>(blended)) << layers;
    double t = 1.0, red = 0.0, depth = 0.0;
    for (int k = 0; k < blended; ++k) {
      red += 0.1 * k * 0.8 * t;
      depth += (1.0 + k) * 0.8 * t;
      t *= 0.2;
    }
    EXPECT_NEAR(r.alpha.at(0, 0), 1.0 - t, 1e-6) << layers;
    EXPECT_NEAR(r.rgb.at(0, 0, 0), red, 1e-5) << layers;
    EXPECT_NEAR(r.depth.at(0, 0), depth / (1.0 - t), 1e-5) << layers;
  }
}

TEST(AnalyticTest, AlphaBelowOneOver255IsSkipped) {
  // Opacity 0.01: the centre is drawn (alpha 0.01) but the ring where
  // 0.01 exp(power) < 1/255 is not, although it lies inside 3 sigma.
  const double variance = 4.0;
  const RenderResult r = RenderScene(
      SingleGaussian(0, 0, kDepth, std::sqrt(variance - 0.3) * kDepth / kFocal, 0.01, kColor),
      CentredCamera());
  EXPECT_NEAR(r.alpha.at(16, 16), 0.01, 1e-7);
  // 0.01 exp(-k^2/8) >= 1/255 <=> k^2 <= 7.5: k = 2 drawn, k = 3 skipped.
  EXPECT_GT(r.alpha.at(18, 16), 0.0f);
  EXPECT_EQ(r.alpha.at(19, 16), 0.0f);
  EXPECT_EQ(r.alpha.at(16, 19), 0.0f);
}

TEST(AnalyticTest, BackgroundEntersLinearlyThroughTransmittance) {
  const GaussianScene scene = render_test::RandomScene(50, 800, 1);
  const Intrinsics camera = render_test::TestCamera(40, 30, 35.0);
  RenderOptions black, coloured;
  coloured.background = {0.3f, 0.6f, 0.9f};
  const RenderResult a = RenderScene(scene, camera, Pose::Identity(), black);
  const RenderResult b = RenderScene(scene, camera, Pose::Identity(), coloured);
  EXPECT_TRUE(render_test::SameBits(a.alpha, b.alpha));
  EXPECT_TRUE(render_test::SameBits(a.depth, b.depth));
  int partly_covered = 0;
  for (int y = 0; y < 30; ++y) {
    for (int x = 0; x < 40; ++x) {
      const double t = 1.0 - a.alpha.at(x, y);
      if (t > 0.05 && t < 0.95) ++partly_covered;
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(b.rgb.at(x, y, c) - a.rgb.at(x, y, c), t * coloured.background[c], 2e-6);
      }
    }
  }
  EXPECT_GT(partly_covered, 50);
}

// The real SH basis at the unit direction (2, -1, 2) / 3, term by term:
// xx = zz = 4/9, yy = 1/9, xy = yz = -2/9, xz = 4/9.
std::vector<double> BasisAtTwoMinusOneTwo() {
  const double c1 = 0.4886025119029199;
  return {
      0.28209479177387814,
      c1 / 3.0,                                           // -c1 y
      2.0 * c1 / 3.0,                                     // c1 z
      -2.0 * c1 / 3.0,                                    // -c1 x
      1.0925484305920792 * (-2.0 / 9.0),                  // xy
      -1.0925484305920792 * (-2.0 / 9.0),                 // yz
      0.31539156525252005 * (3.0 / 9.0),                  // 2zz - xx - yy
      -1.0925484305920792 * (4.0 / 9.0),                  // xz
      0.5462742152960396 * (3.0 / 9.0),                   // xx - yy
      -0.5900435899266435 * (-1.0 / 3.0) * (11.0 / 9.0),  // y (3xx - yy)
      2.890611442640554 * (-2.0 / 9.0) * (2.0 / 3.0),     // xy z
      -0.4570457994644658 * (-1.0 / 3.0) * (11.0 / 9.0),  // y (4zz - xx - yy)
      0.3731763325901154 * (2.0 / 3.0) * (-7.0 / 9.0),    // z (2zz - 3xx - 3yy)
      -0.4570457994644658 * (2.0 / 3.0) * (11.0 / 9.0),   // x (4zz - xx - yy)
      1.445305721320277 * (2.0 / 3.0) * (3.0 / 9.0),      // z (xx - yy)
      -0.5900435899266435 * (2.0 / 3.0) * (1.0 / 9.0),    // x (xx - 3yy)
  };
}

TEST(AnalyticTest, ShColourOfEachDegreeMatchesTheBasis) {
  const Eigen::Vector3d dir = Eigen::Vector3d(2, -1, 2) / 3.0;
  const Pose pose = LookAt(Eigen::Vector3d::Zero(), dir);
  const Intrinsics camera{30.0, 30.0, 8.5, 8.5, 17, 17};
  const std::vector<double> basis = BasisAtTwoMinusOneTwo();
  for (int degree = 0; degree <= 3; ++degree) {
    const int k = (degree + 1) * (degree + 1);
    GaussianScene scene;
    scene.sh_degree = degree;
    scene.Resize(1);
    const Eigen::Vector3d p = 4.0 * dir;
    for (int a = 0; a < 3; ++a) scene.positions[a] = static_cast<float>(p[a]);
    for (int a = 0; a < 3; ++a) scene.log_scales[a] = std::log(0.02f);
    scene.rotations = {1, 0, 0, 0};
    scene.opacity_logits[0] = std::numeric_limits<float>::infinity();  // opacity 1 -> alpha 0.99
    for (int c = 0; c < 3; ++c) {
      for (int j = 0; j < k; ++j) {
        // Channel 2 is pushed negative to check the clamp at 0.
        scene.sh[c * k + j] =
            static_cast<float>(c == 2 ? (j == 0 ? -8.0 : 0.01 * j) : 0.3 - 0.07 * j + 0.1 * c);
      }
    }
    const RenderResult r = RenderScene(scene, camera, pose);
    for (int c = 0; c < 3; ++c) {
      double sum = 0.0;
      for (int j = 0; j < k; ++j) sum += basis[j] * scene.sh[c * k + j];
      const double color = std::max(0.0, sum + 0.5);
      EXPECT_NEAR(r.rgb.at(8, 8, c), 0.99 * color, 2e-6) << "degree " << degree << " c " << c;
    }
    EXPECT_EQ(r.rgb.at(8, 8, 2), 0.0f);
  }
}

TEST(AnalyticTest, OffCentrePrincipalPointMovesTheImage) {
  // u = fx x / z + cx = 50 * 0.26 + 10.5 = 23.5, v = 50 * (-0.12) + 30.5 = 24.5.
  const Intrinsics camera{50.0, 50.0, 10.5, 30.5, 40, 40};
  const RenderResult r =
      RenderScene(SingleGaussian(0.52, -0.24, 2.0, 0.03, kOpacity, kColor), camera);
  int best_x = -1, best_y = -1;
  float best = -1.0f;
  for (int y = 0; y < 40; ++y) {
    for (int x = 0; x < 40; ++x) {
      if (r.alpha.at(x, y) > best) {
        best = r.alpha.at(x, y);
        best_x = x;
        best_y = y;
      }
    }
  }
  EXPECT_EQ(best_x, 23);
  EXPECT_EQ(best_y, 24);
  EXPECT_NEAR(best, kOpacity, 1e-4);
  EXPECT_NEAR(r.alpha.at(22, 24), r.alpha.at(24, 24), 1e-5);
  EXPECT_NEAR(r.alpha.at(23, 23), r.alpha.at(23, 25), 1e-5);
}

}  // namespace
}  // namespace posecompass
