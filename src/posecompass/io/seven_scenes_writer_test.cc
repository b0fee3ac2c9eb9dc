// The 7-Scenes writer: split files, pose files that read back exactly, the
// image callback's order and paths, and names as the reader gives them.
#include "posecompass/io/seven_scenes_writer.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <string>
#include <vector>

#include "posecompass/util/files.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

Pose MakePose(double i) {
  Pose pose;
  pose.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * i + 0.3, Eigen::Vector3d(1, i, 2).normalized()));
  pose.translation = Eigen::Vector3d(0.1 * i, -0.7 + i / 3.0, 1.0 / (i + 3.0));
  return pose;
}

TEST(SevenScenesWriter, WritesAFolderTheReaderReadsBack) {
  const fs::path folder = fs::temp_directory_path() / "pc_seven_scenes_writer_test";
  fs::remove_all(folder);
  const std::vector<SevenScenesSequence> sequences = {
      {Split::kTrain, {MakePose(0), MakePose(1), MakePose(2)}},
      {Split::kTest, {MakePose(3), MakePose(4)}},
      {Split::kTrain, {MakePose(5)}}};
  std::vector<std::string> calls;
  const std::vector<PoseTable> tables = WriteSevenScenesFolder(
      folder, sequences, [&](size_t sequence, size_t frame, const fs::path& path) {
        calls.push_back(std::to_string(sequence) + ":" + std::to_string(frame) + ":" +
                        fs::relative(path, folder).string());
        WriteFileAtomic(path, "not really a png");
      });
  EXPECT_EQ(ReadTextFile(folder / "TrainSplit.txt"), "sequence1\nsequence3\n");
  EXPECT_EQ(ReadTextFile(folder / "TestSplit.txt"), "sequence2\n");
  ASSERT_EQ(calls.size(), 6u);
  EXPECT_EQ(calls[0], "0:0:seq-01/frame-000000.color.png");
  EXPECT_EQ(calls[4], "1:1:seq-02/frame-000001.color.png");
  EXPECT_EQ(calls[5], "2:0:seq-03/frame-000000.color.png");
  ASSERT_EQ(tables.size(), 3u);
  EXPECT_EQ(
      tables[1].names,
      (std::vector<std::string>{"seq-02/frame-000000.color.png", "seq-02/frame-000001.color.png"}));
  EXPECT_EQ(ReadTextFile(folder / "seq-01/frame-000002.pose.txt"), PoseMatrixText(MakePose(2)));

  const Dataset train = ReadDataset(folder);
  ASSERT_EQ(train.frames.size(), 4u);
  EXPECT_EQ(train.frames[3].name, tables[2].names[0]);
  DatasetOptions test_split;
  test_split.split = Split::kTest;
  const Dataset test = ReadDataset(folder, test_split);
  ASSERT_EQ(test.frames.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(test.frames[i].name, tables[1].names[i]);
    // Shortest round-trip decimals: the matrix reads back to the same pose.
    EXPECT_LT(
        (test.frames[i].world_from_cam.translation - sequences[1].poses[i].translation).norm(),
        1e-15);
    EXPECT_LT(GeodesicAngle(test.frames[i].world_from_cam.rotation, sequences[1].poses[i].rotation),
              1e-7);
    EXPECT_EQ(test.frames[i].image_path, folder / tables[1].names[i]);
  }
  fs::remove_all(folder);
}

TEST(SevenScenesWriter, AnEmptySplitStillHasItsFile) {
  const fs::path folder = fs::temp_directory_path() / "pc_seven_scenes_writer_empty";
  fs::remove_all(folder);
  WriteSevenScenesFolder(
      folder, {{Split::kTrain, {Pose::Identity()}}}, [](size_t, size_t, const fs::path&) {});
  EXPECT_EQ(ReadTextFile(folder / "TestSplit.txt"), "");
  EXPECT_TRUE(fs::exists(folder / "seq-01/frame-000000.pose.txt"));
  fs::remove_all(folder);
}

}  // namespace
}  // namespace posecompass
