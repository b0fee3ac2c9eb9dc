// The fast renderer against the plain double-precision reference on random scenes.
#include <gtest/gtest.h>

#include <cmath>

#include "posecompass/render/reference_renderer.h"
#include "posecompass/render/render_test_util.h"
#include "posecompass/render/renderer.h"

namespace posecompass {
namespace {

using render_test::FractionWithin;
using render_test::LookAt;
using render_test::RandomScene;
using render_test::TestCamera;

struct Agreement {
  double rgb = 0, alpha = 0, depth = 0;
};

// Fractions of values within 1/255 (colour, alpha) and of covered pixels
// (alpha > 0.5 in both) whose depth is within 0.1% .
Agreement Compare(const RenderResult& fast, const ReferenceImage& reference) {
  Agreement a;
  a.rgb = FractionWithin(fast.rgb, reference.rgb, 1.0 / 255.0);
  a.alpha = FractionWithin(fast.alpha, reference.alpha, 1.0 / 255.0);
  size_t covered = 0, close = 0;
  for (size_t i = 0; i < reference.depth.size(); ++i) {
    if (reference.alpha[i] < 0.5 || fast.alpha.data[i] < 0.5f) continue;
    ++covered;
    if (std::abs(fast.depth.data[i] - reference.depth[i]) <= 1e-3 * reference.depth[i]) ++close;
  }
  a.depth = covered > 0 ? static_cast<double>(close) / static_cast<double>(covered) : 1.0;
  return a;
}

TEST(ReferenceTest, RandomScenesOfEverySHDegreeAgree) {
  const Intrinsics camera = TestCamera(72, 54, 60.0);
  const Pose poses[] = {Pose::Identity(),
                        LookAt(Eigen::Vector3d(1.2, -0.5, -0.4), Eigen::Vector3d(0, 0, 5)),
                        LookAt(Eigen::Vector3d(-0.8, 0.6, 1.0), Eigen::Vector3d(0.3, 0, 6))};
  for (int degree = 0; degree <= 3; ++degree) {
    const GaussianScene scene = RandomScene(30 + degree, 1200, degree);
    const PreparedScene prepared(scene);
    Renderer renderer(RenderOptions{});
    for (const Pose& pose : poses) {
      const RenderResult fast = renderer.Render(prepared, pose, camera);
      const ReferenceImage reference = ReferenceRender(scene, pose, camera);
      const Agreement a = Compare(fast, reference);
      EXPECT_GE(a.rgb, 0.999) << "degree " << degree;
      EXPECT_GE(a.alpha, 0.999) << "degree " << degree;
      EXPECT_GE(a.depth, 0.999) << "degree " << degree;
      ASSERT_GT(reference.total_blends, 1000u);
      const double blend_ratio =
          static_cast<double>(fast.stats.blends) / static_cast<double>(reference.total_blends);
      EXPECT_NEAR(blend_ratio, 1.0, 1e-3) << "degree " << degree;
    }
  }
}

TEST(ReferenceTest, BackgroundAndOffCentrePrincipalPointAgree) {
  const GaussianScene scene = RandomScene(40, 1500, 2);
  const PreparedScene prepared(scene);
  Intrinsics camera = TestCamera(64, 40, 50.0);
  camera.cx = 20.3;
  camera.cy = 27.9;
  RenderOptions options;
  options.background = {0.2f, 0.9f, 0.4f};
  Renderer renderer(options);
  const Pose pose = LookAt(Eigen::Vector3d(0.4, 0.2, -0.3), Eigen::Vector3d(0, 0, 5));
  const RenderResult fast = renderer.Render(prepared, pose, camera);
  const ReferenceImage reference = ReferenceRender(scene, pose, camera, {0.2, 0.9, 0.4});
  const Agreement a = Compare(fast, reference);
  EXPECT_GE(a.rgb, 0.999);
  EXPECT_GE(a.alpha, 0.999);
  EXPECT_GE(a.depth, 0.999);
}

TEST(ReferenceTest, LargeGaussiansNearTheCameraAgree) {
  // Big, close Gaussians: wide bounding boxes, clamped Jacobians at the image
  // border, early saturation.
  GaussianScene scene = RandomScene(41, 300, 1);
  for (size_t i = 0; i < scene.size(); ++i) {
    scene.positions[3 * i + 2] = 0.3f + 0.02f * static_cast<float>(i % 50);
    for (int a = 0; a < 3; ++a) scene.log_scales[3 * i + a] += 1.5f;
  }
  const PreparedScene prepared(scene);
  const Intrinsics camera = TestCamera(48, 36, 40.0);
  Renderer renderer(RenderOptions{});
  const RenderResult fast = renderer.Render(prepared, Pose::Identity(), camera);
  const ReferenceImage reference = ReferenceRender(scene, Pose::Identity(), camera);
  const Agreement a = Compare(fast, reference);
  EXPECT_GE(a.rgb, 0.999);
  EXPECT_GE(a.alpha, 0.999);
}

}  // namespace
}  // namespace posecompass
