// The stages of `posecompass run` (DESIGN §8) on the stage runner:
//
//   dataset    -> train.csv, test.csv (when eval runs), camera.json (with a splat)
//   reconstruct -> reconstruction.ply (with reconstruct.enabled: the splat of
//                 every later stage), reconstruction.json (its test-split
//                 PSNR / SSIM), reconstruction_views/ (test renders and frames)
//   [early stages from RunHooks, e.g. the baseline model and zero-shot predictions]
//   candidates -> candidates.csv
//   score      -> scores.csv (f_diff with predictions, f_nov, f_gs with a splat)
//   select     -> selected/<strategy>.csv for every strategy
//   render     -> renders/<strategy>/{poses.csv, camera.json, images/*.png},
//                 views/ (best and worst ranked candidates with their maps)
//   [extra stages from RunHooks, e.g. fine-tune and predict]
//   eval       -> eval.json (every predictions file given)
//   report     -> report.html, results.json
#pragma once

#include <map>
#include <string>
#include <vector>

#include "posecompass/geometry/pose.h"
#include "posecompass/geometry/scene_scale.h"
#include "posecompass/geometry/similarity.h"
#include "posecompass/pipeline/run_config.h"
#include "posecompass/pipeline/stage_runner.h"
#include "posecompass/scene/gaussians.h"

namespace posecompass {

// Where later stages plug in (the pose regressor's baseline, zero-shot
// difficulty, fine-tune and predict).
struct RunHooks {
  // Inserted after dataset and before candidates, in this order.
  std::vector<Stage> early_stages;
  // A pose CSV (relative to the work folder) of zero-shot predictions for the
  // training frames written by an early stage; score uses it for f_diff when
  // config.predictions is empty.
  std::string train_predictions;
  // Inserted after render (or select) and before eval, in this order.
  std::vector<Stage> extra_stages;
  // label -> pose CSV of test-split predictions, relative to the work folder,
  // written by an extra stage; evaluated by eval like config.eval.predictions.
  std::map<std::string, std::string> extra_predictions;
};

// Names of the files in the work folder.
namespace work_files {
inline constexpr const char* kTrain = "train.csv";
inline constexpr const char* kTest = "test.csv";
inline constexpr const char* kCamera = "camera.json";
inline constexpr const char* kReconstruction = kReconstructionFile;
inline constexpr const char* kReconstructionSummary = "reconstruction.json";
inline constexpr const char* kReconstructionViews = "reconstruction_views";  // test renders, frames
inline constexpr const char* kCandidates = "candidates.csv";
inline constexpr const char* kScores = "scores.csv";
inline constexpr const char* kSelected = "selected";  // <strategy>.csv inside
inline constexpr const char* kRenders = "renders";    // <strategy>/ inside
inline constexpr const char* kViews = "views";        // views.json and PNGs inside
inline constexpr const char* kEval = "eval.json";
// Every evaluated frame's errors: label -> {names, translation_cm, rotation_deg}.
inline constexpr const char* kEvalFrames = "eval_frames.json";
// The split's test-to-train coverage (eval/coverage.h), with each test frame's figures.
inline constexpr const char* kCoverage = "coverage.json";
inline constexpr const char* kReport = "report.html";
inline constexpr const char* kResults = "results.json";
}  // namespace work_files

// The config's splat (read with config.drop_invalid) and splat_from_world
// (identity when not given).
GaussianScene ReadSplat(const RunConfig& config);
Similarity SplatFromWorld(const RunConfig& config);

// Adds what a stage that reads the splat depends on to its inputs: the splat,
// splat_from_world (when given) and work/camera.json (the camera it is seen
// with); nothing when no splat is given.
void AddSplatInputs(const RunConfig& config, Stage* stage);

// The scale of the run's datasets (DESIGN §3 "Units"): of the training
// poses `train`, metric by the configured training format, else
// metres_per_unit or the candidate preset's typical extent.
SceneScale RunSceneScale(const RunConfig& config, const std::vector<Pose>& train);

// The stages for a config (checked), in run order.
std::vector<Stage> BuildRunStages(const RunConfig& config, const RunHooks& hooks = {});

// Builds the stages and runs them in config.work.
PipelineSummary RunPipeline(const RunConfig& config,
                            const PipelineOptions& options = {},
                            const RunHooks& hooks = {});

}  // namespace posecompass
