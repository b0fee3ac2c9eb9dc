// Scene descriptions and their splats: patch Gaussians on the plane with the
// texture's colours, the rooms' extents, textures, determinism in the seed.
#include "posecompass/synth/synthetic_scene.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "posecompass/synth/gaussian_access.h"
#include "posecompass/synth/gaussian_patches.h"
#include "posecompass/synth/rooms.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

using Eigen::Vector3d;
using Eigen::Vector3f;

using synth_internal::kShC0;

Vector3f ColourOf(const GaussianScene& splat, size_t i) {
  const size_t k = static_cast<size_t>(splat.sh_coefficients());
  Vector3f rgb;
  for (int c = 0; c < 3; ++c) {
    rgb[c] = static_cast<float>(splat.sh[(i * 3 + static_cast<size_t>(c)) * k] * kShC0 + 0.5);
  }
  return rgb;
}

Vector3d PositionOf(const GaussianScene& splat, size_t i) {
  return Vector3d(splat.positions[3 * i], splat.positions[3 * i + 1], splat.positions[3 * i + 2]);
}

// A 0.8 x 0.5 m patch turned away from every axis, coloured by (u, v).
TexturedPatch TiltedPatch() {
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(0.7, Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  TexturedPatch patch;
  patch.origin = Vector3d(0.3, -0.2, 1.0);
  patch.u_axis = turn * Vector3d::UnitX();
  patch.v_axis = turn * Vector3d::UnitY();
  patch.width = 0.8;
  patch.height = 0.5;
  patch.texture = [](const SurfacePoint& point) {
    return Vector3d(0.2 + 0.5 * point.u, 0.3 + 0.8 * point.v, 0.6);
  };
  return patch;
}

TEST(PatchGaussians, LieOnThePlaneWithTheTexturesColours) {
  const TexturedPatch patch = TiltedPatch();
  SplatOptions options;
  options.spacing = 0.02;
  GaussianScene splat;
  AddPatchGaussians(patch, options, &splat);
  ASSERT_EQ(splat.size(), 40u * 25u);
  const Vector3d normal = patch.Normal();
  for (size_t i = 0; i < splat.size(); ++i) {
    const Vector3d offset = PositionOf(splat, i) - patch.origin;
    EXPECT_NEAR(offset.dot(normal), 0.0, 1e-6);
    const double u = offset.dot(patch.u_axis);
    const double v = offset.dot(patch.v_axis);
    // On the grid of cell centres, inside the patch.
    EXPECT_NEAR(std::fmod(u / 0.02, 1.0), 0.5, 1e-4);
    EXPECT_NEAR(std::fmod(v / 0.02, 1.0), 0.5, 1e-4);
    EXPECT_GT(u, 0.0);
    EXPECT_LT(u, patch.width);
    EXPECT_LT(v, patch.height);
    const Vector3f colour = ColourOf(splat, i);
    EXPECT_NEAR(colour.x(), 0.2 + 0.5 * u, 1e-5);
    EXPECT_NEAR(colour.y(), 0.3 + 0.8 * v, 1e-5);
    EXPECT_NEAR(colour.z(), 0.6, 1e-6);
    // Flat: the short axis along the normal, the long ones in the plane.
    const Eigen::Quaterniond q(splat.rotations[4 * i],
                               splat.rotations[4 * i + 1],
                               splat.rotations[4 * i + 2],
                               splat.rotations[4 * i + 3]);
    EXPECT_NEAR(std::abs((q.normalized() * Vector3d::UnitZ()).dot(normal)), 1.0, 1e-6);
    EXPECT_NEAR(std::exp(splat.log_scales[3 * i]), 0.6 * 0.02, 1e-8);
    EXPECT_NEAR(std::exp(splat.log_scales[3 * i + 2]), 0.1 * 0.02, 1e-8);
    EXPECT_NEAR(1.0 / (1.0 + std::exp(-splat.opacity_logits[i])), 0.95, 1e-6);
  }
}

TEST(PatchGaussians, HigherDegreeScenesGetZeroRestCoefficients) {
  GaussianScene splat;
  splat.sh_degree = 2;
  AddPatchGaussians(TiltedPatch(), SplatOptions{0.1, 0.5, 0.2}, &splat);
  ASSERT_EQ(splat.size(), 8u * 5u);
  for (size_t i = 0; i < splat.size(); ++i) {
    for (size_t c = 0; c < 3; ++c) {
      for (size_t k = 1; k < 9; ++k) EXPECT_EQ(splat.sh[(i * 3 + c) * 9 + k], 0.0f);
    }
  }
  EXPECT_NEAR(ColourOf(splat, 0).z(), 0.6, 1e-6);
}

TEST(PatchGaussians, OptionsAreChecked) {
  GaussianScene splat;
  EXPECT_THROW(AddPatchGaussians(TiltedPatch(), SplatOptions{0.0, 0.9, 0.1}, &splat), InputError);
  EXPECT_THROW(AddPatchGaussians(TiltedPatch(), SplatOptions{0.1, 1.0, 0.1}, &splat), InputError);
  EXPECT_THROW(AddPatchGaussians(TiltedPatch(), SplatOptions{0.1, 0.9, -1}, &splat), InputError);
  EXPECT_EQ(splat.size(), 0u);
}

TEST(SyntheticScene, RoomsHaveTheirDocumentedExtents) {
  const Box3d demo = Bounds(DemoRoom(0));
  EXPECT_EQ(demo.min, Vector3d(-3, -3, 0));
  EXPECT_EQ(demo.max, Vector3d(3, 3, 2.8));
  EXPECT_EQ(DemoRoom(0).patches.size(), 6u + 3u * 5u);
  const Box3d noise = Bounds(NoiseRoom(0));
  EXPECT_EQ(noise.min, Vector3d(-2.5, -2.5, 0));
  EXPECT_EQ(noise.max, Vector3d(2.5, 2.5, 3));
  const Box3d toy = Bounds(ColourCodedRoom());
  EXPECT_EQ(toy.min, Vector3d(-4, -3, -4));
  EXPECT_EQ(toy.max, Vector3d(4, 3, 4));
  for (const TexturedPatch& patch : DemoRoom(0).patches) {
    EXPECT_NEAR(patch.Normal().norm(), 1.0, 1e-15);
    EXPECT_EQ(patch.u_axis.dot(patch.v_axis), 0.0);
  }
}

TEST(SyntheticScene, AShellIsClosedAndABoxStandsOnItsCorner) {
  SyntheticScene scene;
  AddRoomShell(Box3d{{-1, -2, 0}, {3, 2, 2.5}}, {}, &scene);
  ASSERT_EQ(scene.patches.size(), 6u);
  double area = 0;
  for (const TexturedPatch& patch : scene.patches) area += patch.width * patch.height;
  EXPECT_DOUBLE_EQ(area, 2 * (4 * 4 + 4 * 2.5 + 4 * 2.5));
  SyntheticScene box;
  AddBox({0.5, 0.5, 0}, {0.2, 0.3, 0.4}, UniformTexture({1, 0, 0}), &box);
  ASSERT_EQ(box.patches.size(), 5u);  // open at the bottom
  EXPECT_EQ(Bounds(box).min, Vector3d(0.5, 0.5, 0));
  EXPECT_TRUE(Bounds(box).max.isApprox(Vector3d(0.7, 0.8, 0.4)));
  EXPECT_EQ(box.patches[4].origin.z(), 0.4);  // the lid
}

TEST(SyntheticScene, SplatsAreDeterministicInTheSeed) {
  SplatOptions options;
  options.spacing = 0.1;
  const GaussianScene a = MakeGaussians(DemoRoom(3), options);
  const GaussianScene b = MakeGaussians(DemoRoom(3), options);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.sh, b.sh);
  const GaussianScene other = MakeGaussians(DemoRoom(4), options);
  EXPECT_EQ(other.positions, a.positions);  // the seed picks the noise, not the layout
  EXPECT_NE(other.sh, a.sh);
  EXPECT_NE(MakeGaussians(NoiseRoom(1), options).sh, MakeGaussians(NoiseRoom(2), options).sh);
}

TEST(Textures, PatternsAndNoise) {
  const Texture tiles = TileTexture({0.8f, 0.8f, 0.8f}, {0.2f, 0.3f, 0.4f}, 0.5);
  EXPECT_EQ(tiles({0.25, 0.25, {}}), Vector3f(0.8f, 0.8f, 0.8f).cast<double>());
  EXPECT_EQ(tiles({0.75, 0.25, {}}), Vector3f(0.2f, 0.3f, 0.4f).cast<double>());
  EXPECT_EQ(tiles({0.51, 0.25, {}}), (0.35f * Vector3f(0.8f, 0.8f, 0.8f)).cast<double>());  // grout
  const Texture stripes = StripeTexture({1, 1, 1}, {0, 0, 0}, 0.2);
  EXPECT_EQ(stripes({0.05, 7.0, {}}), Vector3d(1, 1, 1));
  EXPECT_EQ(stripes({0.15, -3.0, {}}), Vector3d(0, 0, 0));
  const Texture noise = NoiseTexture({0.6f, 0.6f, 0.6f}, 0.3, 5);
  double low = 1, high = 0;
  for (int i = 0; i < 400; ++i) {
    const Vector3d colour = noise({0.037 * i, 0.011 * i, {}});
    EXPECT_EQ(colour, NoiseTexture({0.6f, 0.6f, 0.6f}, 0.3, 5)({0.037 * i, 0.011 * i, {}}));
    EXPECT_EQ(colour.x(), colour.z());  // a grey base stays grey
    low = std::min(low, colour.x());
    high = std::max(high, colour.x());
  }
  EXPECT_GE(low, 0.35 * 0.6 - 1e-6);
  EXPECT_LE(high, 1.0);
  EXPECT_GT(high - low, 0.1);  // it varies
  EXPECT_NE(noise({0.4, 0.4, {}}), NoiseTexture({0.6f, 0.6f, 0.6f}, 0.3, 6)({0.4, 0.4, {}}));
  for (int i = 0; i < 50; ++i) {
    const double value = ValueNoise(0.31 * i - 4, 0.17 * i, 9);
    EXPECT_GE(value, 0.0);
    EXPECT_LT(value, 1.0);
  }
}

}  // namespace
}  // namespace posecompass
