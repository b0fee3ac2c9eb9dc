// The regressor stages of run: the arms a config asks for, the real-data
// subset, and a whole run on a small generated 7-Scenes dataset with its own
// splat (baseline -> zero-shot -> ... -> align -> fine-tune per arm -> eval),
// rerun, partial rerun and a given baseline.
#include "posecompass/experiment/regressor_stages.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "posecompass/io/dataset.h"
#include "posecompass/io/pose_table.h"
#include "posecompass/pipeline/synthetic_dataset.h"
#include "posecompass/ranking/score_table.h"
#include "posecompass/regressor/image/pose_regressor.h"
#include "posecompass/regressor/map_relative/map_regressor.h"
#include "posecompass/regressor/map_relative/map_store.h"
#include "posecompass/regressor/map_relative/map_test_util.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

Json ReadJson(const fs::path& path) { return Json::parse(ReadTextFile(path)); }

std::vector<std::string> Labels(const std::vector<FinetuneArm>& arms) {
  std::vector<std::string> labels;
  for (const FinetuneArm& arm : arms) labels.push_back(arm.label);
  return labels;
}

RunConfig ArmsConfig() {
  RunConfig config;
  config.train = "unused";
  config.splat = "unused.ply";
  config.model.enabled = true;
  config.select.strategies = {Strategy::kNone, Strategy::kRandom, Strategy::kPoseCompass};
  return config;
}

TEST(FinetuneArms, OneArmPerStrategyByDefault) {
  const auto arms = FinetuneArms(ArmsConfig());
  EXPECT_EQ(Labels(arms), (std::vector<std::string>{"none", "random", "posecompass"}));
  EXPECT_EQ(arms[0].strategy, Strategy::kNone);
  EXPECT_TRUE(arms[2].aligned);
}

TEST(FinetuneArms, BudgetsFractionsAndRawRendersNameTheirArms) {
  RunConfig config = ArmsConfig();
  config.finetune.budgets = {0.5, 2};
  config.finetune.real_fractions = {0.2, 1};
  config.finetune.raw = true;
  const auto labels = Labels(FinetuneArms(config));
  // none: one arm per fraction; each synthetic strategy: fractions x budgets x {aligned, raw}.
  EXPECT_EQ(labels.size(), 2u + 2u * (2u * 2u * 2u));
  EXPECT_EQ(labels[0], "none-real0.2");
  EXPECT_EQ(labels[1], "none-real1");
  EXPECT_EQ(labels[2], "random-k0.5-real0.2");
  EXPECT_EQ(labels[3], "random-raw-k0.5-real0.2");
  EXPECT_EQ(labels.back(), "posecompass-raw-k2-real1");
  // Without alignment a raw arm would repeat the aligned one.
  config.align.method = AlignMethod::kNone;
  EXPECT_EQ(FinetuneArms(config).size(), 2u + 2u * (2u * 2u));
}

TEST(RealSubset, IsASeededSortedSubsetOfTheAskedSize) {
  const auto all = RealSubset(10, 1.0, 3);
  EXPECT_EQ(all, (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9}));
  const auto fifth = RealSubset(100, 0.2, 3);
  ASSERT_EQ(fifth.size(), 20u);
  EXPECT_TRUE(std::is_sorted(fifth.begin(), fifth.end()));
  EXPECT_EQ(std::adjacent_find(fifth.begin(), fifth.end()), fifth.end());
  EXPECT_EQ(fifth, RealSubset(100, 0.2, 3));
  EXPECT_NE(fifth, RealSubset(100, 0.2, 4));
  EXPECT_EQ(RealSubset(3, 0.01, 0).size(), 1u);  // never empty
}

TEST(RegressorHooks, NoStagesWithoutTheModel) {
  RunConfig config = ArmsConfig();
  config.model.enabled = false;
  config.select.strategies = {Strategy::kRandom};
  const RunHooks hooks = RegressorHooks(config);
  EXPECT_TRUE(hooks.early_stages.empty());
  EXPECT_TRUE(hooks.extra_stages.empty());
}

TEST(RegressorHooks, NoneNeedsTheModelAndSyntheticStrategiesNeedASplat) {
  RunConfig config = ArmsConfig();
  config.model.enabled = false;
  EXPECT_THROW(config.Check(), InputError);
  config = ArmsConfig();
  config.splat.clear();
  EXPECT_THROW(config.Check(), InputError);
  config.select.strategies = {Strategy::kNone};
  // The map-relative regressor's coordinate targets come from the splat.
  config.model.kind = RegressorKind::kMapRelative;
  EXPECT_THROW(config.Check(), InputError);
  config.model.kind = RegressorKind::kImage;
  EXPECT_NO_THROW(config.Check());
  config = ArmsConfig();
  config.finetune.real_fractions = {0.0};
  EXPECT_THROW(config.Check(), InputError);
  // An unknown alignment method fails when the config is read.
  EXPECT_THROW(ParseRunConfig({{"train", "t"}, {"align", {{"method", "difix"}}}}, "config.json"),
               InputError);
}

// The settings each stage records in the manifest (a change reruns it) for
// three configs (the map-relative kind with its defaults and with each of its
// options set, the image kind), pinned: a work folder of an unchanged config
// is never rerun by a change that should not change what it computes.
// (The report's version moved to 2 when it gained the coverage sections:
// only the report stage of an existing work folder reruns.)
TEST(StageSettings, StayTheSameForAnUnchangedConfig) {
  const Json base = {{"train", "unused"},
                     {"splat", "unused.ply"},
                     {"select", {{"strategies", {"none", "random", "posecompass"}}}},
                     {"model", {{"enabled", true}, {"threads", 2}}}};
  Json map_options = base;
  map_options["select"]["strategies"] = {"none"};
  map_options["model"].update({{"head", "head.pt"},
                               {"coordinates", "patch-index"},
                               {"coordinate_width", 48},
                               {"coordinate_epochs", 7},
                               {"coordinate_batch_size", 3},
                               {"coordinate_learning_rate", 0.004},
                               {"coordinate_refine_epochs", 9},
                               {"coordinate_refine_learning_rate", 0.005},
                               {"refine_frames", 3}});
  Json image = base;
  image["model"]["regressor"] = "image";
  std::string settings;
  for (const Json& json : {base, map_options, image}) {
    const RunConfig config = ParseRunConfig(json, "config.json");
    for (const Stage& stage : BuildRunStages(config, RegressorHooks(config))) {
      settings += stage.name + " " + stage.settings.dump() + "\n";
    }
  }
  // Written by the code before RunConfig::Model held MapTrainingOptions.
  const std::string expected = R"(dataset {"train":"unused","train_format":"auto"}
baseline {"given":"","model":{"regressor":"map-relative","head":"","coordinates":"network","coordinate_width":96},"training":{"epochs":40,"batch_size":32,"learning_rate":0.001,"weight_decay":1e-05,"augment":true,"seed":0,"threads":2},"coordinate_epochs":40,"coordinate_batch_size":8,"coordinate_learning_rate":0.002,"coordinate_refine_epochs":60,"coordinate_refine_learning_rate":0.003,"refine_frames":5,"regressor":"map-relative"}
zero_shot {"model":{"regressor":"map-relative","head":"","coordinates":"network","coordinate_width":96},"source":"pretrained head"}
candidates {"pool_size":10000,"per_pose":0,"max_translation":0.2,"max_rotation_deg":10.0,"box_margin":0.2,"seed":0}
score {"knn":32,"lambda":1.0,"diff_bandwidth":null,"allow_missing_predictions":false,"difficulty":true,"observability":true,"drop_invalid":false,"scoring_width":160,"gs_offset":0.02,"gs_offset_deg":2.0}
select {"k":0,"largest_budget":1.0,"strategies":["random","posecompass"],"alpha":1.5,"beta":1.0,"gamma":2.0,"max_per_source":0,"seed":0}
render {"width":0,"views":3,"drop_invalid":false,"scoring_width":160,"gs_offset":0.02,"gs_offset_deg":2.0}
align {"method":"reinhard","strategies":["random","posecompass"],"max_pairs":200,"lambda":1.0,"seed":0}
finetune-none {"strategy":"none","aligned":false,"align":"none","budget":0.0,"k":0,"real_fraction":1.0,"training":{"epochs":5,"batch_size":32,"learning_rate":0.0001,"weight_decay":1e-05,"augment":false,"seed":0,"threads":2}}
finetune-random {"strategy":"random","aligned":true,"align":"reinhard","budget":1.0,"k":0,"real_fraction":1.0,"training":{"epochs":5,"batch_size":32,"learning_rate":0.0001,"weight_decay":1e-05,"augment":false,"seed":0,"threads":2}}
finetune-posecompass {"strategy":"posecompass","aligned":true,"align":"reinhard","budget":1.0,"k":0,"real_fraction":1.0,"training":{"epochs":5,"batch_size":32,"learning_rate":0.0001,"weight_decay":1e-05,"augment":false,"seed":0,"threads":2}}
eval {"labels":["baseline","none","none-pnp","posecompass","posecompass-pnp","random","random-pnp","ransac-pnp"],"allow_missing_predictions":false}
report {"strategies":["none","random","posecompass"],"version":2}
dataset {"train":"unused","train_format":"auto"}
baseline {"given":"","model":{"regressor":"map-relative","head":"head.pt","coordinates":"patch-index","coordinate_width":48},"training":{"epochs":40,"batch_size":32,"learning_rate":0.001,"weight_decay":1e-05,"augment":true,"seed":0,"threads":2},"coordinate_epochs":7,"coordinate_batch_size":3,"coordinate_learning_rate":0.004,"coordinate_refine_epochs":9,"coordinate_refine_learning_rate":0.005,"refine_frames":3,"regressor":"map-relative"}
zero_shot {"model":{"regressor":"map-relative","head":"head.pt","coordinates":"patch-index","coordinate_width":48},"source":"pretrained head"}
candidates {"pool_size":10000,"per_pose":0,"max_translation":0.2,"max_rotation_deg":10.0,"box_margin":0.2,"seed":0}
score {"knn":32,"lambda":1.0,"diff_bandwidth":null,"allow_missing_predictions":false,"difficulty":true,"observability":true,"drop_invalid":false,"scoring_width":160,"gs_offset":0.02,"gs_offset_deg":2.0}
select {"k":0,"largest_budget":1.0,"strategies":[],"alpha":1.5,"beta":1.0,"gamma":2.0,"max_per_source":0,"seed":0}
finetune-none {"strategy":"none","aligned":false,"align":"none","budget":0.0,"k":0,"real_fraction":1.0,"training":{"epochs":5,"batch_size":32,"learning_rate":0.0001,"weight_decay":1e-05,"augment":false,"seed":0,"threads":2}}
eval {"labels":["baseline","none","none-pnp","ransac-pnp"],"allow_missing_predictions":false}
report {"strategies":["none"],"version":2}
dataset {"train":"unused","train_format":"auto"}
baseline {"given":"","model":{"input_width":128,"input_height":96,"head_hidden":256,"backbone":""},"training":{"epochs":40,"batch_size":32,"learning_rate":0.001,"weight_decay":1e-05,"augment":true,"seed":0,"threads":2}}
zero_shot {"model":{"input_width":128,"input_height":96,"head_hidden":256,"backbone":""},"training":{"epochs":40,"batch_size":32,"learning_rate":0.001,"weight_decay":1e-05,"augment":true,"seed":0,"threads":2},"folds":5,"fold_block":50}
candidates {"pool_size":10000,"per_pose":0,"max_translation":0.2,"max_rotation_deg":10.0,"box_margin":0.2,"seed":0}
score {"knn":32,"lambda":1.0,"diff_bandwidth":null,"allow_missing_predictions":false,"difficulty":true,"observability":true,"drop_invalid":false,"scoring_width":160,"gs_offset":0.02,"gs_offset_deg":2.0}
select {"k":0,"largest_budget":1.0,"strategies":["random","posecompass"],"alpha":1.5,"beta":1.0,"gamma":2.0,"max_per_source":0,"seed":0}
render {"width":0,"views":3,"drop_invalid":false,"scoring_width":160,"gs_offset":0.02,"gs_offset_deg":2.0}
align {"method":"reinhard","strategies":["random","posecompass"],"max_pairs":200,"lambda":1.0,"seed":0}
finetune-none {"strategy":"none","aligned":false,"align":"none","budget":0.0,"k":0,"real_fraction":1.0,"training":{"epochs":5,"batch_size":32,"learning_rate":0.0001,"weight_decay":1e-05,"augment":false,"seed":0,"threads":2}}
finetune-random {"strategy":"random","aligned":true,"align":"reinhard","budget":1.0,"k":0,"real_fraction":1.0,"training":{"epochs":5,"batch_size":32,"learning_rate":0.0001,"weight_decay":1e-05,"augment":false,"seed":0,"threads":2}}
finetune-posecompass {"strategy":"posecompass","aligned":true,"align":"reinhard","budget":1.0,"k":0,"real_fraction":1.0,"training":{"epochs":5,"batch_size":32,"learning_rate":0.0001,"weight_decay":1e-05,"augment":false,"seed":0,"threads":2}}
eval {"labels":["baseline","none","posecompass","random"],"allow_missing_predictions":false}
report {"strategies":["none","random","posecompass"],"version":2}
)";
  EXPECT_EQ(settings, expected);
}

TEST(FinetuneArms, OraclesFollowTheStrategiesWithTheirOwnSets) {
  RunConfig config = ArmsConfig();
  config.oracle.enabled = true;
  EXPECT_EQ(Labels(FinetuneArms(config)),
            (std::vector<std::string>{"none", "random", "posecompass", "oracle-splat"}));
  config.oracle.ground_truth = "truth.ply";
  config.finetune.budgets = {0.5, 2};
  config.finetune.raw = true;
  const auto arms = FinetuneArms(config);
  // Budgets do not multiply the oracles (they take every test pose, up to the
  // largest K); raw applies to the aligned oracle only.
  ASSERT_EQ(arms.size(), 1u + 2u * (2u * 2u) + 3u);
  const FinetuneArm& splat = arms[arms.size() - 3];
  EXPECT_EQ(splat.label, "oracle-splat");
  EXPECT_EQ(splat.source, "oracle-splat");
  EXPECT_TRUE(splat.aligned);
  EXPECT_DOUBLE_EQ(splat.budget, 2.0);
  EXPECT_EQ(arms[arms.size() - 2].label, "oracle-splat-raw");
  EXPECT_FALSE(arms[arms.size() - 2].aligned);
  EXPECT_EQ(arms.back().label, "oracle");
  EXPECT_EQ(arms.back().source, "oracle");
  EXPECT_FALSE(arms.back().aligned);  // ground-truth renders, unaligned as always
  EXPECT_EQ(arms[1].source, "random");
  // Off without the regressor stages, and a ground truth alone is refused.
  RunConfig no_model = ArmsConfig();
  no_model.model.enabled = false;
  no_model.select.strategies = {Strategy::kRandom};
  no_model.oracle.enabled = true;
  EXPECT_THROW(no_model.Check(), InputError);
  RunConfig truth_only = ArmsConfig();
  truth_only.oracle.ground_truth = "truth.ply";
  EXPECT_THROW(truth_only.Check(), InputError);
}

class ExperimentRunTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new TempFolder("experiment_test");
    SyntheticDatasetOptions options;
    options.train_frames = 24;
    options.test_frames = 8;
    files_ = new SyntheticDatasetFiles(WriteSyntheticSevenScenes(*root_ / "input", options));
  }
  static void TearDownTestSuite() {
    delete root_;
    delete files_;
  }

  static RunConfig Config(const std::string& work) {
    RunConfig config;
    config.work = *root_ / work;
    config.train = files_->dataset;
    config.splat = files_->splat;
    config.camera = files_->camera;
    config.candidates.pool_size = 80;
    config.observability.scoring_width = 32;
    config.observability.threads = 2;
    config.select.strategies = {Strategy::kNone, Strategy::kRandom, Strategy::kPoseCompass};
    config.render.threads = 2;
    config.render.views = 1;
    config.model.enabled = true;
    config.model.kind = RegressorKind::kImage;
    config.model.network.input_width = 32;
    config.model.network.input_height = 24;
    config.model.network.head_hidden = 16;
    config.model.training.epochs = 2;
    config.model.training.batch_size = 8;
    config.model.folds.folds = 2;
    config.model.folds.block_size = 4;
    config.model.fold_epochs = 1;
    config.model.training.threads = 2;
    config.finetune.training.epochs = 1;
    config.finetune.training.batch_size = 8;
    config.finetune.budgets = {0.5, 1.0};
    return config;
  }

  // Config(work) with the map-relative kind and a small untrained head (8x6
  // cells, a 64x48 input) beside the work folders.
  static RunConfig MapConfig(const std::string& work) {
    RunConfig config = Config(work);
    config.model.kind = RegressorKind::kMapRelative;
    config.model.map_relative.head = *root_ / "small_head.pt";
    if (!fs::exists(config.model.map_relative.head)) {
      MapPoseHeadModel::Create(SmallMapHead(8, 6, 16), 1).Save(config.model.map_relative.head);
    }
    config.model.map_relative.width = 16;
    config.model.map_relative.training.epochs = 2;
    config.finetune.budgets = {1.0};
    return config;
  }

  static TempFolder* root_;
  static SyntheticDatasetFiles* files_;
};

TempFolder* ExperimentRunTest::root_ = nullptr;
SyntheticDatasetFiles* ExperimentRunTest::files_ = nullptr;

TEST_F(ExperimentRunTest, RunsEveryArmFromOneBaselineAndResumes) {
  const RunConfig config = Config("work");
  const PipelineSummary first = RunExperiment(config);
  EXPECT_EQ(first.Skipped(), 0u);
  for (const char* stage : {"baseline",
                            "zero_shot",
                            "align",
                            "finetune-none",
                            "finetune-random-k0.5",
                            "finetune-posecompass-k1",
                            "eval",
                            "report"}) {
    EXPECT_NE(first.Find(stage), nullptr) << stage;
  }
  // Zero-shot predictions name every training frame and feed f_diff.
  const PoseTable train = ReadPoseTable(config.work / "train.csv");
  EXPECT_EQ(ReadPoseTable(config.work / "zero_shot.csv").names, train.names);
  const ScoreTable scores = ReadScoreTable(config.work / "scores.csv");
  ASSERT_FALSE(scores.raw[kDifficulty].empty());
  EXPECT_TRUE(scores.raw[kDifficulty][0].has_value());

  const Json eval = ReadJson(config.work / "eval.json");
  for (const char* label :
       {"baseline", "none", "random-k0.5", "random-k1", "posecompass-k0.5", "posecompass-k1"}) {
    ASSERT_TRUE(eval.contains(label)) << label;
    EXPECT_EQ(eval[label]["count"].get<int>(), 8) << label;
  }
  // K = budget * N synthetic frames on top of all 24 real ones.
  const Json half = ReadJson(config.work / "finetune/posecompass-k0.5.json");
  EXPECT_EQ(half["real_frames"].get<int>(), 24);
  EXPECT_EQ(half["synthetic_frames"].get<int>(), 12);
  EXPECT_EQ(ReadJson(config.work / "finetune/random-k1.json")["synthetic_frames"].get<int>(), 24);
  EXPECT_EQ(ReadJson(config.work / "finetune/none.json")["synthetic_frames"].get<int>(), 0);
  EXPECT_EQ(ReadJson(config.work / "finetune/none.json")["align"], "none");
  EXPECT_EQ(half["align"], "reinhard");
  // Every fine-tune starts from the same baseline and leaves its backbone bit for bit.
  const PoseRegressor baseline = PoseRegressor::Load(config.work / "models/baseline.pt");
  for (const char* label : {"none", "posecompass-k1"}) {
    const PoseRegressor tuned =
        PoseRegressor::Load(config.work / "models" / (std::string(label) + ".pt"));
    const auto a = baseline.BackboneState();
    const auto b = tuned.BackboneState();
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].bytes, b[i].bytes) << a[i].name;
    EXPECT_NE(baseline.HeadState()[0].bytes, tuned.HeadState()[0].bytes) << label;
  }
  // The aligned renders keep the selection's names and count.
  EXPECT_EQ(ReadDataset(config.work / "aligned/posecompass").frames.size(), 24u);
  // The report lists every arm.
  const Json results = ReadJson(config.work / "results.json");
  EXPECT_TRUE(results["finetune"].contains("posecompass-k0.5"));
  EXPECT_EQ(results["eval"].size(), eval.size());

  // A rerun skips everything; a new fine-tune setting reruns only the fine-tunes and what follows.
  EXPECT_EQ(RunExperiment(config).Ran(), 1u);  // dataset always runs
  RunConfig changed = config;
  changed.finetune.training.epochs = 2;
  const PipelineSummary partial = RunExperiment(changed);
  EXPECT_EQ(partial.Find("baseline")->outcome, StageOutcome::kSkipped);
  EXPECT_EQ(partial.Find("zero_shot")->outcome, StageOutcome::kSkipped);
  EXPECT_EQ(partial.Find("score")->outcome, StageOutcome::kSkipped);
  EXPECT_EQ(partial.Find("align")->outcome, StageOutcome::kSkipped);
  EXPECT_EQ(partial.Find("finetune-none")->outcome, StageOutcome::kRan);
  EXPECT_EQ(partial.Find("finetune-posecompass-k1")->outcome, StageOutcome::kRan);
}

// The oracles go through render, align, fine-tune, predict and eval like the
// strategies, beside a diverse selection.
TEST_F(ExperimentRunTest, OraclesAreArmsOfTheRunAndResume) {
  RunConfig config = Config("work-oracle");
  config.select.strategies = {Strategy::kNone, Strategy::kPoseCompassDiverse};
  config.finetune.budgets = {1.0};
  config.oracle.enabled = true;
  config.oracle.ground_truth = files_->splat;  // the synthetic scene stands in for a ground truth
  const PipelineSummary first = RunExperiment(config);
  for (const char* stage :
       {"finetune-posecompass-diverse", "finetune-oracle-splat", "finetune-oracle", "eval"}) {
    ASSERT_NE(first.Find(stage), nullptr) << stage;
  }
  // Every test pose, rendered into its own folder; only oracle-splat is aligned.
  const ScoreTable oracle = ReadScoreTable(config.work / "selected/oracle-splat.csv");
  const PoseTable test = ReadPoseTable(config.work / "test.csv");
  ASSERT_EQ(oracle.size(), test.size());
  EXPECT_EQ(oracle.sources, test.names);
  EXPECT_EQ(ReadDataset(config.work / "renders/oracle").frames.size(), 8u);
  EXPECT_EQ(ReadDataset(config.work / "aligned/oracle-splat").frames.size(), 8u);
  EXPECT_FALSE(fs::exists(config.work / "aligned/oracle"));
  const Json eval = ReadJson(config.work / "eval.json");
  for (const char* label : {"oracle-splat", "oracle", "posecompass-diverse"}) {
    ASSERT_TRUE(eval.contains(label)) << label;
    EXPECT_EQ(eval[label]["count"].get<int>(), 8) << label;
  }
  const Json splat = ReadJson(config.work / "finetune/oracle-splat.json");
  EXPECT_EQ(splat["synthetic_frames"].get<int>(), 8);
  EXPECT_EQ(splat["real_frames"].get<int>(), 24);
  EXPECT_EQ(splat["align"], "reinhard");
  EXPECT_EQ(ReadJson(config.work / "finetune/oracle.json")["align"], "none");
  const Json results = ReadJson(config.work / "results.json");
  EXPECT_TRUE(results["strategies"]["oracle"]["oracle"].get<bool>());
  EXPECT_TRUE(results["strategies"]["posecompass-diverse"]["sources"].is_object());
  // A rerun skips everything.
  EXPECT_EQ(RunExperiment(config).Ran(), 1u);
}

TEST_F(ExperimentRunTest, AGivenBaselineAndPredictionsSkipTrainingAndZeroShot) {
  RunConfig trained = Config("trained");
  trained.select.strategies = {Strategy::kNone};
  trained.model.zero_shot = false;
  trained.finetune.budgets = {1.0};
  RunExperiment(trained);
  RunConfig config = Config("given");
  config.model.baseline = trained.work / "models/baseline.pt";
  config.predictions = files_->train_predictions;
  config.select.strategies = {Strategy::kRandom, Strategy::kPoseCompass};
  config.finetune.budgets = {1.0};
  config.finetune.real_fractions = {0.5};
  config.align.method = AlignMethod::kHistogram;
  const PipelineSummary summary = RunExperiment(config);
  EXPECT_EQ(summary.Find("zero_shot"), nullptr);
  EXPECT_FALSE(fs::exists(config.work / "models/baseline.pt"));
  const Json info = ReadJson(config.work / "finetune/posecompass.json");
  EXPECT_EQ(info["real_frames"].get<int>(), 12);
  EXPECT_EQ(info["synthetic_frames"].get<int>(), 24);
  EXPECT_EQ(info["align"], "histogram");
  // The given baseline's own predictions are evaluated too, identical to the trained run's.
  EXPECT_EQ(ReadTextFile(config.work / "predictions/baseline.csv"),
            ReadTextFile(trained.work / "predictions/baseline.csv"));
}

// The map-relative kind end to end, with a small untrained head (8x6 cells,
// a 64x48 input): the coordinate network trains on the splat's depth, the
// zero-shot difficulty is the head's, RANSAC-PnP is evaluated beside it.
TEST_F(ExperimentRunTest, MapRelativeRunsWithItsPnpRowAndZeroShotHead) {
  RunConfig config = MapConfig("map_work");
  const PipelineSummary summary = RunExperiment(config);
  EXPECT_EQ(summary.Skipped(), 0u);
  EXPECT_EQ(ReadModelKind(config.work / "models/baseline.pt"), "map-relative");
  EXPECT_EQ(ReadModelKind(config.work / "models/random.pt"), "map-relative");
  EXPECT_EQ(ReadPoseTable(config.work / "zero_shot.csv").size(),
            ReadPoseTable(config.work / "train.csv").size());
  const Json eval = ReadJson(config.work / "eval.json");
  for (const char* label : {"baseline",
                            "ransac-pnp",
                            "none",
                            "random",
                            "posecompass",
                            "none-pnp",
                            "random-pnp",
                            "posecompass-pnp"}) {
    EXPECT_TRUE(eval.contains(label)) << label;
  }
  // head leaves the maps as the baseline's: the same RANSAC-PnP poses.
  EXPECT_EQ(ReadTextFile(config.work / "predictions/random-pnp.csv"),
            ReadTextFile(config.work / "predictions/ransac-pnp.csv"));
  const Json baseline = ReadJson(config.work / "finetune/baseline.json");
  EXPECT_GT(baseline["coordinates"]["test_median_error_m"].get<double>(), 0.0);
  EXPECT_EQ(baseline["regressor"], "map-relative");
  EXPECT_EQ(baseline["coordinates"]["source"], "network");
  // A rerun finds every stage done.
  EXPECT_EQ(RunExperiment(config).Ran(), 1u);  // dataset always runs
  // --adapt map reruns the fine-tunes (not the baseline): the synthetic
  // frames reach the maps, so PnP on them moves off the baseline's.
  config.finetune.adapt = AdaptMode::kMap;
  const PipelineSummary adapted = RunExperiment(config);
  EXPECT_EQ(adapted.Find("baseline")->outcome, StageOutcome::kSkipped);
  EXPECT_EQ(adapted.Find("finetune-random")->outcome, StageOutcome::kRan);
  const Json random = ReadJson(config.work / "finetune/random.json");
  EXPECT_EQ(random["adapt"]["mode"], "map");
  EXPECT_EQ(random["adapt"]["frames_added"].get<int>(), random["synthetic_frames"].get<int>());
  EXPECT_NE(ReadTextFile(config.work / "predictions/random-pnp.csv"),
            ReadTextFile(config.work / "predictions/ransac-pnp.csv"));
  config.finetune.adapt = AdaptMode::kHead;
  // The patch index instead of the network: the baseline runs again, with it.
  config.model.map_relative.source = CoordinateSource::kPatchIndex;
  const PipelineSummary indexed = RunExperiment(config);
  ASSERT_NE(indexed.Find("baseline"), nullptr);
  EXPECT_EQ(indexed.Find("baseline")->outcome, StageOutcome::kRan);
  EXPECT_EQ(ReadJson(config.work / "finetune/baseline.json")["coordinates"]["source"],
            "patch-index");
  EXPECT_EQ(MapRegressor::Load(config.work / "models/random.pt").info().coordinates.source,
            CoordinateSource::kPatchIndex);
}

// The map-relative baseline trains on the camera of work/camera.json: another
// --camera trains it again, and the zero-shot difficulty and the fine-tune
// that start from it follow instead of keeping results of the old camera.
TEST_F(ExperimentRunTest, AChangedCameraTrainsTheMapBaselineAgain) {
  RunConfig config = MapConfig("map_camera");
  config.select.strategies = {Strategy::kNone};
  const PipelineSummary first = RunExperiment(config);
  EXPECT_EQ(first.Skipped(), 0u);
  Intrinsics camera = ReadCamera(files_->camera);
  camera.fx *= 1.05;
  config.camera = *root_ / "camera_fx105.json";
  WriteCameraJson(config.camera, camera);
  const PipelineSummary changed = RunExperiment(config);
  for (const char* stage : {"baseline", "zero_shot", "score", "finetune-none", "eval"}) {
    ASSERT_NE(changed.Find(stage), nullptr) << stage;
    EXPECT_EQ(changed.Find(stage)->outcome, StageOutcome::kRan) << stage;
  }
  EXPECT_EQ(changed.Find("candidates")->outcome, StageOutcome::kSkipped);
}

// The head-only fine-tunes read the baseline's stored maps: the store is an
// output of the baseline and an input of each of them, so another store (a
// baseline trained again) runs them again; a broken one is refused naming it.
TEST_F(ExperimentRunTest, TheStoredMapsAreAnInputOfTheHeadFineTunes) {
  RunConfig config = MapConfig("map_store");
  config.select.strategies = {Strategy::kNone};
  const PipelineSummary first = RunExperiment(config);
  EXPECT_EQ(first.Skipped(), 0u);
  const fs::path path = config.work / "models/baseline_maps.bin";
  MapStore store = ReadMapStore(path);
  EXPECT_EQ(store.train.size(), ReadPoseTable(config.work / "train.csv").size());
  EXPECT_EQ(store.test.size(), ReadPoseTable(config.work / "test.csv").size());
  const Json baseline = ReadJson(config.work / "finetune/baseline.json");
  EXPECT_EQ(baseline["map_store"]["train_frames"].get<size_t>(), store.train.size());
  store.train.maps[0].points[0].x() += 1.0f;
  WriteMapStore(path, store);
  const PipelineSummary changed = RunExperiment(config);
  EXPECT_EQ(changed.Find("baseline")->outcome, StageOutcome::kSkipped);
  EXPECT_EQ(changed.Find("finetune-none")->outcome, StageOutcome::kRan);
  WriteFileAtomic(path, ReadTextFile(path).substr(0, 100));
  try {
    RunExperiment(config);
    ADD_FAILURE() << "a truncated store was read";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path.string() + ": ", 0), 0u) << e.what();
  }
  // frames and map compute the arm's own maps: the store is none of their inputs.
  config.finetune.adapt = AdaptMode::kFrames;
  for (const Stage& stage : RegressorHooks(config).extra_stages) {
    if (stage.name != "finetune-none") continue;
    for (const fs::path& input : stage.inputs) EXPECT_NE(input, path);
  }
}

// --pose supported: the baseline's and every fine-tune's row take each frame's
// pose from the head's row or the RANSAC-PnP row (the same maps), and the
// stages that write those rows run again; head leaves them as they were.
TEST_F(ExperimentRunTest, TheSupportedPoseTakesEachFramesPoseFromTheHeadOrPnp) {
  RunConfig config = MapConfig("pose_choice");
  config.select.strategies = {Strategy::kNone};
  RunExperiment(config);
  const auto read = [&](const std::string& label) {
    return ReadPoseTable(config.work / ("predictions/" + label + ".csv"));
  };
  const PoseTable head = read("none");
  const PoseTable pnp = read("none-pnp");
  const PoseTable baseline_head = read("baseline");
  config.model.pose = PoseChoice::kSupported;
  const PipelineSummary chosen = RunExperiment(config);
  for (const char* stage : {"baseline", "finetune-none", "eval"}) {
    EXPECT_EQ(chosen.Find(stage)->outcome, StageOutcome::kRan) << stage;
  }
  const PoseTable supported = read("none");
  ASSERT_EQ(supported.names, head.names);
  int from_head = 0;
  for (size_t i = 0; i < supported.size(); ++i) {
    const bool is_head = supported.poses[i].translation == head.poses[i].translation;
    EXPECT_TRUE(is_head || supported.poses[i].translation == pnp.poses[i].translation) << i;
    from_head += is_head ? 1 : 0;
  }
  const Json info = ReadJson(config.work / "finetune/none.json");
  EXPECT_EQ(info["pose"]["choice"], "supported");
  EXPECT_EQ(info["pose"]["head_supported"].get<int>(), from_head);
  EXPECT_EQ(read("none-pnp").poses.size(), pnp.size());
  const PoseTable baseline = read("baseline");
  ASSERT_EQ(baseline.size(), baseline_head.size());
  config.model.pose = PoseChoice::kHead;
  RunExperiment(config);
  EXPECT_EQ(read("none").poses[0].translation, head.poses[0].translation);
  EXPECT_EQ(read("baseline").poses[0].translation, baseline_head.poses[0].translation);
}

}  // namespace
}  // namespace posecompass
