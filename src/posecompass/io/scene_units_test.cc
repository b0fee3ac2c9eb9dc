#include "posecompass/io/scene_units.h"

#include <gtest/gtest.h>

namespace posecompass {
namespace {

TEST(SceneUnits, WhichFormatsAreMetric) {
  EXPECT_TRUE(IsMetricFormat(DatasetFormat::kSevenScenes));
  EXPECT_TRUE(IsMetricFormat(DatasetFormat::kCambridge));
  EXPECT_TRUE(IsMetricFormat(DatasetFormat::kPoseCsv));
  EXPECT_FALSE(IsMetricFormat(DatasetFormat::kColmap));
  EXPECT_FALSE(IsMetricFormat(DatasetFormat::kNerf));
  EXPECT_FALSE(IsMetricFormat(DatasetFormat::kAuto));
}

TEST(SceneUnits, TheDatasetsFormatDecidesAnUnstatedScale) {
  Dataset dataset;
  for (int i = 0; i < 2; ++i) {
    Frame frame;
    frame.name = std::to_string(i);
    frame.world_from_cam.translation = Eigen::Vector3d(4.0 * (2 * i - 1), 0, 0);
    dataset.frames.push_back(frame);
  }
  dataset.format = DatasetFormat::kPoseCsv;
  EXPECT_EQ(DatasetSceneScale(dataset, {}).source, ScaleSource::kMetric);
  EXPECT_EQ(DatasetSceneScale(dataset, {}).metres_per_unit, 1.0);
  dataset.format = DatasetFormat::kNerf;
  const SceneScale assumed = DatasetSceneScale(dataset, {});
  EXPECT_EQ(assumed.source, ScaleSource::kAssumed);
  EXPECT_DOUBLE_EQ(assumed.extent, 4.0);
  EXPECT_DOUBLE_EQ(assumed.metres_per_unit, kIndoorTypicalExtentM / 4.0);
  SceneScaleOptions stated;
  stated.metres_per_unit = 0.1;
  EXPECT_EQ(DatasetSceneScale(dataset, stated).source, ScaleSource::kStated);
  EXPECT_EQ(DatasetSceneScale(dataset, stated).metres_per_unit, 0.1);
}

}  // namespace
}  // namespace posecompass
