// Exported layouts read back: the 7-Scenes folder through the project's own
// reader, the ACE files by their contents.
#include "posecompass/regressor/dataset_export.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "posecompass/regressor/toy_scene.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/numbers.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

class DatasetExportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("pc_export_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) +
            std::to_string(::getpid()));
    fs::remove_all(dir_);
    ToySceneOptions options;
    options.frames = 24;  // 18 train, 6 test
    WriteToyDataset(dir_ / "real", options);
    options.frames = 12;  // stands for a render folder
    WriteToyDataset(dir_ / "synthetic", options);
    train_ = ReadDataset(dir_ / "real" / "train");
    test_ = ReadDataset(dir_ / "real" / "test");
    synthetic_ = ReadDataset(dir_ / "synthetic" / "train");
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path dir_;
  Dataset train_, test_, synthetic_;
};

bool SamePose(const Pose& a, const Pose& b) {
  return (a.translation - b.translation).norm() < 1e-12 &&
         GeodesicAngle(a.rotation, b.rotation) < 1e-7;
}

TEST_F(DatasetExportTest, SevenScenesLayoutReadsBackWithTheSamePoses) {
  ExportOptions options;
  options.layout = ExportLayout::kSevenScenes;
  const ExportSummary summary = ExportDataset(train_, {synthetic_}, test_, dir_ / "out", options);
  EXPECT_EQ(summary.train_frames, 18);
  EXPECT_EQ(summary.synthetic_frames, 9);
  EXPECT_EQ(summary.test_frames, 6);
  const Dataset train = ReadDataset(dir_ / "out", {DatasetFormat::kSevenScenes, Split::kTrain});
  const Dataset test = ReadDataset(dir_ / "out", {DatasetFormat::kSevenScenes, Split::kTest});
  ASSERT_EQ(train.frames.size(), 27u);
  ASSERT_EQ(test.frames.size(), 6u);
  EXPECT_EQ(train.frames[0].name, "seq-01/frame-000000.color.png");
  EXPECT_EQ(train.frames[18].name, "seq-02/frame-000000.color.png");
  for (size_t i = 0; i < 18; ++i)
    EXPECT_TRUE(SamePose(train.frames[i].world_from_cam, train_.frames[i].world_from_cam)) << i;
  for (size_t i = 0; i < 9; ++i) {
    EXPECT_TRUE(SamePose(train.frames[18 + i].world_from_cam, synthetic_.frames[i].world_from_cam))
        << i;
  }
  EXPECT_TRUE(SamePose(test.frames[5].world_from_cam, test_.frames[5].world_from_cam));
  EXPECT_EQ(ReadTextFile(train.frames[3].image_path), ReadTextFile(train_.frames[3].image_path));
  EXPECT_TRUE(fs::exists(dir_ / "out" / "names.csv"));
}

TEST_F(DatasetExportTest, AceLayoutHasImagesPosesAndFocalLengths) {
  const ExportSummary summary =
      ExportDataset(train_, {synthetic_}, test_, dir_ / "ace", ExportOptions{});
  EXPECT_EQ(summary.train_frames + summary.synthetic_frames, 27);
  const fs::path train = dir_ / "ace" / "train";
  int images = 0;
  for (const auto& item : fs::directory_iterator(train / "rgb"))
    images += item.path().extension() == ".png";
  EXPECT_EQ(images, 27);
  // The first real frame: "frame-000000" -> stem frame-000000; synthetic ones carry "syn0-".
  const std::string stem = "frame-000000";
  EXPECT_TRUE(fs::exists(train / "rgb" / (stem + ".png")));
  EXPECT_TRUE(fs::exists(train / "rgb" / "syn0-frame-000000.png"));
  const Intrinsics camera = ToyCamera(32, 24);
  EXPECT_EQ(
      ParseDoubleOrThrow(Trim(ReadTextFile(train / "calibration" / (stem + ".txt"))), "focal"),
      camera.fx);
  const std::string pose_text = ReadTextFile(train / "poses" / (stem + ".txt"));
  const auto numbers = SplitWhitespace(pose_text);
  ASSERT_EQ(numbers.size(), 16u);
  const Eigen::Matrix4d expected = train_.frames[0].world_from_cam.ToMatrix();
  for (int k = 0; k < 16; ++k) {
    EXPECT_EQ(ParseDoubleOrThrow(numbers[static_cast<size_t>(k)], "pose"), expected(k / 4, k % 4))
        << k;
  }
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_ / "ace" / "test" / "poses"),
                          fs::directory_iterator()),
            6);
}

TEST_F(DatasetExportTest, MissingImagesAndIntrinsicsAreInputErrors) {
  Dataset no_camera = train_;
  no_camera.intrinsics.reset();
  EXPECT_THROW(ExportDataset(no_camera, {}, std::nullopt, dir_ / "a", ExportOptions{}), InputError);
  ExportOptions with_camera;
  with_camera.camera = ToyCamera(32, 24);
  EXPECT_NO_THROW(ExportDataset(no_camera, {}, std::nullopt, dir_ / "b", with_camera));
  fs::remove(train_.frames[2].image_path);
  try {
    ExportDataset(train_, {}, std::nullopt, dir_ / "c", ExportOptions{});
    FAIL() << "a missing image was exported";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(train_.frames[2].name), std::string::npos) << e.what();
  }
  EXPECT_THROW(ParseExportLayout("colmap"), InputError);
}

}  // namespace
}  // namespace posecompass
