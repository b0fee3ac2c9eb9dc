#include "posecompass/geometry/scene_scale.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

std::vector<Pose> Centres(const std::vector<Eigen::Vector3d>& centres) {
  std::vector<Pose> poses;
  for (const Eigen::Vector3d& centre : centres) {
    Pose pose;
    pose.translation = centre;
    poses.push_back(pose);
  }
  return poses;
}

TEST(TrajectoryExtent, IsTheRmsDistanceFromTheMean) {
  // Centres at +/-1 on x: every one 1 from the mean.
  EXPECT_DOUBLE_EQ(TrajectoryExtent(Centres({{-1, 5, 2}, {1, 5, 2}})), 1.0);
  // (0,0,0), (3,0,0), (0,4,0), (3,4,0): each sqrt(1.5^2 + 2^2) = 2.5 from the mean.
  EXPECT_DOUBLE_EQ(TrajectoryExtent(Centres({{0, 0, 0}, {3, 0, 0}, {0, 4, 0}, {3, 4, 0}})), 2.5);
  EXPECT_EQ(TrajectoryExtent(Centres({{1, 2, 3}})), 0.0);
  EXPECT_EQ(TrajectoryExtent({}), 0.0);
}

TEST(TrajectoryExtent, ScalesWithThePoses) {
  const auto poses = Centres({{0.1, 0.2, 0.3}, {1.7, -0.4, 0.9}, {0.5, 2.5, -1.0}});
  std::vector<Pose> doubled = poses;
  for (Pose& pose : doubled) pose.translation *= 2.0;
  EXPECT_NEAR(TrajectoryExtent(doubled), 2.0 * TrajectoryExtent(poses), 1e-12);
}

TEST(MakeSceneScale, MetricDataIsOneMetrePerUnit) {
  const auto poses = Centres({{-1, 0, 0}, {1, 0, 0}});
  const SceneScale scale = MakeSceneScale(poses, true, {});
  EXPECT_EQ(scale.metres_per_unit, 1.0);
  EXPECT_EQ(scale.source, ScaleSource::kMetric);
  EXPECT_TRUE(scale.Known());
  EXPECT_EQ(scale.extent, 1.0);
  EXPECT_TRUE(scale.Warning().empty());
  // Converting a metric setting and back is exact.
  for (double metres : {0.02, 0.2, 1.5, 0.3, 1e-7}) {
    EXPECT_EQ(scale.ToUnits(metres), metres);
    EXPECT_EQ(scale.ToMetres(metres), metres);
  }
}

TEST(MakeSceneScale, AStatedScaleAppliesToAnyDataset) {
  const auto poses = Centres({{-1, 0, 0}, {1, 0, 0}});
  SceneScaleOptions options;
  options.metres_per_unit = 0.5;
  for (const bool metric : {true, false}) {
    const SceneScale scale = MakeSceneScale(poses, metric, options);
    EXPECT_EQ(scale.metres_per_unit, 0.5);
    EXPECT_EQ(scale.source, ScaleSource::kStated);
    EXPECT_TRUE(scale.Known());
    EXPECT_DOUBLE_EQ(scale.ToUnits(0.2), 0.4);
    EXPECT_DOUBLE_EQ(scale.ToMetres(0.4), 0.2);
  }
}

TEST(MakeSceneScale, TheUnstatedRuleTakesTheTypicalExtent) {
  // Extent 4 units: indoor assumes it is kIndoorTypicalExtentM metres.
  const auto poses = Centres({{-4, 0, 0}, {4, 0, 0}});
  SceneScaleOptions options;
  const SceneScale indoor = MakeSceneScale(poses, false, options);
  EXPECT_EQ(indoor.source, ScaleSource::kAssumed);
  EXPECT_FALSE(indoor.Known());
  EXPECT_DOUBLE_EQ(indoor.metres_per_unit, kIndoorTypicalExtentM / 4.0);
  EXPECT_DOUBLE_EQ(indoor.ToMetres(indoor.extent), kIndoorTypicalExtentM);
  EXPECT_DOUBLE_EQ(indoor.Fraction(1.0), 0.25);
  EXPECT_NE(indoor.Warning().find("--metres-per-unit"), std::string::npos);
  EXPECT_NE(indoor.Warning().find("scene units"), std::string::npos);
  options.typical_extent_m = kOutdoorTypicalExtentM;
  EXPECT_DOUBLE_EQ(MakeSceneScale(poses, false, options).metres_per_unit,
                   kOutdoorTypicalExtentM / 4.0);
}

TEST(MakeSceneScale, BadStatedScalesNameTheFlag) {
  const auto poses = Centres({{-1, 0, 0}, {1, 0, 0}});
  for (const double bad : {0.0,
                           -1.0,
                           std::numeric_limits<double>::quiet_NaN(),
                           std::numeric_limits<double>::infinity()}) {
    SceneScaleOptions options;
    options.metres_per_unit = bad;
    try {
      MakeSceneScale(poses, true, options);
      ADD_FAILURE() << "accepted " << bad;
    } catch (const InputError& error) {
      EXPECT_NE(std::string(error.what()).find("--metres-per-unit"), std::string::npos)
          << error.what();
    }
  }
}

TEST(MakeSceneScale, NoExtentToAssumeFromSuggestsTheFlag) {
  const auto still = Centres({{1, 1, 1}, {1, 1, 1}});
  try {
    MakeSceneScale(still, false, {});
    ADD_FAILURE() << "assumed a scale from one centre";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("--metres-per-unit"), std::string::npos);
  }
  // Metric data needs no extent.
  EXPECT_EQ(MakeSceneScale(still, true, {}).metres_per_unit, 1.0);
}

}  // namespace
}  // namespace posecompass
