// The table of RunConfig's fields: for each, its key, flag, help, where it
// lives in RunConfig and its range. The value types' JSON forms live here too.
#include <fmt/format.h>

#include <cmath>
#include <stdexcept>
#include <type_traits>

#include "posecompass/pipeline/run_config.h"
#include "posecompass/util/error.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using Type = ConfigFieldType;

// The field being read, for error messages.
struct Where {
  const std::string& where;  // the config file (or "flags")
  const char* key;
};

void ReadNumber(const Json& value, const Where& at, bool integer) {
  PC_CHECK_INPUT(value.is_number(), "{}: field '{}' must be a number", at.where, at.key);
  PC_CHECK_INPUT(
      !integer || value.is_number_integer(), "{}: field '{}' must be an integer", at.where, at.key);
}

std::string ReadString(const Json& value, const Where& at) {
  PC_CHECK_INPUT(value.is_string(), "{}: field '{}' must be a string", at.where, at.key);
  return value.get<std::string>();
}

std::string Context(const Where& at) { return fmt::format("{}: {}", at.where, at.key); }

// Read(value, at, &out) sets out from a non-null JSON value.
void Read(const Json& value, const Where& at, int* out) {
  ReadNumber(value, at, true);
  *out = value.get<int>();
}
void Read(const Json& value, const Where& at, uint64_t* out) {
  ReadNumber(value, at, true);
  *out = value.get<uint64_t>();
}
void Read(const Json& value, const Where& at, double* out) {
  ReadNumber(value, at, false);
  *out = value.get<double>();
}
void Read(const Json& value, const Where& at, std::optional<double>* out) {
  double number = 0.0;
  Read(value, at, &number);
  *out = number;
}
void Read(const Json& value, const Where& at, bool* out) {
  PC_CHECK_INPUT(value.is_boolean(), "{}: field '{}' must be true or false", at.where, at.key);
  *out = value.get<bool>();
}
void Read(const Json& value, const Where& at, fs::path* out) {  // an empty path keeps the default
  const std::string text = ReadString(value, at);
  if (!text.empty()) *out = text;
}
void Read(const Json& value, const Where& at, std::vector<double>* out) {
  PC_CHECK_INPUT(value.is_array(), "{}: field '{}' must be a list of numbers", at.where, at.key);
  out->clear();
  for (const Json& item : value) {
    PC_CHECK_INPUT(item.is_number(), "{}: field '{}' must be a list of numbers", at.where, at.key);
    out->push_back(item.get<double>());
  }
}
void Read(const Json& value, const Where& at, std::vector<Strategy>* out) {
  PC_CHECK_INPUT(value.is_array(), "{}: field '{}' must be a list of strings", at.where, at.key);
  std::vector<std::string> names;
  for (const Json& item : value) {
    PC_CHECK_INPUT(item.is_string(), "{}: field '{}' must be a list of strings", at.where, at.key);
    names.push_back(item.get<std::string>());
  }
  *out = ParseStrategies(names, Context(at));
}
void Read(const Json& value, const Where& at, std::map<std::string, fs::path>* out) {
  PC_CHECK_INPUT(value.is_object(), "{}: field '{}' must map labels to files", at.where, at.key);
  for (const auto& [label, path] : value.items()) {
    PC_CHECK_INPUT(
        path.is_string(), "{}: field '{}.{}' must be a file path", at.where, at.key, label);
    (*out)[label] = path.get<std::string>();
  }
}
void Read(const Json& value, const Where& at, DatasetFormat* out) {
  *out = ParseDatasetFormat(ReadString(value, at), Context(at));
}
void Read(const Json& value, const Where& at, CandidatePreset* out) {
  *out = ParseCandidatePreset(ReadString(value, at), Context(at));
}
void Read(const Json& value, const Where& at, AlignMethod* out) {
  *out = ParseAlignMethod(ReadString(value, at), Context(at));
}
void Read(const Json& value, const Where& at, RegressorKind* out) {
  *out = ParseRegressorKind(ReadString(value, at), Context(at));
}
void Read(const Json& value, const Where& at, CoordinateSource* out) {
  *out = ParseCoordinateSource(ReadString(value, at), Context(at));
}
void Read(const Json& value, const Where& at, InitMode* out) {
  *out = ParseInitMode(ReadString(value, at), Context(at));
}

// ToJson(value): what the writer and the stage settings hold.
template <typename T>
Json ToJson(const T& value) {
  return value;
}
Json ToJson(const std::optional<double>& value) { return value ? Json(*value) : Json(); }
Json ToJson(const fs::path& value) { return value.string(); }
Json ToJson(const std::vector<Strategy>& value) {
  Json names = Json::array();
  for (const Strategy strategy : value) names.push_back(std::string(StrategyName(strategy)));
  return names;
}
Json ToJson(const std::map<std::string, fs::path>& value) {
  Json map = Json::object();
  for (const auto& [label, path] : value) map[label] = path.string();
  return map;
}
Json ToJson(DatasetFormat value) { return std::string(DatasetFormatName(value)); }
Json ToJson(CandidatePreset value) { return std::string(CandidatePresetName(value)); }
Json ToJson(AlignMethod value) { return std::string(AlignMethodName(value)); }
Json ToJson(RegressorKind value) { return std::string(RegressorKindName(value)); }
Json ToJson(InitMode value) { return std::string(InitModeName(value)); }
Json ToJson(CoordinateSource value) { return std::string(CoordinateSourceName(value)); }

template <typename T>
constexpr Type TypeOf() {
  if constexpr (std::is_same_v<T, bool>) return Type::kBool;
  if constexpr (std::is_integral_v<T>) return Type::kInt;
  if constexpr (std::is_same_v<T, double> || std::is_same_v<T, std::optional<double>>) {
    return Type::kDouble;
  }
  if constexpr (std::is_same_v<T, fs::path>) return Type::kPath;
  if constexpr (std::is_same_v<T, std::vector<double>>) return Type::kDoubleList;
  if constexpr (std::is_same_v<T, std::vector<Strategy>>) return Type::kStringList;
  if constexpr (std::is_same_v<T, std::map<std::string, fs::path>>) return Type::kPathMap;
  return Type::kString;  // the enumerations
}

// Ranges. A rule is called with the field's value and its key.
struct AnyValue {};

template <typename T>
auto AtLeast(T min) {
  return [min](const auto& value, const char* key) {
    if constexpr (std::is_floating_point_v<T>) {
      PC_CHECK_INPUT(value >= min, "{} must be >= {}, not {}", key, min, value);
    } else {
      PC_CHECK_INPUT(value >= min, "{} must be at least {}, not {}", key, min, value);
    }
  };
}

struct Positive {
  void operator()(double value, const char* key) const {
    PC_CHECK_INPUT(value > 0.0, "{} must be > 0, not {}", key, value);
  }
  void operator()(const std::optional<double>& value, const char* key) const {
    if (value) (*this)(*value, key);
  }
};

// A list of numbers, none empty, each in (low, high].
auto EachIn(double low, double high) {
  return [low, high](const std::vector<double>& values, const char* key) {
    PC_CHECK_INPUT(!values.empty(), "{} must not be empty", key);
    for (const double value : values) {
      PC_CHECK_INPUT(std::isfinite(value) && value > low && value <= high,
                     "{}: {} is not in ({}, {}]",
                     key,
                     value,
                     low,
                     high);
    }
  };
}

// A field read and written through `get` (returning T or const T&) and `set`.
template <typename T, typename Get, typename Set, typename Rule = AnyValue>
ConfigField MakeField(
    const char* key, const char* flag, const char* help, Get get, Set set, Rule rule = {}) {
  ConfigField field{key, flag, help, TypeOf<T>(), {}, {}, {}};
  field.get = [get](const RunConfig& config) { return ToJson(static_cast<const T&>(get(config))); };
  field.set = [get, set, key](const Json& value, const std::string& where, RunConfig* config) {
    T parsed = get(*config);  // a map adds to it; an empty path keeps it
    Read(value, Where{where, key}, &parsed);
    set(*config, std::move(parsed));
  };
  if constexpr (!std::is_same_v<Rule, AnyValue>) {
    field.check = [get, rule, key](const RunConfig& config) { rule(get(config), key); };
  }
  return field;
}

// A field that is a member of RunConfig: `access` maps a (const) RunConfig& to it.
template <typename Access, typename Rule = AnyValue>
ConfigField Field(
    const char* key, const char* flag, const char* help, Access access, Rule rule = {}) {
  using T = std::remove_cvref_t<decltype(access(std::declval<RunConfig&>()))>;
  return MakeField<T>(
      key,
      flag,
      help,
      [access](const RunConfig& config) -> const T& { return access(config); },
      [access](RunConfig& config, T value) { access(config) = std::move(value); },
      rule);
}

// The accessor of a member, const or not: MEMBER(score.lambda). A macro only
// to keep the table short.
#define MEMBER(path) \
  [](auto& config) -> auto& { return config.path; }

std::vector<ConfigField> MakeFields() {
  return {
      Field("work",
            "--work",
            "work folder for every stage's outputs and manifest.json",
            MEMBER(work)),
      Field("train",
            "--train",
            "training dataset (folder or file; any reader format)",
            MEMBER(train)),
      Field("train_format",
            "--train-format",
            "format of --train (auto, 7scenes, ...)",
            MEMBER(train_format)),
      Field("test", "--test", "test dataset for eval (default: --train, test split)", MEMBER(test)),
      Field("test_format", "--test-format", "format of --test", MEMBER(test_format)),
      Field("predictions",
            "--predictions",
            "pose CSV of zero-shot predictions for the training frames (f_diff)",
            MEMBER(predictions)),
      Field("allow_missing_predictions",
            "--allow-missing-predictions",
            "skip training frames without a prediction",
            MEMBER(score.allow_missing_predictions)),
      Field("splat",
            "--splat",
            "3DGS scene (.ply/.splat/.spz): f_gs and the render stage",
            MEMBER(splat)),
      Field("reconstruct.enabled",
            "--reconstruct",
            "train the splat on the training frames (work/reconstruction.ply) instead of --splat",
            MEMBER(reconstruct.enabled)),
      Field("reconstruct.iterations",
            "--reconstruct-iterations",
            "reconstruction: training iterations (schedules scale with it)",
            MEMBER(reconstruct.options.iterations),
            AtLeast(1)),
      Field("reconstruct.max_gaussians",
            "--reconstruct-max-gaussians",
            "reconstruction: cap on the Gaussian count",
            MEMBER(reconstruct.options.max_gaussians),
            AtLeast(1)),
      Field("reconstruct.sh_degree",
            "--reconstruct-sh-degree",
            "reconstruction: final SH degree (0..3)",
            MEMBER(reconstruct.options.sh_degree),
            [](int value, const char* key) {
              PC_CHECK_INPUT(value >= 0 && value <= 3, "{} must be 0..3, not {}", key, value);
            }),
      Field("reconstruct.width",
            "--reconstruct-width",
            "reconstruction: training width, pixels (0: the camera's)",
            MEMBER(reconstruct.width),
            AtLeast(0)),
      Field("reconstruct.init",
            "--reconstruct-init",
            "reconstruction: auto (COLMAP points, else depth images), points, depth or random",
            MEMBER(reconstruct.init_options.mode)),
      Field("reconstruct.random_points",
            "--reconstruct-random-points",
            "reconstruction: random initial points",
            MEMBER(reconstruct.init_options.random_points),
            AtLeast(1)),
      Field("reconstruct.visible_adam",
            "--reconstruct-visible-adam",
            "reconstruction: step Adam only for the Gaussians each view sees",
            MEMBER(reconstruct.options.visible_adam)),
      Field("reconstruct.threads",
            "--reconstruct-threads",
            "reconstruction threads (0: all)",
            MEMBER(reconstruct.options.threads),
            AtLeast(0)),
      Field("splat_from_world",
            "--splat-from-world",
            "4x4 similarity mapping dataset coordinates to splat coordinates",
            MEMBER(splat_from_world)),
      Field(
          "drop_invalid", "--drop-invalid", "skip Gaussians holding NaN/Inf", MEMBER(drop_invalid)),
      Field("camera",
            "--camera",
            "camera.json or a dataset with intrinsics (default: the training dataset)",
            MEMBER(camera)),
      Field("seed", "--seed", "seed of the candidates and the random strategy", MEMBER(seed)),
      Field("candidates.pool_size",
            "--pool-size",
            "target candidate pool size",
            MEMBER(candidates.pool_size)),
      Field("candidates.per_pose",
            "--per-pose",
            "candidates per training pose M (> 0 overrides the pool size)",
            MEMBER(candidates.per_pose)),
      Field("candidates.preset",
            "--preset",
            "indoor or outdoor defaults of dt, dr, margin",
            MEMBER(candidates.preset)),
      Field("candidates.max_translation",
            "--max-translation",
            "dt, metres",
            MEMBER(candidates.max_translation)),
      Field("candidates.max_rotation_deg",
            "--max-rotation-deg",
            "dr, degrees",
            MEMBER(candidates.max_rotation_deg)),
      Field("candidates.box_margin",
            "--box-margin",
            "growth of the centre box, metres",
            MEMBER(candidates.box_margin)),
      // PoseScoreOptions::knn is a size_t; the field is an int so that a
      // negative value reaches the range check (and its message) intact.
      MakeField<int>(
          "score.knn",
          "--knn",
          "k nearest training poses of f_diff",
          [](const RunConfig& config) { return static_cast<int>(config.score.knn); },
          [](RunConfig& config, int knn) { config.score.knn = static_cast<size_t>(knn); },
          AtLeast(1)),
      Field("score.lambda",
            "--lambda",
            "weight of the angle (radians) in the distance",
            MEMBER(score.lambda),
            AtLeast(0.0)),
      Field("score.diff_bandwidth",
            "--diff-bandwidth",
            "f_diff kernel bandwidth h",
            MEMBER(score.diff_bandwidth),
            Positive{}),
      Field("score.scoring_width",
            "--scoring-width",
            "width of the f_gs renders, pixels",
            MEMBER(observability.scoring_width),
            AtLeast(8)),
      Field("score.gs_offset",
            "--gs-offset",
            "I+/I- offset along camera x, metres",
            MEMBER(observability.offset)),
      Field("score.gs_offset_deg",
            "--gs-offset-deg",
            "I+/I- turn about camera y, degrees",
            MEMBER(observability.offset_deg)),
      Field("score.threads",
            "--score-threads",
            "threads of the f_gs renders (0: all)",
            MEMBER(observability.threads),
            AtLeast(0)),
      Field("select.k",
            "--k",
            "poses per strategy (0: the number of training frames)",
            MEMBER(select.k),
            AtLeast(0)),
      Field("select.strategies",
            "--strategies",
            "comma-separated: none, random, posecompass, diff, nov, gs, diff+nov, diff+gs, "
            "nov+gs; table3: all of them",
            MEMBER(select.strategies),
            [](const std::vector<Strategy>& strategies, const char* key) {
              PC_CHECK_INPUT(!strategies.empty(), "{} must name at least one strategy", key);
            }),
      Field("select.alpha",
            "--alpha",
            "exponent of q_diff in V",
            MEMBER(select.value.alpha),
            AtLeast(0.0)),
      Field("select.beta",
            "--beta",
            "exponent of (1 + q_nov) in V",
            MEMBER(select.value.beta),
            AtLeast(0.0)),
      Field("select.gamma",
            "--gamma",
            "exponent of q_gs in V",
            MEMBER(select.value.gamma),
            AtLeast(0.0)),
      Field("select.max_per_source",
            "--max-per-source",
            "ranked strategies keep at most this many candidates of one training frame (0: no cap)",
            MEMBER(select.max_per_source),
            AtLeast(0)),
      Field("render.enabled",
            "--render",
            "render the selected poses (needs --splat)",
            MEMBER(render.enabled)),
      Field("render.width",
            "--render-width",
            "render width, pixels (0: the camera's)",
            MEMBER(render.width),
            AtLeast(0)),
      Field("render.views",
            "--report-views",
            "best and worst candidates rendered for the report",
            MEMBER(render.views),
            AtLeast(0)),
      Field("render.threads",
            "--render-threads",
            "render threads (0: all)",
            MEMBER(render.threads),
            AtLeast(0)),
      Field("eval.predictions",
            "--eval-predictions",
            "label=file,... pose CSVs of test-split predictions to evaluate",
            MEMBER(eval.predictions)),
      Field("eval.allow_missing_predictions",
            "--eval-allow-missing",
            "evaluate only the test frames that have a prediction",
            MEMBER(eval.options.allow_missing_predictions)),
      Field("model.enabled",
            "--model",
            "run the regressor stages: baseline, zero-shot, align, fine-tune, predict",
            MEMBER(model.enabled)),
      Field("model.regressor",
            "--regressor",
            "image or map-relative (needs the splat for its coordinate targets)",
            MEMBER(model.kind)),
      Field("model.head",
            "--head",
            "map-relative: pretrained pose head (empty: the shipped one)",
            MEMBER(model.head)),
      Field("model.coordinates",
            "--coordinates",
            "map-relative: where the coordinate maps come from: network (the trained "
            "scene-coordinate network) or patch-index (nearest training patches; nothing trained)",
            MEMBER(model.coordinate_source)),
      Field("model.coordinate_width",
            "--coordinate-width",
            "map-relative: scene-coordinate network channels",
            MEMBER(model.coordinate_width),
            AtLeast(8)),
      Field("model.coordinate_epochs",
            "--coordinate-epochs",
            "map-relative: scene-coordinate network training epochs",
            MEMBER(model.coordinate_training.epochs),
            AtLeast(1)),
      Field("model.coordinate_batch_size",
            "--coordinate-batch-size",
            "map-relative: scene-coordinate network batch size",
            MEMBER(model.coordinate_training.batch_size),
            AtLeast(1)),
      Field("model.coordinate_learning_rate",
            "--coordinate-learning-rate",
            "map-relative: scene-coordinate network Adam learning rate",
            MEMBER(model.coordinate_training.learning_rate),
            Positive{}),
      Field("model.coordinate_refine_epochs",
            "--coordinate-refine-epochs",
            "map-relative: epochs refitting the coordinate network's output layers on "
            "shuffled cells after its image epochs (0: none)",
            MEMBER(model.coordinate_refine.epochs),
            AtLeast(0)),
      Field("model.coordinate_refine_learning_rate",
            "--coordinate-refine-learning-rate",
            "map-relative: Adam learning rate of that refit",
            MEMBER(model.coordinate_refine.learning_rate),
            Positive{}),
      Field("model.refine_frames",
            "--refine-frames",
            "map-relative network: refine each map against this many training frames nearest "
            "its RANSAC-PnP pose (0: off)",
            MEMBER(model.frame_refine.frames),
            AtLeast(0)),
      Field("model.baseline",
            "--baseline",
            "a trained model file (empty: train one on the real training frames)",
            MEMBER(model.baseline)),
      Field("model.input_width",
            "--input-width",
            "network input width, pixels",
            MEMBER(model.network.input_width),
            AtLeast(16)),
      Field("model.input_height",
            "--input-height",
            "network input height, pixels",
            MEMBER(model.network.input_height),
            AtLeast(16)),
      Field("model.head_hidden",
            "--head-hidden",
            "width of the head's hidden layer",
            MEMBER(model.network.head_hidden),
            AtLeast(1)),
      Field("model.backbone",
            "--backbone",
            "TorchScript backbone (empty: built-in CNN)",
            MEMBER(model.network.backbone_script)),
      Field("model.epochs",
            "--epochs",
            "baseline training epochs",
            MEMBER(model.training.epochs),
            AtLeast(1)),
      Field("model.batch_size",
            "--batch-size",
            "baseline training batch size",
            MEMBER(model.training.batch_size),
            AtLeast(1)),
      Field("model.learning_rate",
            "--learning-rate",
            "baseline Adam learning rate",
            MEMBER(model.training.learning_rate),
            Positive{}),
      Field("model.augment",
            "--augment",
            "colour jitter while training the baseline",
            MEMBER(model.training.augment)),
      Field("model.zero_shot",
            "--zero-shot",
            "without --predictions: f_diff from out-of-fold predictions",
            MEMBER(model.zero_shot)),
      Field("model.folds",
            "--folds",
            "out-of-fold models for zero-shot difficulty",
            MEMBER(model.folds.folds),
            AtLeast(2)),
      Field("model.fold_block",
            "--fold-block",
            "consecutive frames held out together",
            MEMBER(model.folds.block_size),
            AtLeast(1)),
      Field("model.fold_epochs",
            "--fold-epochs",
            "training epochs of each fold model (0: --epochs)",
            MEMBER(model.fold_epochs),
            AtLeast(0)),
      Field("model.threads",
            "--model-threads",
            "libtorch threads (0: all cores)",
            MEMBER(model.training.threads),
            AtLeast(0)),
      Field("align.method",
            "--align",
            "syn2real alignment of the renders: none, reinhard, histogram, learned, model",
            MEMBER(align.method)),
      Field("align.model",
            "--align-model",
            "TorchScript module of --align model",
            MEMBER(align.model)),
      Field("align.max_pairs",
            "--align-pairs",
            "--align learned: training frames rendered to train it",
            MEMBER(align.max_pairs),
            AtLeast(AlignOptions::kMinPairs)),
      Field("finetune.epochs",
            "--finetune-epochs",
            "head fine-tuning epochs",
            MEMBER(finetune.training.epochs),
            AtLeast(1)),
      Field("finetune.batch_size",
            "--finetune-batch-size",
            "head fine-tuning batch size",
            MEMBER(finetune.training.batch_size),
            AtLeast(1)),
      Field("finetune.learning_rate",
            "--finetune-learning-rate",
            "head fine-tuning Adam learning rate",
            MEMBER(finetune.training.learning_rate),
            Positive{}),
      Field("finetune.budgets",
            "--budgets",
            "comma-separated synthetic budgets K as fractions of --k (or of N)",
            MEMBER(finetune.budgets),
            EachIn(0.0, 100.0)),
      Field("finetune.real_fractions",
            "--real-fractions",
            "comma-separated fractions of the real frames in the fine-tuning set",
            MEMBER(finetune.real_fractions),
            EachIn(0.0, 1.0)),
      Field("finetune.raw",
            "--raw",
            "also fine-tune each synthetic strategy on its unaligned renders",
            MEMBER(finetune.raw)),
      Field("report", "--report", "write report.html and results.json", MEMBER(report)),
  };
}

#undef MEMBER

}  // namespace

const std::vector<ConfigField>& RunConfigFields() {
  static const std::vector<ConfigField> fields = MakeFields();
  return fields;
}

const ConfigField& RunConfigField(std::string_view key) {
  for (const ConfigField& field : RunConfigFields()) {
    if (key == field.key) return field;
  }
  throw std::logic_error(fmt::format("RunConfig has no field '{}'", key));
}

}  // namespace posecompass
