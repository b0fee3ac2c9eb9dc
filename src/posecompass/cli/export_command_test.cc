// posecompass export in both layouts, read back.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "posecompass/cli/command_registry.h"
#include "posecompass/io/dataset.h"
#include "posecompass/regressor/toy_scene.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

class ExportCommandTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::temp_directory_path() /
        ("pc_cli_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) +
         "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    ToySceneOptions options;
    options.frames = 16;  // 12 train, 4 test
    WriteToyDataset(dir_ / "room", options);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  int Run(std::vector<std::string> args) {
    args.insert(args.begin(), {"posecompass", "--log-level", "warn"});
    ::testing::internal::CaptureStderr();
    const int code = RunCli(args);
    stderr_ = ::testing::internal::GetCapturedStderr();
    return code;
  }

  fs::path dir_;
  std::string stderr_;
};

TEST_F(ExportCommandTest, WritesBothLayouts) {
  ASSERT_EQ(Run({"export",
                 "--data",
                 Path("room/train"),
                 "--synthetic",
                 Path("room/test"),
                 "--layout",
                 "7scenes",
                 "--out",
                 Path("seven")}),
            0)
      << stderr_;
  EXPECT_EQ(ReadDataset(Path("seven"), {DatasetFormat::kSevenScenes, Split::kTrain}).frames.size(),
            16u);
  ASSERT_EQ(Run({"export",
                 "--data",
                 Path("room/train"),
                 "--synthetic",
                 Path("room/test"),
                 "--layout",
                 "ace",
                 "--out",
                 Path("ace")}),
            0)
      << stderr_;
  EXPECT_TRUE(fs::exists(dir_ / "ace" / "train" / "rgb" / "syn0-frame-000002.png"));
  EXPECT_TRUE(fs::exists(dir_ / "ace" / "train" / "calibration" / "frame-000000.txt"));
  EXPECT_NE(Run({"export", "--data", Path("missing"), "--out", Path("x")}), 0);
}

}  // namespace
}  // namespace posecompass
