#include "posecompass/pipeline/demo_scene.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <limits>

#include "posecompass/image/image_io.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/pipeline/run_config.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

DemoSceneOptions SmallOptions() {
  DemoSceneOptions options;
  options.train_frames = 24;
  options.test_frames = 8;
  options.width = 64;
  options.height = 48;
  options.spacing = 0.12;
  return options;
}

TEST(DemoSceneTest, DeterministicInTheSeed) {
  const DemoScene a = BuildDemoScene(SmallOptions());
  const DemoScene b = BuildDemoScene(SmallOptions());
  EXPECT_EQ(EncodePly(a.ground_truth), EncodePly(b.ground_truth));
  EXPECT_GT(a.ground_truth.size(), 5000u);
  DemoSceneOptions other = SmallOptions();
  other.seed = 3;
  EXPECT_NE(EncodePly(BuildDemoScene(other).ground_truth), EncodePly(a.ground_truth));
}

TEST(DemoSceneTest, TestPathIsNearButNotOnTheTrainingPath) {
  const DemoScene demo = BuildDemoScene(SmallOptions());
  ASSERT_EQ(demo.train.size(), 24u);
  ASSERT_EQ(demo.test.size(), 8u);
  for (const Pose& test : demo.test) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const Pose& train : demo.train) {
      nearest = std::min(nearest, (test.translation - train.translation).norm());
    }
    EXPECT_GT(nearest, 0.03);
    EXPECT_LT(nearest, 0.8);
  }
}

TEST(DemoSceneTest, WritesASevenScenesDatasetAndAConfigThatReconstructs) {
  const TempFolder folder("demo_scene");
  const DemoSceneOptions options = SmallOptions();
  const DemoSceneFiles files = WriteDemoScene(folder.path(), BuildDemoScene(options), options);
  const Dataset train = ReadDataset(files.dataset);
  DatasetOptions test_split;
  test_split.split = Split::kTest;
  EXPECT_EQ(train.frames.size(), 24u);
  EXPECT_EQ(ReadDataset(files.dataset, test_split).frames.size(), 8u);
  const Image frame = ReadPng(files.dataset / train.frames[0].name);
  EXPECT_EQ(frame.width, 64);
  EXPECT_GT(ReadScene(files.ground_truth).size(), 0u);
  EXPECT_EQ(ReadCamera(files.camera).width, 64);
  EXPECT_EQ(ReadPoseTable(files.train_predictions).names[3], train.frames[3].name);
  const RunConfig config = DemoRunConfig(files, folder / "work", 5);
  EXPECT_EQ(config.select.k, 5);
  EXPECT_TRUE(config.reconstruct.enabled);
  EXPECT_TRUE(config.splat.empty());
  EXPECT_NO_THROW(config.WithReconstruction().Check());
}

}  // namespace
}  // namespace posecompass
