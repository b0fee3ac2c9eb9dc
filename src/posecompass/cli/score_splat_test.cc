// `score --splat`: observability through the CLI, sharded runs that merge to
// the unsharded bytes, and the view dumps.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "posecompass/cli/cli_test_fixture.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/ranking/score_table.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/synth/gaussian_patches.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

class ScoreSplatTest : public CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    GaussianScene scene;
    TexturedPatch wall;
    wall.origin = Eigen::Vector3d(-2.0, -1.5, 2.0);
    wall.width = 4.0;
    wall.height = 3.0;
    wall.texture = NoiseTexture(Eigen::Vector3f(0.8f, 0.7f, 0.6f), 0.3, 1);
    SplatOptions splat;
    splat.spacing = 0.03;
    AddPatchGaussians(wall, splat, &scene);
    WritePly(dir_ / "wall.ply", scene);
    WriteCameraJson(dir_ / "camera.json", Intrinsics{300, 300, 160, 120, 320, 240});
    PoseTable train;
    for (int i = 0; i < 8; ++i) {
      Pose pose;
      pose.translation = Eigen::Vector3d(-0.8 + 0.2 * i, 0.05 * (i % 3), 0.0);
      train.Add(fmt::format("f{}.png", i), pose);
    }
    WritePoseTable(dir_ / "train.csv", train);
  }
  std::vector<std::string> ScoreArgs(const std::string& out) const {
    return {"score",
            "--train",
            Path("train.csv"),
            "--candidates",
            Path("candidates.csv"),
            "--splat",
            Path("wall.ply"),
            "--camera",
            Path("camera.json"),
            "--scoring-width",
            "64",
            "--out",
            Path(out)};
  }
};

TEST_F(ScoreSplatTest, ObservabilityShardsAndDumps) {
  ASSERT_EQ(Run({"candidates",
                 "--train",
                 Path("train.csv"),
                 "--per-pose",
                 "4",
                 "--max-translation",
                 "0.1",
                 "--out",
                 Path("candidates.csv")}),
            0)
      << stderr_;
  auto args = ScoreArgs("whole.csv");
  args.insert(args.end(), {"--dump-views", Path("views"), "--dump-count", "1"});
  ASSERT_EQ(Run(args), 0) << stderr_;
  const ScoreTable whole = ReadScoreTable(Path("whole.csv"));
  ASSERT_EQ(whole.size(), 32u);
  for (size_t i = 0; i < whole.size(); ++i) {
    ASSERT_TRUE(whole.raw[kObservability][i].has_value());
    EXPECT_GT(*whole.raw[kObservability][i], 0.0);  // every candidate faces the textured wall
    ASSERT_TRUE(whole.normalized[kObservability][i].has_value());
  }
  // The best and the worst candidate's three views and three maps.
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir_ / "views")) {
    EXPECT_EQ(entry.path().extension(), ".png");
    ++files;
  }
  EXPECT_EQ(files, 12);
  std::vector<std::string> merge = {"merge-scores"};
  for (int i = 1; i <= 2; ++i) {
    auto shard = ScoreArgs(fmt::format("shard{}.csv", i));
    shard.insert(shard.end(), {"--shard", fmt::format("{}/2", i), "--threads", std::to_string(i)});
    ASSERT_EQ(Run(shard), 0) << stderr_;
    merge.push_back(Path(fmt::format("shard{}.csv", i)));
  }
  merge.insert(merge.end(), {"--out", Path("merged.csv")});
  ASSERT_EQ(Run(merge), 0) << stderr_;
  EXPECT_EQ(ReadTextFile(Path("merged.csv")), ReadTextFile(Path("whole.csv")));
  // select now weighs all three criteria (difficulty absent: factor 1).
  ASSERT_EQ(Run({"select", "--scores", Path("whole.csv"), "--k", "3", "--out", Path("top.csv")}),
            0);
  const ScoreTable top = ReadScoreTable(Path("top.csv"));
  EXPECT_DOUBLE_EQ(
      top.value[0],
      (1.0 + *top.normalized[kNovelty][0]) * std::pow(*top.normalized[kObservability][0], 2.0));
}

TEST_F(ScoreSplatTest, BadObservabilityInput) {
  ASSERT_EQ(Run({"candidates",
                 "--train",
                 Path("train.csv"),
                 "--per-pose",
                 "1",
                 "--out",
                 Path("candidates.csv")}),
            0);
  auto no_camera = ScoreArgs("x.csv");
  no_camera.erase(no_camera.begin() + 7, no_camera.begin() + 9);
  EXPECT_NE(Run(no_camera), 0);
  EXPECT_NE(stderr_.find("--camera"), std::string::npos) << stderr_;
  WriteFileAtomic(dir_ / "broken.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 5\n");
  auto broken = ScoreArgs("x.csv");
  broken[6] = Path("broken.ply");
  EXPECT_NE(Run(broken), 0);
  EXPECT_NE(stderr_.find("broken.ply"), std::string::npos) << stderr_;
  auto narrow = ScoreArgs("x.csv");
  narrow[10] = "4";
  EXPECT_NE(Run(narrow), 0);
  EXPECT_NE(stderr_.find("--scoring-width"), std::string::npos) << stderr_;
  auto variant = ScoreArgs("x.csv");
  variant.insert(variant.end(), {"--gs-variant", "papers"});
  ExpectError(variant, "--gs-variant");
  EXPECT_FALSE(fs::exists(Path("x.csv")));
}

}  // namespace
}  // namespace posecompass
