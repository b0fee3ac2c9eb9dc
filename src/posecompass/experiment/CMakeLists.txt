# The regressor's stages of `posecompass run` (baseline, zero-shot difficulty,
# align, fine-tune, predict), on top of the pipeline; no libtorch header here.
pc_add_module(experiment
  SOURCES regressor_stages.cc
  DEPS posecompass_pipeline posecompass_align posecompass_regressor posecompass_regressor_common
       posecompass_regressor_image posecompass_regressor_map_relative posecompass_ranking posecompass_io
       posecompass_util nlohmann_json::nlohmann_json spdlog::spdlog)
pc_add_test(experiment_test
  SOURCES regressor_stages_test.cc capture_run_test.cc
  DEPS posecompass_experiment posecompass_pipeline posecompass_regressor_image posecompass_image
       posecompass_regressor_map_relative posecompass_ranking
       posecompass_io posecompass_util)
pc_test_cost(15 ExperimentRunTest.MapRelativeRunsWithItsPnpRowAndZeroShotHead)
