// End-to-end tests of candidates -> score -> select -> eval and merge-scores,
// run in-process, and of how each command rejects bad input.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "posecompass/cli/cli_test_fixture.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/ranking/score_table.h"
#include "posecompass/synth/trajectory.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

class PoseCommandsTest : public CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    TrajectoryOptions options;
    options.frames = 300;
    const auto train = GenerateHandheldTrajectory(options);
    const auto predicted = SimulatePredictions(train, 0.02, 0.3, 10.0, 1);
    PoseTable train_table;
    PoseTable prediction_table;
    for (size_t i = 0; i < train.size(); ++i) {
      train_table.Add(fmt::format("f{:04d}.png", i), train[i]);
      prediction_table.Add(fmt::format("f{:04d}.png", i), predicted[i]);
    }
    WritePoseTable(Path("train.csv"), train_table);
    WritePoseTable(Path("pred.csv"), prediction_table);
  }
};

TEST_F(PoseCommandsTest, CandidatesScoreSelectEval) {
  ASSERT_EQ(Run({"candidates",
                 "--train",
                 Path("train.csv"),
                 "--pool-size",
                 "1000",
                 "--seed",
                 "3",
                 "--out",
                 Path("candidates.csv")}),
            0)
      << stderr_;
  const PoseTable candidates = ReadPoseTable(Path("candidates.csv"));
  EXPECT_EQ(candidates.size(), 1200u);  // M = ceil(1000 / 300) = 4
  EXPECT_EQ(candidates.extra_columns, std::vector<std::string>{"source"});
  EXPECT_EQ(candidates.extras[5][0], "f0001.png");
  ASSERT_EQ(Run({"score",
                 "--train",
                 Path("train.csv"),
                 "--candidates",
                 Path("candidates.csv"),
                 "--predictions",
                 Path("pred.csv"),
                 "--out",
                 Path("scores.csv")}),
            0)
      << stderr_;
  const ScoreTable scores = ReadScoreTable(Path("scores.csv"));
  ASSERT_EQ(scores.size(), 1200u);
  EXPECT_TRUE(scores.raw[kDifficulty][0].has_value());
  EXPECT_FALSE(scores.raw[kObservability][0].has_value());
  ASSERT_EQ(
      Run({"select", "--scores", Path("scores.csv"), "--k", "50", "--out", Path("selected.csv")}),
      0);
  const ScoreTable selected = ReadScoreTable(Path("selected.csv"));
  ASSERT_EQ(selected.size(), 50u);
  EXPECT_EQ(selected.rank.front(), 0);
  for (size_t i = 1; i < selected.size(); ++i) EXPECT_GE(selected.value[i - 1], selected.value[i]);
  // V of the best candidate equals q_diff^1.5 (1 + q_nov) recomputed by hand.
  EXPECT_DOUBLE_EQ(selected.value[0],
                   std::pow(*selected.normalized[kDifficulty][0], 1.5) *
                       (1.0 + *selected.normalized[kNovelty][0]));
  ASSERT_EQ(Run({"select",
                 "--scores",
                 Path("scores.csv"),
                 "--k",
                 "50",
                 "--no-diff",
                 "--out",
                 Path("nov.csv")}),
            0);
  EXPECT_DOUBLE_EQ(ReadScoreTable(Path("nov.csv")).value[0], 2.0);  // the most novel: 1 + q_nov = 2
  ASSERT_EQ(Run({"select",
                 "--scores",
                 Path("scores.csv"),
                 "--k",
                 "50",
                 "--random",
                 "--seed",
                 "4",
                 "--out",
                 Path("random.csv")}),
            0);
  // posecompass-diverse: the same first pick, V' in the value column, no repeats.
  ASSERT_EQ(Run({"select",
                 "--scores",
                 Path("scores.csv"),
                 "--k",
                 "50",
                 "--diverse",
                 "--train",
                 Path("train.csv"),
                 "--out",
                 Path("diverse.csv")}),
            0);
  const ScoreTable diverse = ReadScoreTable(Path("diverse.csv"));
  ASSERT_EQ(diverse.size(), 50u);
  EXPECT_EQ(diverse.names.front(), selected.names.front());
  EXPECT_DOUBLE_EQ(diverse.value.front(), selected.value.front());
  EXPECT_EQ(std::set<std::string>(diverse.names.begin(), diverse.names.end()).size(), 50u);
  for (size_t i = 1; i < diverse.size(); ++i) EXPECT_GE(diverse.value[i - 1], diverse.value[i]);
  ExpectError({"select",
               "--scores",
               Path("scores.csv"),
               "--k",
               "5",
               "--diverse",
               "--out",
               Path("diverse.csv")},
              "--diverse needs --train");
  ASSERT_EQ(Run({"eval",
                 "--gt",
                 Path("train.csv"),
                 "--predictions",
                 Path("pred.csv"),
                 "--json",
                 Path("eval.json")}),
            0);
  EXPECT_NE(ReadTextFile(Path("eval.json")).find("\"median_translation_cm\""), std::string::npos);
}

// eval with training poses: the split's coverage and the errors binned by it
// go into its JSON; a pose CSV alone has no training split to measure against.
TEST_F(PoseCommandsTest, EvalWithTrainingPosesBinsTheErrorsByCoverage) {
  const PoseTable train = ReadPoseTable(Path("train.csv"));
  PoseTable test;
  PoseTable predicted;
  for (size_t i = 0; i < train.size(); i += 10) {
    Pose pose = train.poses[i];
    pose.translation.x() += 0.05;  // d_m to its training pose: 0.05
    test.Add(fmt::format("t{:03d}", i), pose);
    pose.translation.y() += 0.01;
    predicted.Add(fmt::format("t{:03d}", i), pose);
  }
  WritePoseTable(Path("test.csv"), test);
  WritePoseTable(Path("test_pred.csv"), predicted);
  ASSERT_EQ(Run({"eval",
                 "--gt",
                 Path("test.csv"),
                 "--predictions",
                 Path("test_pred.csv"),
                 "--train",
                 Path("train.csv"),
                 "--json",
                 Path("eval.json")}),
            0)
      << stderr_;
  const auto json = nlohmann::json::parse(ReadTextFile(Path("eval.json")));
  EXPECT_EQ(json["coverage"]["test_frames"], 30);
  EXPECT_LE(json["coverage"]["d_m"]["p90"].get<double>(), 0.05 + 1e-9);
  const auto& bins = json["error_by_coverage"]["training"];
  ASSERT_EQ(bins.size(), 5u);
  EXPECT_EQ(bins[0]["count"], 30);  // every d_m below 0.1
  EXPECT_NEAR(bins[0]["median_translation_cm"].get<double>(), 1.0, 1e-9);
  ASSERT_EQ(Run({"eval",
                 "--gt",
                 Path("test.csv"),
                 "--predictions",
                 Path("test_pred.csv"),
                 "--json",
                 Path("eval.json")}),
            0);
  EXPECT_FALSE(nlohmann::json::parse(ReadTextFile(Path("eval.json"))).contains("coverage"));
  ExpectError({"eval",
               "--gt",
               Path("test.csv"),
               "--predictions",
               Path("test_pred.csv"),
               "--train",
               Path("missing.csv")},
              "missing.csv");
}

TEST_F(PoseCommandsTest, ShardsMergeToTheUnshardedBytes) {
  ASSERT_EQ(Run({"candidates",
                 "--train",
                 Path("train.csv"),
                 "--per-pose",
                 "3",
                 "--out",
                 Path("candidates.csv")}),
            0);
  const std::vector<std::string> common = {"--train",
                                           Path("train.csv"),
                                           "--candidates",
                                           Path("candidates.csv"),
                                           "--predictions",
                                           Path("pred.csv")};
  auto score = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = {"score"};
    args.insert(args.end(), common.begin(), common.end());
    args.insert(args.end(), extra.begin(), extra.end());
    return Run(args);
  };
  ASSERT_EQ(score({"--out", Path("whole.csv")}), 0);
  std::vector<std::string> merge = {"merge-scores"};
  for (int i = 1; i <= 3; ++i) {
    const std::string shard = Path(fmt::format("shard{}.csv", i));
    ASSERT_EQ(score({"--shard", fmt::format("{}/3", i), "--out", shard}), 0) << stderr_;
    merge.push_back(shard);
  }
  merge.insert(merge.end(), {"--out", Path("merged.csv")});
  ASSERT_EQ(Run(merge), 0) << stderr_;
  EXPECT_EQ(ReadTextFile(Path("merged.csv")), ReadTextFile(Path("whole.csv")));
  EXPECT_NE(ReadTextFile(Path("shard1.csv")), ReadTextFile(Path("whole.csv")));
}

TEST_F(PoseCommandsTest, BadInputGivesOneLineAndKeepsOutputs) {
  ASSERT_EQ(Run({"candidates",
                 "--train",
                 Path("train.csv"),
                 "--per-pose",
                 "2",
                 "--out",
                 Path("candidates.csv")}),
            0);
  ASSERT_EQ(Run({"score",
                 "--train",
                 Path("train.csv"),
                 "--candidates",
                 Path("candidates.csv"),
                 "--out",
                 Path("scores.csv")}),
            0);
  const std::string scores_before = ReadTextFile(Path("scores.csv"));
  // Missing file, unknown flag, --knn 0, K too large.
  ExpectError({"candidates", "--train", Path("missing.csv"), "--out", Path("x.csv")},
              "missing.csv");
  ExpectError({"candidates", "--train", Path("train.csv"), "--out", Path("x.csv"), "--bogus"},
              "--bogus");
  ExpectError({"score",
               "--train",
               Path("train.csv"),
               "--candidates",
               Path("candidates.csv"),
               "--knn",
               "0",
               "--out",
               Path("scores.csv")},
              "--knn");
  ExpectError(
      {"select", "--scores", Path("scores.csv"), "--k", "100000", "--out", Path("scores.csv")},
      "--k 100000");
  ExpectError({"score",
               "--train",
               Path("train.csv"),
               "--candidates",
               Path("candidates.csv"),
               "--predictions",
               Path("pred.csv"),
               "--diff-bandwidth",
               "0",
               "--out",
               Path("scores.csv")},
              "--diff-bandwidth");
  // A prediction missing for a training frame.
  PoseTable partial = ReadPoseTable(Path("pred.csv"));
  partial.names.pop_back();
  partial.poses.pop_back();
  partial.extras.pop_back();
  WritePoseTable(Path("partial.csv"), partial);
  ExpectError({"score",
               "--train",
               Path("train.csv"),
               "--candidates",
               Path("candidates.csv"),
               "--predictions",
               Path("partial.csv"),
               "--out",
               Path("scores.csv")},
              "--allow-missing-predictions");
  EXPECT_EQ(Run({"score",
                 "--train",
                 Path("train.csv"),
                 "--candidates",
                 Path("candidates.csv"),
                 "--predictions",
                 Path("partial.csv"),
                 "--allow-missing-predictions",
                 "--out",
                 Path("partial_scores.csv")}),
            0);
  ExpectError({"eval", "--gt", Path("train.csv"), "--predictions", Path("partial.csv")},
              "f0299.png");
  // A NaN rotation and a line with too few numbers name file and line.
  WriteFileAtomic(Path("nan.csv"),
                  "name,tx,ty,tz,qw,qx,qy,qz\na,0,0,0,1,0,0,0\nb,1,0,0,nan,0,0,0\n");
  ExpectError({"candidates", "--train", Path("nan.csv"), "--out", Path("x.csv")}, "nan.csv:3");
  WriteFileAtomic(Path("few.csv"), "name,tx,ty,tz,qw,qx,qy,qz\na,0,0,0,1,0,0\n");
  ExpectError({"candidates", "--train", Path("few.csv"), "--out", Path("x.csv")}, "few.csv:2");
  WriteFileAtomic(Path("tilted.csv"), "name,tx,ty,tz,qw,qx,qy,qz\na,0,0,0,1.2,0,0,0\n");
  ExpectError({"candidates", "--train", Path("tilted.csv"), "--out", Path("x.csv")},
              "tilted.csv:2");
  // sigma_t = 0: every centre the same.
  WriteFileAtomic(Path("still.csv"),
                  "name,tx,ty,tz,qw,qx,qy,qz\na,1,1,1,1,0,0,0\nb,1,1,1,0,1,0,0\n");
  ExpectError({"score",
               "--train",
               Path("still.csv"),
               "--candidates",
               Path("candidates.csv"),
               "--out",
               Path("scores.csv")},
              "sigma_t");
  ExpectError({"select",
               "--scores",
               Path("scores.csv"),
               "--k",
               "5",
               "--out",
               Path("no/such/folder/selected.csv")},
              "does not exist");
  ExpectError({"bogus"}, "bogus");
  EXPECT_EQ(ReadTextFile(Path("scores.csv")), scores_before);  // nothing overwritten
  EXPECT_FALSE(fs::exists(Path("x.csv")));
  for (const auto& entry : fs::directory_iterator(dir_)) {
    EXPECT_EQ(entry.path().string().find(".tmp."), std::string::npos) << entry.path();
  }
}

}  // namespace
}  // namespace posecompass
