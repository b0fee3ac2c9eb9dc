// The configuration of `posecompass run` (docs/pipeline.md lists every field):
// a JSON file whose fields can each also be set by a flag. Paths in the file
// are relative to the file's folder; paths given as flags to the current folder.
#pragma once

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "posecompass/candidates/candidates.h"

namespace posecompass {

// Selection strategies: none (real frames only: nothing is selected or
// rendered, the regressor is fine-tuned on the real frames), random, the full
// value V, and its ablations.
enum class Strategy { kNone, kRandom, kPoseCompass, kDiff, kNov, kGs, kDiffNov, kDiffGs, kNovGs };

// "none", "random", "posecompass" (also "diff+nov+gs"), "diff", "nov", "gs",
// "diff+nov", "diff+gs", "nov+gs"; the one place these names live. The list
// name "table3" stands for every strategy (the method's Table 3 rows).
Strategy ParseStrategy(std::string_view name, std::string_view where);
std::string_view StrategyName(Strategy strategy);
// The criteria a strategy multiplies into V (all false for random).
struct StrategyCriteria {
  bool diff = false;
  bool nov = false;
  bool gs = false;
};
StrategyCriteria CriteriaOf(Strategy strategy);
// Every strategy, in the order of the method's Table 3 (none first).
std::vector<Strategy> AllStrategies();

struct RunConfig {
  std::filesystem::path work = "work";  // the work folder
  std::filesystem::path train;          // training dataset (required)
  std::string train_format = "auto";
  std::filesystem::path test;  // test dataset for eval (default: train, test split)
  std::string test_format = "auto";
  std::filesystem::path predictions;  // zero-shot predictions for the training frames (f_diff)
  bool allow_missing_predictions = false;
  std::filesystem::path splat;             // 3DGS scene (f_gs and the render stage)
  std::filesystem::path splat_from_world;  // 4x4 similarity file; identity when empty
  bool drop_invalid = false;               // skip Gaussians with NaN/Inf
  std::filesystem::path camera;  // camera.json or a dataset with intrinsics (default: train)
  uint64_t seed = 0;             // candidates and the random strategy

  struct Candidates {
    int pool_size = 10000;
    int per_pose = 0;                        // M directly when > 0
    std::string preset = "indoor";           // indoor or outdoor: defaults of the three below
    std::optional<double> max_translation;   // dt, metres
    std::optional<double> max_rotation_deg;  // dr, degrees
    std::optional<double> box_margin;        // metres
  } candidates;

  struct Score {
    int knn = 32;
    double lambda = 1.0;
    std::optional<double> diff_bandwidth;
    int scoring_width = 160;  // pixels
    double gs_offset = 0.02;  // metres
    double gs_offset_deg = 2.0;
    int threads = 0;  // 0: all cores
  } score;

  struct Select {
    int k = 0;  // poses per strategy; 0: the number of training frames
    std::vector<Strategy> strategies = {Strategy::kRandom, Strategy::kPoseCompass};
    double alpha = 1.5;
    double beta = 1.0;
    double gamma = 2.0;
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
    bool allow_missing_predictions = false;
  } eval;

  // The pose regressor stages (DESIGN §7-§8): a baseline model, zero-shot
  // difficulty, syn2real alignment of the renders, a head fine-tune per
  // strategy from the same baseline, predictions on the test split.
  struct Model {
    bool enabled = false;
    std::filesystem::path baseline;  // a trained model file; empty: train one on the real frames
    int input_width = 128;           // network input, pixels (the camera's aspect ratio)
    int input_height = 96;
    int head_hidden = 256;
    std::filesystem::path backbone;  // TorchScript backbone; empty: the built-in CNN
    int epochs = 40;                 // baseline training
    int batch_size = 32;
    double learning_rate = 1e-3;
    bool augment = true;  // colour jitter while training the baseline
    // Without `predictions`: f_diff from out-of-fold predictions of models
    // trained like the baseline (folds of blocks of consecutive frames).
    bool zero_shot = true;
    int folds = 5;
    int fold_block = 50;
    int fold_epochs = 0;  // 0: the baseline's epochs
    int threads = 0;      // libtorch threads (0: all cores)
  } model;

  struct Align {
    std::string method = "reinhard";  // none, reinhard, histogram, learned, model
    std::filesystem::path model;      // TorchScript file of method `model`
    int max_pairs = 200;              // method `learned`: training frames rendered
  } align;

  struct Finetune {
    int epochs = 5;  // head only, backbone frozen
    int batch_size = 32;
    double learning_rate = 1e-4;
    // Synthetic budgets: K = round(budget * select.k, or * N when select.k is 0).
    std::vector<double> budgets = {1.0};
    // Fractions of the real training frames in the fine-tuning set (a seeded
    // subset, the same for every strategy); the baseline and the pool use all.
    std::vector<double> real_fractions = {1.0};
    // Also fine-tune every synthetic strategy on its unaligned renders
    // (labelled "<strategy>-raw"): the rows of Table 3 without alignment.
    bool raw = false;
  } finetune;

  bool report = true;  // write report.html and results.json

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

  // The candidate options of the preset with the fields that are set.
  CandidateOptions CandidateSettings() const;
  // Throws InputError naming the field for nonsense.
  void Check() const;
};

enum class ConfigFieldType {
  kString,
  kPath,
  kInt,
  kDouble,
  kBool,
  kStringList,
  kDoubleList,
  kPathMap
};

// One field: its dotted JSON key, its flag and help text.
struct ConfigField {
  const char* key;   // e.g. "candidates.pool_size"
  const char* flag;  // e.g. "--pool-size"
  ConfigFieldType type;
  const char* help;
};
const std::vector<ConfigField>& RunConfigFields();

// Sets `key` (dotted) in `config_json` from flag text, converting it by type;
// paths are made absolute against the current folder. Throws InputError naming
// the flag on a bad value.
void SetConfigField(const ConfigField& field, const std::string& text, nlohmann::json* config_json);

// Reads a config file into JSON with its relative paths resolved against the file's folder.
nlohmann::json ReadRunConfigJson(const std::filesystem::path& path);

// Parses (and checks) a config; an unknown or mistyped key is an InputError naming it.
RunConfig ParseRunConfig(const nlohmann::json& config_json, const std::string& where);

// The config as JSON that ParseRunConfig reads back to the same config (paths
// as they are, empty paths and unset optional numbers left out): what a
// `posecompass run` config file for it holds.
nlohmann::json RunConfigJson(const RunConfig& config);

}  // namespace posecompass
