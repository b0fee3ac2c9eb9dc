// The run pipeline on a COLMAP model (arbitrary units, DESIGN §3 "Units"):
// with metres_per_unit its figures are metres, as for the same scene in a
// metric pose CSV; without it the scale is assumed and eval.json,
// coverage.json and results.json give scene units under names that say so.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "posecompass/io/colmap_test_util.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/pipeline/run_pipeline.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

class RunUnitsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // 32 frames on a line, in units of 0.5 m; every 8th is a test frame.
    std::vector<testing::ColmapImageRecord> images;
    for (int i = 0; i < 32; ++i) {
      Pose world_from_cam;
      world_from_cam.translation = Eigen::Vector3d(0.1 * i, 0.02 * (i % 3), 0.0);
      world_from_cam.rotation = Eigen::AngleAxisd(0.03 * (i % 4), Eigen::Vector3d::UnitY());
      images.push_back(testing::ColmapImageAt(
          static_cast<std::uint32_t>(i + 1), world_from_cam, fmt::format("f{:02d}.png", i)));
    }
    fs::create_directories(model_);
    WriteFileAtomic(model_ / "images.txt", testing::ColmapImagesText(images));
    WriteFileAtomic(model_ / "cameras.txt", "1 PINHOLE 320 240 300 300 160 120\n");
    // Test predictions 0.04 units (2 cm at 0.5 m per unit) off.
    DatasetOptions test_split;
    test_split.split = Split::kTest;
    PoseTable predicted;
    for (const Frame& frame : ReadDataset(model_, test_split).frames) {
      Pose pose = frame.world_from_cam;
      pose.translation.z() += 0.04;
      predicted.Add(frame.name, pose);
    }
    WritePoseTable(root_.path() / "pred.csv", predicted);
  }

  RunConfig Config(const std::string& work) const {
    RunConfig config;
    config.work = root_.path() / work;
    config.train = model_;
    config.candidates.pool_size = 100;
    config.select.k = 5;
    config.eval.predictions = {{"model", root_.path() / "pred.csv"}};
    return config;
  }

  Json Read(const std::string& work, const std::string& file) const {
    return Json::parse(ReadTextFile(root_.path() / work / file));
  }

  TempFolder root_{"run_units_test"};
  fs::path model_ = root_.path() / "colmap";
};

TEST_F(RunUnitsTest, AStatedScaleReportsMetres) {
  RunConfig config = Config("stated");
  config.metres_per_unit = 0.5;
  RunPipeline(config);
  const Json eval = Read("stated", "eval.json")["model"];
  EXPECT_NEAR(eval["median_translation_cm"].get<double>(), 2.0, 1e-9);
  EXPECT_EQ(eval["metres_per_unit"], 0.5);
  EXPECT_EQ(eval["recall"]["5cm_5deg"], 1.0);
  const Json coverage = Read("stated", "coverage.json");
  EXPECT_TRUE(coverage.contains("d_m"));
  EXPECT_FALSE(coverage.contains("units"));
  // The pool in units: dt 0.2 m is 0.4 units.
  const PoseTable pool = ReadPoseTable(config.work / "candidates.csv");
  const PoseTable train = ReadPoseTable(config.work / "train.csv");
  double largest = 0.0;
  for (size_t i = 0; i < pool.size(); ++i) {
    largest = std::max(
        largest,
        (pool.poses[i].translation - train.poses[i / 4].translation).cwiseAbs().maxCoeff());
  }
  EXPECT_LE(largest, 0.4 + 1e-12);
  EXPECT_GT(largest, 0.2);  // more than the metres would allow
}

TEST_F(RunUnitsTest, AnUnstatedScaleReportsSceneUnits) {
  RunPipeline(Config("assumed"));
  const Json eval = Read("assumed", "eval.json")["model"];
  EXPECT_EQ(eval["units"], "scene");
  EXPECT_NEAR(eval["median_translation_units"].get<double>(), 0.04, 1e-12);
  EXPECT_FALSE(eval.contains("median_translation_cm"));
  const Json frames = Read("assumed", "eval_frames.json")["model"];
  EXPECT_TRUE(frames.contains("translation_units"));
  EXPECT_FALSE(frames.contains("translation_cm"));
  const Json coverage = Read("assumed", "coverage.json");
  EXPECT_EQ(coverage["units"], "scene");
  EXPECT_TRUE(coverage["frames"].contains("d_units"));
  EXPECT_FALSE(coverage.contains("d_m"));
  // The report: lengths under unit names, the metre and cm fields null.
  const Json results = Read("assumed", "results.json");
  const Json& training = results["test_to_nearest_training"];
  EXPECT_TRUE(training["median_cm"].is_null());
  EXPECT_TRUE(training["median_units"].is_number());
  for (const auto& [name, entry] : results["strategies"].items()) {
    EXPECT_TRUE(entry["sources"]["median_dm_to_test_m"].is_null()) << name;
    EXPECT_TRUE(entry["sources"]["median_dm_to_test_units"].is_number()) << name;
  }
  EXPECT_TRUE(fs::exists(root_.path() / "assumed" / "report.html"));
}

TEST_F(RunUnitsTest, TheScaleEntersTheSettingsOnlyWhereItMatters) {
  // A changed metres_per_unit reruns the candidates (dt in units moves).
  RunConfig config = Config("settings");
  config.metres_per_unit = 0.5;
  RunPipeline(config);
  const PoseTable before = ReadPoseTable(config.work / "candidates.csv");
  config.metres_per_unit = 0.25;
  RunPipeline(config);
  const PoseTable after = ReadPoseTable(config.work / "candidates.csv");
  ASSERT_EQ(before.size(), after.size());
  EXPECT_NE(before.poses[1].translation, after.poses[1].translation);
}

}  // namespace
}  // namespace posecompass
