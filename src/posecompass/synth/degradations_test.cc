// The reconstruction damages do what they say, only where they are asked to,
// deterministically; and view coverage counts the views that see a point.
#include "posecompass/synth/degradations.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "posecompass/synth/gaussian_access.h"
#include "posecompass/synth/gaussian_patches.h"

namespace posecompass {
namespace {

using Eigen::Vector3d;
using Eigen::Vector3f;

using synth_internal::kShC0;

// A 2 x 1 m noise-textured wall in the plane z = 2, 1 cm spacing; the damage
// goes to its right half.
GaussianScene Wall() {
  TexturedPatch wall;
  wall.origin = Vector3d(-1, -0.5, 2);
  wall.width = 2;
  wall.height = 1;
  wall.texture = NoiseTexture({0.9f, 0.7f, 0.5f}, 0.05, 3);
  SplatOptions options;
  options.spacing = 0.01;
  GaussianScene splat;
  AddPatchGaussians(wall, options, &splat);
  return splat;
}

bool RightHalf(const Vector3f& p) { return p.x() > 0.0f; }

double Opacity(const GaussianScene& splat, size_t i) {
  return 1.0 / (1.0 + std::exp(-static_cast<double>(splat.opacity_logits[i])));
}

float Red(const GaussianScene& splat, size_t i) {
  return static_cast<float>(splat.sh[3 * i] * kShC0 + 0.5);
}

// Mean and standard deviation of the red channel over the right or left half.
std::pair<double, double> RedStatistics(const GaussianScene& splat, bool right) {
  double sum = 0, sum2 = 0;
  int n = 0;
  for (size_t i = 0; i < splat.size(); ++i) {
    if ((splat.positions[3 * i] > 0.0f) != right) continue;
    sum += Red(splat, i);
    sum2 += Red(splat, i) * Red(splat, i);
    ++n;
  }
  const double mean = sum / n;
  return {mean, std::sqrt(std::max(0.0, sum2 / n - mean * mean))};
}

TEST(Degradations, HolesRemoveGaussiansOnlyInTheRegionKeepingTheOrder) {
  const GaussianScene wall = Wall();
  GaussianScene holed = wall;
  PunchHoles(RightHalf, 0.35, 0.1, 7, &holed);
  size_t left = 0, right = 0, right_kept = 0;
  for (size_t i = 0; i < wall.size(); ++i) (wall.positions[3 * i] > 0 ? right : left)++;
  // The kept Gaussians are a subsequence of the original ones.
  size_t j = 0;
  for (size_t i = 0; i < holed.size(); ++i) {
    const auto same = [&](size_t k) {
      return std::equal(
          &wall.positions[3 * k], &wall.positions[3 * k + 3], &holed.positions[3 * i]);
    };
    while (j < wall.size() && !same(j)) ++j;
    ASSERT_LT(j, wall.size());
    EXPECT_EQ(wall.sh[3 * j], holed.sh[3 * i]);
    right_kept += holed.positions[3 * i] > 0;
  }
  EXPECT_EQ(holed.size() - right_kept, left);  // the left half is whole
  const double removed = 1.0 - static_cast<double>(right_kept) / static_cast<double>(right);
  EXPECT_GT(removed, 0.05);
  EXPECT_LT(removed, 0.8);
  GaussianScene again = wall;
  PunchHoles(RightHalf, 0.35, 0.1, 7, &again);
  EXPECT_EQ(again.positions, holed.positions);
  GaussianScene other = wall;
  PunchHoles(RightHalf, 0.35, 0.1, 8, &other);
  EXPECT_NE(other.positions, holed.positions);
  GaussianScene none = wall;
  PunchHoles(RightHalf, 0.0, 0.1, 7, &none);
  EXPECT_EQ(none.size(), wall.size());
}

TEST(Degradations, FadeScalesTheOpacityInTheRegion) {
  const GaussianScene wall = Wall();
  GaussianScene faded = wall;
  FadeOpacity(RightHalf, 0.3, &faded);
  ASSERT_EQ(faded.size(), wall.size());
  for (size_t i = 0; i < wall.size(); ++i) {
    if (wall.positions[3 * i] > 0) {
      EXPECT_NEAR(Opacity(faded, i), 0.3 * 0.95, 1e-6);
    } else {
      EXPECT_EQ(faded.opacity_logits[i], wall.opacity_logits[i]);
    }
  }
}

TEST(Degradations, BlurSmoothsColoursAndWidensTheGaussiansInTheRegion) {
  const GaussianScene wall = Wall();
  GaussianScene blurred = wall;
  BlurGaussians(RightHalf, 2.0, 0.1, &blurred);
  ASSERT_EQ(blurred.size(), wall.size());
  const auto [mean_before, std_before] = RedStatistics(wall, true);
  const auto [mean_after, std_after] = RedStatistics(blurred, true);
  EXPECT_LT(std_after, 0.5 * std_before);  // features of 5 cm under a 10 cm blur
  EXPECT_NEAR(mean_after, mean_before, 0.02);
  for (size_t i = 0; i < wall.size(); ++i) {
    if (wall.positions[3 * i] > 0) {
      EXPECT_NEAR(blurred.log_scales[3 * i], wall.log_scales[3 * i] + std::log(2.0), 1e-6);
      EXPECT_NEAR(blurred.log_scales[3 * i + 1], wall.log_scales[3 * i + 1] + std::log(2.0), 1e-6);
      EXPECT_EQ(blurred.log_scales[3 * i + 2], wall.log_scales[3 * i + 2]);
    } else {
      EXPECT_EQ(blurred.sh[3 * i], wall.sh[3 * i]);
      EXPECT_EQ(blurred.log_scales[3 * i], wall.log_scales[3 * i]);
    }
  }
}

TEST(Degradations, FloatersFillTheBoxDeterministically) {
  const GaussianScene wall = Wall();
  const Box3d box{{-0.5, -0.4, 0.5}, {0.5, 0.4, 1.5}};
  GaussianScene a = wall;
  AddFloaters(box, 200, 0.05, 4, &a);
  ASSERT_EQ(a.size(), wall.size() + 200);
  EXPECT_TRUE(std::equal(wall.positions.begin(), wall.positions.end(), a.positions.begin()));
  for (size_t i = wall.size(); i < a.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_GE(a.positions[3 * i + k], box.min[k] - 1e-6);
      EXPECT_LE(a.positions[3 * i + k], box.max[k] + 1e-6);
      EXPECT_GE(std::exp(a.log_scales[3 * i + k]), 0.025 - 1e-7);
      EXPECT_LT(std::exp(a.log_scales[3 * i + k]), 0.075 + 1e-7);
    }
    EXPECT_GE(Opacity(a, i), 0.4 - 1e-6);
    EXPECT_LT(Opacity(a, i), 0.8 + 1e-6);
  }
  GaussianScene b = wall;
  AddFloaters(box, 200, 0.05, 4, &b);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.sh, b.sh);
  GaussianScene c = wall;
  AddFloaters(box, 200, 0.05, 5, &c);
  EXPECT_NE(a.positions, c.positions);
}

TEST(ViewCoverage, CountsTheViewsWhoseImageHoldsThePoint) {
  const Intrinsics camera{50, 50, 32, 24, 64, 48};
  std::vector<Pose> views(6);                  // looking along +z from the origin
  for (size_t i = 3; i < views.size(); ++i) {  // half of them turned away
    views[i].rotation = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Vector3d::UnitY()));
  }
  const ViewCoverage coverage(views, camera);
  EXPECT_DOUBLE_EQ(coverage(Vector3f(0.1f, 0.0f, 2.0f)), 0.5);
  EXPECT_DOUBLE_EQ(coverage(Vector3f(0.1f, 0.0f, -2.0f)), 0.5);
  EXPECT_DOUBLE_EQ(coverage(Vector3f(5.0f, 0.0f, 2.0f)), 0.0);  // outside both images
  EXPECT_DOUBLE_EQ(coverage(Vector3f(0.0f, 0.0f, 0.1f)), 0.0);  // before the near plane
  const ViewCoverage forward(std::vector<Pose>(500), camera);   // strided to 125 views
  EXPECT_DOUBLE_EQ(forward(Vector3f(0.0f, 0.0f, 1.0f)), 1.0);
}

}  // namespace
}  // namespace posecompass
