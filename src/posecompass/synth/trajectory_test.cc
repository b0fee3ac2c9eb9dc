#include "posecompass/synth/trajectory.h"

#include <gtest/gtest.h>

namespace posecompass {
namespace {

TEST(Trajectory, SmoothUprightAndVaried) {
  TrajectoryOptions options;
  options.frames = 2000;
  options.seed = 3;
  const auto poses = GenerateHandheldTrajectory(options);
  ASSERT_EQ(poses.size(), 2000u);
  double max_step = 0.0;
  double max_turn = 0.0;
  double max_angle_from_first = 0.0;
  for (size_t i = 0; i < poses.size(); ++i) {
    // Upright: image-down has a downward world component (world z up).
    EXPECT_LT((poses[i].rotation * Eigen::Vector3d::UnitY()).z(), -0.5);
    EXPECT_NEAR(poses[i].rotation.norm(), 1.0, 1e-12);
    max_angle_from_first =
        std::max(max_angle_from_first, GeodesicAngle(poses[i].rotation, poses[0].rotation));
    if (i == 0) continue;
    max_step = std::max(max_step, (poses[i].translation - poses[i - 1].translation).norm());
    max_turn = std::max(max_turn, GeodesicAngle(poses[i].rotation, poses[i - 1].rotation));
  }
  EXPECT_LT(max_step, 0.05);                  // hand-held: centimetres per frame
  EXPECT_LT(max_turn, 3.0 * M_PI / 180);      // a few degrees per frame at most
  EXPECT_GT(max_angle_from_first, M_PI / 2);  // the orientation varies a lot overall
  EXPECT_EQ(GenerateHandheldTrajectory(options)[17].translation, poses[17].translation);
}

TEST(Trajectory, PredictionsHaveBoundedVaryingError) {
  TrajectoryOptions options;
  options.frames = 500;
  const auto poses = GenerateHandheldTrajectory(options);
  const auto predictions = SimulatePredictions(poses, 0.05, 0.5, 10.0, 9);
  double smallest = 1e9;
  double largest = 0.0;
  for (size_t i = 0; i < poses.size(); ++i) {
    const double error = (predictions[i].translation - poses[i].translation).norm();
    smallest = std::min(smallest, error);
    largest = std::max(largest, error);
    EXPECT_LE(error, 0.5 * 1.5 + 1e-12);
  }
  EXPECT_LT(smallest, 0.1);
  EXPECT_GT(largest, 0.3);
}

}  // namespace
}  // namespace posecompass
