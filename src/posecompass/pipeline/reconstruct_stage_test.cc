// The run's reconstruct stage: with reconstruct.enabled the splat comes from
// the training frames and every later stage reads it; a rerun skips it; a
// stale checkpoint is discarded; a config with both a splat and
// reconstruction is refused.
#include <gtest/gtest.h>

#include <filesystem>

#include "posecompass/pipeline/run_pipeline.h"
#include "posecompass/pipeline/synthetic_dataset.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"
#include "posecompass/util/temp_folder.h"

namespace posecompass {
namespace {

RunConfig ReconstructingConfig(const TempFolder& root, const SyntheticDatasetFiles& files) {
  RunConfig config;
  config.work = root / "work";
  config.train = files.dataset;
  config.predictions = files.train_predictions;
  config.camera = files.camera;
  config.reconstruct.enabled = true;
  config.reconstruct.options.iterations = 120;
  config.reconstruct.options.sh_degree = 1;
  config.reconstruct.init_options.mode = InitMode::kRandom;
  config.reconstruct.init_options.random_points = 1500;
  config.candidates.pool_size = 60;
  config.observability.scoring_width = 32;
  config.select.k = 6;
  config.render.views = 1;
  config.report = false;
  return config;
}

TEST(ReconstructStageTest, TrainsTheSplatThatLaterStagesRead) {
  const TempFolder root("reconstruct_stage_test");
  SyntheticDatasetOptions data;
  data.train_frames = 16;
  data.test_frames = 4;
  const SyntheticDatasetFiles files = WriteSyntheticSevenScenes(root / "input", data);
  const RunConfig config = ReconstructingConfig(root, files);
  // A stale checkpoint of some other run: discarded with a warning.
  CreateDirectories(config.work);
  WriteFileAtomic(config.work / "reconstruction.checkpoint", "not a checkpoint");

  const PipelineSummary first = RunPipeline(config);
  ASSERT_NE(first.Find("reconstruct"), nullptr);
  EXPECT_EQ(first.Find("reconstruct")->outcome, StageOutcome::kRan);
  const GaussianScene scene = ReadScene(config.work / "reconstruction.ply");
  EXPECT_GT(scene.size(), 100u);
  EXPECT_FALSE(std::filesystem::exists(config.work / "reconstruction.checkpoint"));
  // f_gs was scored on the reconstruction, and the selections were rendered from it.
  const std::string scores = ReadTextFile(config.work / "scores.csv");
  EXPECT_NE(scores.substr(0, scores.find('\n')).find("f_gs"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(config.work / "renders"));

  const PipelineSummary second = RunPipeline(config);
  EXPECT_EQ(second.Find("reconstruct")->outcome, StageOutcome::kSkipped);
  EXPECT_EQ(second.Find("score")->outcome, StageOutcome::kSkipped);

  // A setting of the reconstruction reruns it and what reads its splat.
  RunConfig more = config;
  more.reconstruct.options.iterations = 100;
  const PipelineSummary third = RunPipeline(more);
  EXPECT_EQ(third.Find("reconstruct")->outcome, StageOutcome::kRan);
  EXPECT_EQ(third.Find("candidates")->outcome, StageOutcome::kSkipped);
  EXPECT_EQ(third.Find("score")->outcome, StageOutcome::kRan);
}

TEST(ReconstructStageTest, AConfigThatReconstructsChecksAsIfItHadTheSplat) {
  // The regressor stages and f_gs ablations need a splat: the reconstruction is one.
  const TempFolder root("reconstruct_stage_check");
  RunConfig config;
  config.work = root / "work";
  config.train = root / "train";
  config.model.enabled = true;
  config.select.strategies = {Strategy::kNone, Strategy::kGs};
  EXPECT_THROW(config.Check(), InputError);
  config.reconstruct.enabled = true;
  EXPECT_NO_THROW(config.Check());
  EXPECT_EQ(ParseRunConfig(RunConfigJson(config), "written").reconstruct.enabled, true);
}

TEST(ReconstructStageTest, ASplatAndReconstructionTogetherAreRefused) {
  const TempFolder root("reconstruct_stage_conflict");
  RunConfig config;
  config.work = root / "work";
  config.train = root / "train";
  config.splat = root / "scene.ply";
  config.reconstruct.enabled = true;
  try {
    config.WithReconstruction();
    config.Check();
    FAIL() << "accepted a splat with reconstruct.enabled";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("reconstruct.enabled"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace posecompass
