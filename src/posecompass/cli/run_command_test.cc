// posecompass run on a generated 7-Scenes dataset written to disk: a config
// file, flags over it, a rerun that skips, --from, and bad input.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "posecompass/cli/command_registry.h"
#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/pipeline/stage_runner.h"
#include "posecompass/pipeline/synthetic_dataset.h"
#include "posecompass/ranking/score_table.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

class RunCommandTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new TempFolder("cli_run_test");
    SyntheticDatasetOptions options;
    options.train_frames = 20;
    options.test_frames = 6;
    WriteSyntheticSevenScenes(*root_ / "input", options);
    // Paths relative to the config's folder.
    const nlohmann::json config = {
        {"work", "../work"},
        {"train", "dataset"},
        {"predictions", "train_predictions.csv"},
        {"splat", "scene.ply"},
        {"camera", "camera.json"},
        {"candidates", {{"pool_size", 60}}},
        {"score", {{"scoring_width", 40}, {"threads", 2}}},
        {"select", {{"k", 5}, {"strategies", {"random", "posecompass", "gs"}}}},
        {"render", {{"threads", 2}, {"views", 1}}},
        {"eval", {{"predictions", {{"posecompass", "test_predictions.csv"}}}}}};
    WriteFileAtomic(*root_ / "input" / "run.json", config.dump(2));
  }
  static void TearDownTestSuite() { delete root_; }

  int Run(std::vector<std::string> args) {
    args.insert(args.begin(), {"posecompass", "--log-level", "warn"});
    ::testing::internal::CaptureStderr();
    ::testing::internal::CaptureStdout();
    const int code = RunCli(args);
    stdout_ = ::testing::internal::GetCapturedStdout();
    stderr_ = ::testing::internal::GetCapturedStderr();
    return code;
  }
  static std::string Config() { return (*root_ / "input" / "run.json").string(); }
  static fs::path Work(const std::string& relative) { return *root_ / "work" / relative; }
  // The ran/skipped word of a stage in the printed summary.
  std::string Outcome(const std::string& stage) const {
    for (std::string_view line : SplitLines(stdout_)) {
      if (!line.starts_with(stage + " ")) continue;
      const auto words = SplitWhitespace(line);
      return words.size() > 1 ? std::string(words[1]) : "";
    }
    return "absent";
  }

  static TempFolder* root_;
  std::string stdout_;
  std::string stderr_;
};

TempFolder* RunCommandTest::root_ = nullptr;

TEST_F(RunCommandTest, RunsTheWholePipelineThenSkipsAndHonoursFlagsAndFrom) {
  ASSERT_EQ(Run({"run", Config()}), 0) << stderr_;
  EXPECT_NE(stdout_.find("7 stages ran, 0 skipped"), std::string::npos) << stdout_;
  for (const char* file : {"manifest.json",
                           "train.csv",
                           "test.csv",
                           "camera.json",
                           "candidates.csv",
                           "scores.csv",
                           "selected/gs.csv",
                           "eval.json",
                           "report.html",
                           "results.json",
                           "views/views.json"}) {
    EXPECT_TRUE(fs::exists(Work(file))) << file;
  }
  EXPECT_EQ(ReadDataset(Work("renders/posecompass")).frames.size(), 5u);

  ASSERT_EQ(Run({"run", Config()}), 0) << stderr_;
  EXPECT_NE(stdout_.find("1 stages ran, 6 skipped"), std::string::npos) << stdout_;

  // A flag overrides the file; only select and what follows from it rerun.
  ASSERT_EQ(Run({"run", Config(), "--k", "3"}), 0) << stderr_;
  EXPECT_EQ(Outcome("candidates"), "skipped") << stdout_;
  EXPECT_EQ(Outcome("select"), "ran") << stdout_;
  EXPECT_EQ(ReadScoreTable(Work("selected/random.csv")).size(), 3u);

  ASSERT_EQ(Run({"run", Config(), "--k", "3", "--from", "score"}), 0) << stderr_;
  EXPECT_EQ(Outcome("candidates"), "skipped") << stdout_;
  EXPECT_EQ(Outcome("score"), "ran") << stdout_;
  EXPECT_EQ(Outcome("report"), "ran") << stdout_;
  EXPECT_TRUE(ReadManifest(Work(""))["stages"]["report"]["done"].get<bool>());
}

TEST_F(RunCommandTest, EverythingCanComeFromFlags) {
  const fs::path input = *root_ / "input";
  ASSERT_EQ(Run({"run",
                 "--train",
                 (input / "dataset").string(),
                 "--work",
                 (*root_ / "flags_work").string(),
                 "--pool-size",
                 "40",
                 "--k",
                 "4",
                 "--strategies",
                 "random,nov",
                 "--report",
                 "false"}),
            0)
      << stderr_;
  EXPECT_NE(stdout_.find("4 stages ran"), std::string::npos) << stdout_;
  EXPECT_EQ(ReadScoreTable(*root_ / "flags_work" / "selected" / "nov.csv").size(), 4u);
  EXPECT_FALSE(fs::exists(*root_ / "flags_work" / "report.html"));
}

// The whole method on the dataset folder with its given splat and
// predictions: baseline, render, align, a fine-tune per strategy, eval.
TEST_F(RunCommandTest, RunsTheRegressorStagesWithAGivenSplatAndPredictions) {
  const fs::path work = *root_ / "model_work";
  const std::string given = "given=" + (*root_ / "input" / "test_predictions.csv").string();
  // A small network and short training, so the test is quick.
  const std::vector<std::string> args = {"run",
                                         Config(),
                                         "--work",
                                         work.string(),
                                         "--model",
                                         "true",
                                         "--strategies",
                                         "none,random,posecompass",
                                         "--input-width",
                                         "32",
                                         "--input-height",
                                         "24",
                                         "--head-hidden",
                                         "16",
                                         "--epochs",
                                         "2",
                                         "--batch-size",
                                         "8",
                                         "--finetune-epochs",
                                         "1",
                                         "--model-threads",
                                         "2",
                                         "--align",
                                         "histogram",
                                         "--eval-predictions",
                                         given};
  ASSERT_EQ(Run(args), 0) << stderr_;
  EXPECT_EQ(Outcome("baseline"), "ran") << stdout_;
  EXPECT_EQ(Outcome("zero_shot"), "absent") << stdout_;  // the predictions file gives f_diff
  EXPECT_EQ(Outcome("finetune-posecompass"), "ran") << stdout_;
  const nlohmann::json eval = nlohmann::json::parse(ReadTextFile(work / "eval.json"));
  // The default regressor is map-relative: its RANSAC-PnP row comes too.
  for (const char* label : {"baseline", "ransac-pnp", "none", "random", "posecompass"}) {
    ASSERT_TRUE(eval.contains(label)) << label;
    EXPECT_EQ(eval[label]["count"].get<int>(), 6) << label;
  }
  // Every arm's RANSAC-PnP on its own maps (the baseline's in head mode).
  for (const char* label : {"none-pnp", "random-pnp", "posecompass-pnp"}) {
    ASSERT_TRUE(eval.contains(label)) << label;
    EXPECT_EQ(eval[label]["median_translation_cm"], eval["ransac-pnp"]["median_translation_cm"])
        << label;
  }
  // The config's own eval.predictions are evaluated beside the arms.
  EXPECT_TRUE(eval.contains("given") && eval.size() == 9u) << eval.dump();
  EXPECT_EQ(ReadDataset(work / "aligned" / "random").frames.size(), 5u);
  const std::string html = ReadTextFile(work / "report.html");
  EXPECT_NE(html.find("<td>none</td>"), std::string::npos);

  // A rerun skips every regressor stage.
  ASSERT_EQ(Run(args), 0) << stderr_;
  EXPECT_EQ(Outcome("baseline"), "skipped") << stdout_;
  EXPECT_EQ(Outcome("finetune-none"), "skipped") << stdout_;
  // An arm's label also given in eval.predictions is an error naming it.
  std::vector<std::string> clash(args.begin(),
                                 args.begin() + 6);  // run CONFIG --work W --model true
  clash.insert(clash.end(), {"--strategies", "random,posecompass"});
  EXPECT_EQ(Run(clash), 1);
  EXPECT_NE(stderr_.find("'posecompass' given twice"), std::string::npos) << stderr_;
}

// A training frame without a prediction gives the same error through `score`
// and through the score stage of `run`.
TEST_F(RunCommandTest, AMissingPredictionHasOneErrorText) {
  const fs::path input = *root_ / "input";
  PoseTable partial = ReadPoseTable(input / "train_predictions.csv");
  partial.names.erase(partial.names.begin() + 3);
  partial.poses.erase(partial.poses.begin() + 3);
  partial.extras.erase(partial.extras.begin() + 3);
  const fs::path predictions = input / "partial_predictions.csv";
  WritePoseTable(predictions, partial);
  const fs::path candidates = *root_ / "partial_candidates.csv";
  ASSERT_EQ(Run({"candidates",
                 "--train",
                 (input / "dataset").string(),
                 "--pool-size",
                 "40",
                 "--out",
                 candidates.string()}),
            0)
      << stderr_;
  EXPECT_EQ(Run({"score",
                 "--train",
                 (input / "dataset").string(),
                 "--candidates",
                 candidates.string(),
                 "--predictions",
                 predictions.string(),
                 "--out",
                 (*root_ / "partial_scores.csv").string()}),
            1);
  const std::string from_score = stderr_;
  EXPECT_NE(from_score.find("no prediction for training frame"), std::string::npos) << from_score;
  EXPECT_EQ(Run({"run",
                 Config(),
                 "--work",
                 (*root_ / "partial_work").string(),
                 "--predictions",
                 predictions.string(),
                 "--strategies",
                 "random"}),
            1);
  EXPECT_EQ(stderr_, from_score);
}

TEST_F(RunCommandTest, BadInputIsOneLineNamingTheProblem) {
  const fs::path bad = *root_ / "bad.json";
  WriteFileAtomic(bad, R"({"train": "input/dataset", "select": {"kk": 3}})");
  EXPECT_EQ(Run({"run", bad.string()}), 1);
  EXPECT_NE(stderr_.find("select.kk"), std::string::npos) << stderr_;
  EXPECT_EQ(std::count(stderr_.begin(), stderr_.end(), '\n'), 1) << stderr_;

  EXPECT_EQ(Run({"run", Config(), "--from", "nowhere"}), 1);
  EXPECT_NE(stderr_.find("no stage named 'nowhere'"), std::string::npos) << stderr_;

  EXPECT_EQ(Run({"run", Config(), "--strategies", "gs", "--splat", ""}), 1);
  EXPECT_NE(stderr_.find("needs f_gs"), std::string::npos) << stderr_;

  EXPECT_EQ(Run({"run", Config(), "--pool-size", "many"}), 2);
  EXPECT_NE(stderr_.find("--pool-size"), std::string::npos) << stderr_;
}

// Every flag of the field table shows its type and range in --help.
TEST_F(RunCommandTest, HelpShowsEveryFlagsTypeAndRange) {
  ASSERT_EQ(Run({"run", "--help"}), 0) << stderr_;
  for (const char* shown : {"--k INT >= 0",
                            "--pool-size INT >= 0",
                            "--refine-frames INT in [0, 1000]",
                            "--seed INT >= 0",
                            "--knn INT >= 1",
                            "--lambda FLOAT >= 0",
                            "--diff-bandwidth FLOAT > 0",
                            "--coordinates {network,patch-index}",
                            "--budgets FLOAT,... each in (0, 100]",
                            "--report BOOL",
                            "--train PATH",
                            "default 32"}) {
    EXPECT_NE(stdout_.find(shown), std::string::npos) << shown << "\n" << stdout_;
  }
  EXPECT_EQ(stdout_.find("TEXT"), std::string::npos) << stdout_;
}

// An integer too large for its field, negative for an unsigned one,
// fractional or past any double, and a float not finite: one line naming the
// flag and the field, exit status 2; from a config file, naming the file, 1.
TEST_F(RunCommandTest, OutOfRangeValuesAreRefusedWhereTheyAreRead) {
  const std::string dataset = (*root_ / "input" / "dataset").string();
  const std::string work = (*root_ / "range_work").string();
  const std::vector<std::vector<std::string>> flags = {
      {"--k", "4294967297", "--k: select.k must be an integer in [0, 2147483647], not 4294967297"},
      {"--seed", "-1", "--seed: seed must be an integer in [0, 18446744073709551615], not -1"},
      {"--knn", "18446744073709551616", "--knn: score.knn must be an integer in [1, "},
      {"--refine-frames", "2.5", "--refine-frames: model.refine_frames must be an integer in "},
      {"--pool-size", "1e400", "not \"1e400\""},
      {"--lambda", "nan", "--lambda: score.lambda must be a finite number >= 0, not \"nan\""}};
  for (const std::vector<std::string>& flag : flags) {
    EXPECT_EQ(Run({"run", "--train", dataset, "--work", work, flag[0], flag[1]}), 2) << flag[0];
    EXPECT_NE(stderr_.find(flag[2]), std::string::npos) << stderr_;
    EXPECT_EQ(std::count(stderr_.begin(), stderr_.end(), '\n'), 1) << stderr_;
  }
  EXPECT_FALSE(fs::exists(work));
  const fs::path bad = *root_ / "range.json";
  for (const std::string& text :
       {std::string(R"({"train": "input/dataset", "seed": -1})"),
        std::string(R"({"train": "input/dataset", "score": {"knn": 1e400}})")}) {
    WriteFileAtomic(bad, text);
    EXPECT_EQ(Run({"run", bad.string(), "--work", work}), 1) << text;
    EXPECT_NE(stderr_.find(bad.string() + ": "), std::string::npos) << stderr_;
    EXPECT_NE(stderr_.find(" must be an integer in ["), std::string::npos) << stderr_;
    EXPECT_EQ(std::count(stderr_.begin(), stderr_.end(), '\n'), 1) << stderr_;
  }
}

}  // namespace
}  // namespace posecompass
