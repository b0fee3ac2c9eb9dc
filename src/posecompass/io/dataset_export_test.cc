// Exported layouts read back: the 7-Scenes folder through the project's own
// reader, the ACE files by their contents.
#include "posecompass/io/dataset_export.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <string>

#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/numbers.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

// The camera of the test folders (32x24 pixels).
const Intrinsics kCamera{28.8, 28.8, 16.0, 12.0, 32, 24};

// Writes `folder`/train and `folder`/test as render folders (poses.csv with an
// image column, images/<name>.png, camera.json): frame i of `frames` is a test
// frame when i % 4 == 2. The exporter copies images byte for byte, so each
// "PNG" holds only its frame's name.
void WriteRenderFolders(const fs::path& folder, int frames) {
  PoseTable tables[2];  // train, test
  for (PoseTable& table : tables) table.extra_columns = {"image"};
  for (const char* split : {"train", "test"}) {
    CreateDirectories(folder / split / "images");
    WriteCameraJson(folder / split / "camera.json", kCamera);
  }
  for (int i = 0; i < frames; ++i) {
    const bool test = i % 4 == 2;
    const std::string name = fmt::format("frame-{:06d}", i);
    const std::string image_name = "images/" + name + ".png";
    Pose pose;
    pose.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitY()));
    pose.translation = Eigen::Vector3d(0.05 * i, 0.01 * i, -0.02 * i);
    WriteFileAtomic(folder / (test ? "test" : "train") / image_name, "image of " + name);
    tables[test ? 1 : 0].Add(name, pose, {image_name});
  }
  WritePoseTable(folder / "train" / "poses.csv", tables[0]);
  WritePoseTable(folder / "test" / "poses.csv", tables[1]);
}

class DatasetExportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    WriteRenderFolders(dir_ / "real", 24);       // 18 train, 6 test
    WriteRenderFolders(dir_ / "synthetic", 12);  // stands for a render folder
    train_ = ReadDataset(dir_ / "real" / "train");
    test_ = ReadDataset(dir_ / "real" / "test");
    synthetic_ = ReadDataset(dir_ / "synthetic" / "train");
  }

  TempFolder temp_{"dataset_export"};
  fs::path dir_ = temp_.path();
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
  EXPECT_EQ(
      ParseDoubleOrThrow(Trim(ReadTextFile(train / "calibration" / (stem + ".txt"))), "focal"),
      kCamera.fx);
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
  with_camera.camera = kCamera;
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
