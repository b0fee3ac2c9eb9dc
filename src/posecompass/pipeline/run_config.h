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

// Selection strategies: random, the full value V, and its ablations.
enum class Strategy { kRandom, kPoseCompass, kDiff, kNov, kGs, kDiffNov, kDiffGs, kNovGs };

// "random", "posecompass" (also "diff+nov+gs"), "diff", "nov", "gs",
// "diff+nov", "diff+gs", "nov+gs"; the one place these names live.
Strategy ParseStrategy(std::string_view name, std::string_view where);
std::string_view StrategyName(Strategy strategy);
// The criteria a strategy multiplies into V (all false for random).
struct StrategyCriteria {
  bool diff = false;
  bool nov = false;
  bool gs = false;
};
StrategyCriteria CriteriaOf(Strategy strategy);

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

  bool report = true;  // write report.html and results.json

  // The candidate options of the preset with the fields that are set.
  CandidateOptions CandidateSettings() const;
  // Throws InputError naming the field for nonsense.
  void Check() const;
};

enum class ConfigFieldType { kString, kPath, kInt, kDouble, kBool, kStringList, kPathMap };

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

}  // namespace posecompass
