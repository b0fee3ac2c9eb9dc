#include "posecompass/image/undistort.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "posecompass/geometry/camera.h"

namespace posecompass {
namespace {

// A smooth analytic scene seen through a pinhole: its value at the normalised
// coordinates (x, y), per channel.
double Pattern(double x, double y, int c) {
  return 0.5 + 0.3 * std::sin(4.0 * x + c) * std::cos(3.0 * y) + 0.1 * x * y;
}

Intrinsics TestCamera() { return Intrinsics{150.0, 140.0, 81.0, 59.5, 160, 120}; }

// The undistorted normalised point whose distortion is `bent`, by Newton's
// method on the forward model (numerical Jacobian): the test's own inverse.
Eigen::Vector2d Undistort(const Distortion& distortion, const Eigen::Vector2d& bent) {
  Eigen::Vector2d p = bent;
  for (int iteration = 0; iteration < 30; ++iteration) {
    const Eigen::Vector2d residual = distortion.Distort(p) - bent;
    if (residual.norm() < 1e-14) break;
    constexpr double kStep = 1e-7;
    Eigen::Matrix2d jacobian;
    jacobian.col(0) =
        (distortion.Distort(p + Eigen::Vector2d(kStep, 0)) - distortion.Distort(p)) / kStep;
    jacobian.col(1) =
        (distortion.Distort(p + Eigen::Vector2d(0, kStep)) - distortion.Distort(p)) / kStep;
    p -= jacobian.inverse() * residual;
  }
  return p;
}

// The image of the pattern through `camera` and `distortion` (zero: the
// pinhole image): each pixel centre samples the pattern at its undistorted point.
Image RenderPattern(const Intrinsics& camera, const Distortion& distortion) {
  Image image(camera.width, camera.height, 3);
  for (int j = 0; j < camera.height; ++j) {
    for (int i = 0; i < camera.width; ++i) {
      const Eigen::Vector2d bent((i + 0.5 - camera.cx) / camera.fx,
                                 (j + 0.5 - camera.cy) / camera.fy);
      const Eigen::Vector2d p = distortion.IsZero() ? bent : Undistort(distortion, bent);
      EXPECT_LT((distortion.Distort(p) - bent).norm(), 1e-10);
      for (int c = 0; c < 3; ++c) image.at(i, j, c) = static_cast<float>(Pattern(p.x(), p.y(), c));
    }
  }
  return image;
}

// Largest |a - b| over the pixels at least `margin` pixels from every border.
double MaxInteriorError(const Image& a, const Image& b, int margin) {
  double max_error = 0.0;
  for (int j = margin; j < a.height - margin; ++j) {
    for (int i = margin; i < a.width - margin; ++i) {
      for (int c = 0; c < a.channels; ++c) {
        max_error = std::max(max_error, std::abs(double{a.at(i, j, c)} - b.at(i, j, c)));
      }
    }
  }
  return max_error;
}

TEST(UndistortImage, RecoversThePinholeImageOfAnAnalyticScene) {
  const Intrinsics camera = TestCamera();
  // Barrel distortion of a typical phone or action camera, with some tangential part.
  const Distortion distortion{-0.25, 0.08, 0.002, -0.0015, -0.01};
  const Image pinhole = RenderPattern(camera, Distortion{});
  const Image distorted = RenderPattern(camera, distortion);
  const Image undistorted = UndistortImage(distorted, camera, distortion);
  ASSERT_EQ(undistorted.width, camera.width);
  ASSERT_EQ(undistorted.height, camera.height);
  ASSERT_EQ(undistorted.channels, 3);
  // The distortion moves pixels by several pixels: the input alone is 10x the tolerance off.
  EXPECT_GT(MaxInteriorError(distorted, pinhole, 10), 0.02);
  // Bilinear sampling of a pattern that changes by under 0.02 a pixel: within 2e-3.
  EXPECT_LT(MaxInteriorError(undistorted, pinhole, 10), 2e-3);
}

TEST(UndistortImage, PointsOutsideTheDistortedImageAreBlack) {
  const Intrinsics camera = TestCamera();
  const Distortion pincushion{0.6, 0.0, 0.0, 0.0, 0.0};  // corners map far outside
  const Image undistorted = UndistortImage(Image(160, 120, 3, 1.0f), camera, pincushion);
  EXPECT_EQ(undistorted.at(0, 0, 0), 0.0f);
  EXPECT_EQ(undistorted.at(159, 119, 2), 0.0f);
  EXPECT_FLOAT_EQ(undistorted.at(80, 60, 1), 1.0f);
}

TEST(UndistortImage, ZeroDistortionIsTheIdentity) {
  const Intrinsics camera = TestCamera();
  const Image image = RenderPattern(camera, Distortion{});
  const Image same = UndistortImage(image, camera, Distortion{});
  EXPECT_EQ(same.width, image.width);
  EXPECT_EQ(same.channels, image.channels);
  EXPECT_EQ(same.data, image.data);  // bit for bit
}

TEST(Distortion, ForwardModelMatchesOpenCvFormula) {
  const Distortion d{0.1, -0.05, 0.01, 0.02, 0.003};
  const double x = 0.3;
  const double y = -0.2;
  const double r2 = x * x + y * y;
  const double radial = 1 + d.k1 * r2 + d.k2 * r2 * r2 + d.k3 * r2 * r2 * r2;
  const Eigen::Vector2d bent = d.Distort({x, y});
  EXPECT_NEAR(bent.x(), x * radial + 2 * d.p1 * x * y + d.p2 * (r2 + 2 * x * x), 1e-15);
  EXPECT_NEAR(bent.y(), y * radial + d.p1 * (r2 + 2 * y * y) + 2 * d.p2 * x * y, 1e-15);
  EXPECT_TRUE(Distortion{}.IsZero());
  EXPECT_FALSE(d.IsZero());
}

}  // namespace
}  // namespace posecompass
