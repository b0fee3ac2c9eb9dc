// posecompass export in both layouts, read back.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "posecompass/cli/cli_test_fixture.h"
#include "posecompass/io/dataset.h"
#include "posecompass/regressor/common/toy_scene.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

class ExportCommandTest : public CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    ToySceneOptions options;
    options.frames = 16;  // 12 train, 4 test
    WriteToyDataset(dir_ / "room", options);
  }
};

TEST_F(ExportCommandTest, WritesBothLayouts) {
  // The room's training frames as real data and its test frames as synthetic.
  const auto run_export = [&](const std::string& layout, const std::string& out) {
    return Run({"export",
                "--data",
                Path("room/train"),
                "--synthetic",
                Path("room/test"),
                "--layout",
                layout,
                "--out",
                Path(out)});
  };
  ASSERT_EQ(run_export("7scenes", "seven"), 0) << stderr_;
  EXPECT_EQ(ReadDataset(Path("seven"), {DatasetFormat::kSevenScenes, Split::kTrain}).frames.size(),
            16u);
  ASSERT_EQ(run_export("ace", "ace"), 0) << stderr_;
  EXPECT_TRUE(fs::exists(dir_ / "ace" / "train" / "rgb" / "syn0-frame-000002.png"));
  EXPECT_TRUE(fs::exists(dir_ / "ace" / "train" / "calibration" / "frame-000000.txt"));
  EXPECT_NE(Run({"export", "--data", Path("missing"), "--out", Path("x")}), 0);
}

}  // namespace
}  // namespace posecompass
