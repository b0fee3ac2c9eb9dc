// The configuration of `posecompass run` (docs/pipeline.md lists every field):
// a JSON file whose fields can each also be set by a flag. Paths in the file
// are relative to the file's folder; paths given as flags to the current folder.
//
// RunConfig is made of the modules' own option structs; RunConfigFields() is
// the one table of its fields (JSON key, flag, help, value, range), from which
// the reader, the writer, the flags of `run`, the range checks and the stage
// settings all come.
#pragma once

#include <filesystem>
#include <functional>
#include <initializer_list>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "posecompass/align/align_renders.h"
#include "posecompass/candidates/candidates.h"
#include "posecompass/eval/evaluation.h"
#include "posecompass/io/dataset.h"
#include "posecompass/observability/observability.h"
#include "posecompass/ranking/ranking.h"
#include "posecompass/ranking/selection.h"
#include "posecompass/reconstruct/trainer.h"
#include "posecompass/reconstruct/views.h"
#include "posecompass/regressor/common/regressor_options.h"

namespace posecompass {

// The splat the reconstruct stage writes, in the work folder.
inline constexpr const char* kReconstructionFile = "reconstruction.ply";

// The oracle arms (RunConfig::Oracle): names of their selected/<name>.csv,
// renders/<name>/ and fine-tunes, beside the strategies' (no strategy has them).
inline constexpr const char* kOracleSplatArm = "oracle-splat";
inline constexpr const char* kOracleArm = "oracle";

struct RunConfig {
  std::filesystem::path work = "work";  // the work folder
  std::filesystem::path train;          // training dataset (required)
  DatasetFormat train_format = DatasetFormat::kAuto;
  std::filesystem::path test;  // test dataset for eval (default: train, test split)
  DatasetFormat test_format = DatasetFormat::kAuto;
  // train's and test's split where the format has none of its own (COLMAP,
  // transforms.json): every Nth frame is test (DatasetOptions::test_every).
  int test_every = DatasetOptions::kDefaultTestEvery;
  std::filesystem::path predictions;       // zero-shot predictions for the training frames (f_diff)
  std::filesystem::path splat;             // 3DGS scene (f_gs and the render stage)
  std::filesystem::path splat_from_world;  // 4x4 similarity file; identity when empty
  bool drop_invalid = false;               // skip Gaussians with NaN/Inf
  std::filesystem::path camera;  // camera.json or a dataset with intrinsics (default: train)
  uint64_t seed = 0;             // candidates, the random strategy and every training
  // Metres per unit of the datasets' coordinates (DESIGN §3 "Units"); unset:
  // 1 for metric formats, else assumed from candidates.preset's typical
  // scene extent (geometry/scene_scale.h).
  std::optional<double> metres_per_unit;

  // Train the 3DGS model on the training frames' images (DESIGN §6
  // "Reconstruction") in the reconstruct stage and use it as `splat`
  // (work/reconstruction.ply): leave `splat` empty. Off by default, so pose-only
  // runs need no images.
  struct Reconstruct {
    bool enabled = false;
    int width = 160;  // training width, pixels (0: the camera's), as `reconstruct --width`
    std::string init = "auto";   // auto, points, depth, random
    InitOptions init_options;    // random points and depths (the seed is the run's)
    ReconstructOptions options;  // iterations, cap, SH degree, Adam (the seed is the run's)
    int checkpoint_every = 500;  // iterations between checkpoints (work/reconstruction.checkpoint)
  } reconstruct;

  CandidatePoolOptions candidates;
  // f_diff and f_nov ("score.*"; allow_missing_predictions is the top-level field).
  PoseScoreOptions score;
  // f_gs ("score.scoring_width", "score.gs_offset", "score.gs_offset_deg", "score.threads").
  ObservabilityOptions observability;

  struct Select {
    int k = 0;  // poses per strategy; 0: the number of training frames
    std::vector<Strategy> strategies = {Strategy::kRandom, Strategy::kPoseCompass};
    ValueOptions value;  // alpha, beta, gamma of V (each strategy sets the criteria)
    // At most this many poses of one training frame's candidates per ranked
    // strategy (0: no cap, the method's plain top K).
    int max_per_source = 0;
  } select;

  struct Render {
    bool enabled = true;  // render the selections when a splat is given
    int width = 0;        // render width, pixels (camera scaled); 0: the camera's
    int views = 3;        // best and worst ranked candidates shown with their maps in the report
    int threads = 0;
  } render;

  struct Eval {
    std::map<std::string, std::filesystem::path> predictions;  // label -> test-split pose CSV
    EvalOptions options;
  } eval;

  // The pose regressor stages (DESIGN §7-§8): a baseline model, zero-shot
  // difficulty, syn2real alignment of the renders, a head fine-tune per
  // strategy from the same baseline, predictions on the test split.
  struct Model {
    bool enabled = false;
    // Which regressor: map-relative needs `splat` (its coordinate targets are
    // the splat's depth at the training poses).
    RegressorKind kind = RegressorKind::kMapRelative;
    std::filesystem::path baseline;  // a trained model file; empty: train one on the real frames
    ModelOptions network;            // image kind: input size, head width, backbone
    // Map-relative kind: the regressor module's own options (the pretrained
    // head, the coordinate source, the network's channels, its training, the
    // cell refit and the frame refinement), passed to it as they are; the
    // seed of its training is the run's, its threads model.training's.
    MapTrainingOptions map_relative;
    // Map-relative kind: the pose every prediction row reports (the head's, or
    // the more supported of the head's and RANSAC-PnP's on the same map); the
    // `-pnp` rows are RANSAC-PnP's either way.
    PoseChoice pose = PoseChoice::kHead;
    // The baseline's training; its seed is the run's, its threads every
    // libtorch stage's.
    TrainOptions training;
    // Without `predictions`: f_diff from out-of-fold predictions of models
    // trained like the baseline (folds of blocks of consecutive frames).
    bool zero_shot = true;
    OutOfFoldOptions folds;
    int fold_epochs = 0;  // 0: the baseline's epochs
  } model;

  // method, model and max_pairs; the align stage adds the splat, the camera,
  // score.lambda and the seed.
  AlignOptions align;

  struct Finetune {
    // Head only, backbone frozen; the seed is the run's, the threads model.training's.
    TrainOptions training = FinetuneDefaults();
    // Synthetic budgets: K = round(budget * select.k, or * N when select.k is 0).
    std::vector<double> budgets = {1.0};
    // Fractions of the real training frames in the fine-tuning set (a seeded
    // subset, the same for every strategy); the baseline and the pool use all.
    std::vector<double> real_fractions = {1.0};
    // Also fine-tune every synthetic strategy on its unaligned renders
    // (labelled "<strategy>-raw"): the rows of Table 3 without alignment.
    bool raw = false;
    // Map-relative: how far the synthetic frames reach (MapAdaptOptions):
    // the head only, also the frames the maps are refined against, or also
    // the scene-coordinate network. frames and map render the splat's depth
    // at the synthetic poses. The default is not yet chosen by measurement.
    AdaptMode adapt = AdaptMode::kHead;
  } finetune;

  bool report = true;  // write report.html and results.json

  // Diagnostics, not strategies: they look at the test poses, which no
  // selection may, and show how much any selection could gain. With
  // model.enabled, `enabled` adds the arm oracle-splat: the run's splat (the
  // reconstruction when reconstructing) rendered at the test poses, aligned
  // with align.method and fine-tuned like every strategy; `ground_truth` also
  // adds the arm oracle: that splat (in the run's splat frame) rendered at the
  // test poses, fine-tuned unaligned. Each takes every test pose (its K is
  // the test split's size, at most the largest budget's K).
  struct Oracle {
    bool enabled = false;
    std::filesystem::path ground_truth;  // a 3DGS scene of the true appearance; empty: no `oracle`
  } oracle;

  // The synthetic poses of a budget: round(budget * select.k), or * N when select.k is 0.
  size_t BudgetSize(double budget, size_t training_frames) const;
  // The largest budget the fine-tunes use (1 without the regressor stages).
  double LargestBudget() const;
  // The number of poses select keeps per strategy: BudgetSize(LargestBudget()).
  size_t SelectionSize(size_t training_frames) const;
  // The strategies that select (and render) poses: all but none, in config order.
  std::vector<Strategy> SelectingStrategies() const;
  // Whether any strategy selects poses.
  bool Synthesizes() const { return !SelectingStrategies().empty(); }
  // The oracle arms this config adds (kOracleSplatArm, then kOracleArm), in
  // run order; empty unless oracle.enabled and model.enabled.
  std::vector<std::string> OracleArms() const;
  // Every set of poses with a selected/<name>.csv and a renders/<name>/ folder:
  // the selecting strategies' names, then OracleArms().
  std::vector<std::string> RenderedSets() const;

  // This config with `splat` set to the reconstruction when reconstruct.enabled
  // (the same config otherwise): what every stage after reconstruct reads.
  RunConfig WithReconstruction() const;

  // How `train` is read (its training split) and the test frames are read
  // (`test`, else train's test split): format, split and test_every.
  DatasetOptions TrainDatasetOptions() const;
  DatasetOptions TestDatasetOptions() const;

  // Throws InputError naming the field for nonsense: every field's range (the
  // regressor's sections only with model.enabled), then what fields need of each other.
  void Check() const;
};

// How a field's flag text is read (and whether its paths are relative).
enum class ConfigFieldType {
  kString,  // also the enumerations, parsed by name when the config is read
  kPath,
  kInt,
  kDouble,
  kBool,
  kStringList,
  kDoubleList,
  kPathMap
};

// One field of the table.
struct ConfigField {
  const char* key;   // dotted JSON key, e.g. "candidates.pool_size"
  const char* flag;  // e.g. "--pool-size"
  const char* help;
  ConfigFieldType type;
  // The type and range --help shows: "INT >= 1", "FLOAT > 0", "BOOL", "PATH",
  // "{network,patch-index}", "FLOAT,... each in (0, 1]".
  std::string value_type;
  // The field's value as JSON: null for an unset number, a path as its text,
  // an enumeration as its name.
  std::function<nlohmann::json(const RunConfig&)> get;
  // Sets the field from a (non-null) JSON value; throws InputError naming
  // `where` and the key for a wrong type, an unknown name or a value out of
  // range (an integer too large for the field, negative for an unsigned one
  // or fractional; a float not finite).
  std::function<void(const nlohmann::json& value, const std::string& where, RunConfig*)> set;
  // The same range check on the value a config holds; throws InputError naming the key.
  std::function<void(const RunConfig&)> check;
};
const std::vector<ConfigField>& RunConfigFields();
// The field of a dotted key; throws std::logic_error for an unknown one.
const ConfigField& RunConfigField(std::string_view key);

// Sets `key` (dotted) in `config_json` from flag text, converting it by type
// and checking it as ConfigField::set does; paths are made absolute against
// the current folder. Throws InputError naming the flag and the key on a bad value.
void SetConfigField(const ConfigField& field, const std::string& text, nlohmann::json* config_json);

// Appends the values of the given fields to a stage's settings, each under the
// last part of its key ("score.gs_offset" -> "gs_offset").
void AddConfigSettings(const RunConfig& config,
                       std::initializer_list<std::string_view> keys,
                       nlohmann::ordered_json* settings);

// Appends test_every to the settings of a stage that reads the datasets'
// frames, where it is not the default: the stages finished before the field
// stay finished, and a stage reruns when the split it reads changes.
void AddSplitSettings(const RunConfig& config, nlohmann::ordered_json* settings);

// Reads a config file into JSON with its relative paths resolved against the
// file's folder. Throws InputError naming the file for invalid JSON (and the
// field for a number too large for any type, e.g. 1e400).
nlohmann::json ReadRunConfigJson(const std::filesystem::path& path);

// Parses (and checks) a config; an unknown or mistyped key, or an unknown name
// of an enumeration, is an InputError naming it.
RunConfig ParseRunConfig(const nlohmann::json& config_json, const std::string& where);

// The config as JSON that ParseRunConfig reads back to the same config (paths
// as they are, empty paths and unset optional numbers left out): what a
// `posecompass run` config file for it holds.
nlohmann::json RunConfigJson(const RunConfig& config);

}  // namespace posecompass
