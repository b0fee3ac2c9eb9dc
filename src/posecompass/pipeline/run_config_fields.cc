// The table of RunConfig's fields: for each, its key, flag, help, where it
// lives in RunConfig and its range (the value types: config_value.h).
#include <fmt/format.h>

#include <stdexcept>
#include <type_traits>

#include "posecompass/pipeline/config_value.h"
#include "posecompass/pipeline/run_config.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using SortedJson = nlohmann::json;
using Type = ConfigFieldType;
using config_value::AnyValue;
using config_value::AtLeast;
using config_value::Between;
using config_value::EachIn;
using config_value::NonEmpty;
using config_value::Positive;
using config_value::Where;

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

// A field read and written through `get` (returning T or const T&) and
// `set`, in the range `given` (AnyValue: any value of T).
template <typename T, typename Get, typename Set, typename Rule = AnyValue>
ConfigField MakeField(
    const char* key, const char* flag, const char* help, Get get, Set set, Rule given = {}) {
  const auto rule = config_value::EffectiveRule<T>(given);
  ConfigField field{key,
                    flag,
                    help,
                    TypeOf<T>(),
                    config_value::TypeName(static_cast<const T*>(nullptr), rule),
                    {},
                    {},
                    {}};
  field.get = [get](const RunConfig& config) {
    return config_value::ToJson(static_cast<const T&>(get(config)));
  };
  field.set = [get, set, key, rule](
                  const SortedJson& value, const std::string& where, RunConfig* config) {
    T parsed = get(*config);  // a map adds to it; an empty path keeps it
    config_value::Read(value, Where{where, key}, rule, &parsed);
    set(*config, std::move(parsed));
  };
  field.check = [get, rule, key](const RunConfig& config) {
    config_value::Admit(static_cast<const T&>(get(config)), Where{"", key}, rule);
  };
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
      Field("test_every",
            "--test-every",
            "datasets without a split of their own (COLMAP, transforms.json, a lone "
            "transforms_train.json): every Nth frame (index % N == 0) is test",
            MEMBER(test_every),
            AtLeast(2)),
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
            Between(0, 3)),
      Field("reconstruct.width",
            "--reconstruct-width",
            "reconstruction: training width, pixels (0: the camera's; 160 as reconstruct --width)",
            MEMBER(reconstruct.width),
            AtLeast(0)),
      Field("reconstruct.init",
            "--reconstruct-init",
            "reconstruction: auto (COLMAP points, else depth images, else random with a "
            "warning), points, depth or random",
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
      Field("metres_per_unit",
            "--metres-per-unit",
            "metres per unit of the datasets' coordinates (default: 1 for metric formats, else "
            "assumed from the preset's typical scene extent)",
            MEMBER(metres_per_unit),
            Positive()),
      Field("candidates.pool_size",
            "--pool-size",
            "target candidate pool size",
            MEMBER(candidates.pool_size),
            AtLeast(0)),
      Field("candidates.per_pose",
            "--per-pose",
            "candidates per training pose M (> 0 overrides the pool size)",
            MEMBER(candidates.per_pose),
            AtLeast(0)),
      Field("candidates.preset",
            "--preset",
            "indoor or outdoor defaults of dt, dr, margin",
            MEMBER(candidates.preset)),
      Field("candidates.max_translation",
            "--max-translation",
            "dt, metres",
            MEMBER(candidates.max_translation),
            AtLeast(0.0)),
      Field("candidates.max_rotation_deg",
            "--max-rotation-deg",
            "dr, degrees",
            MEMBER(candidates.max_rotation_deg),
            Between(0.0, 180.0)),
      Field("candidates.box_margin",
            "--box-margin",
            "growth of the centre box, metres",
            MEMBER(candidates.box_margin),
            AtLeast(0.0)),
      Field("score.knn",
            "--knn",
            "k nearest training poses of f_diff",
            MEMBER(score.knn),
            AtLeast<size_t>(1)),
      Field("score.lambda",
            "--lambda",
            "weight of the angle (radians) in the distance",
            MEMBER(score.lambda),
            AtLeast(0.0)),
      Field("score.diff_bandwidth",
            "--diff-bandwidth",
            "f_diff kernel bandwidth h",
            MEMBER(score.diff_bandwidth),
            Positive()),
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
      Field("score.gs_variant",
            "--gs-variant",
            "what f_gs holds: paper (DESIGN), no-ratio (s * mean(w)) or coverage "
            "(s * mean(sig(a - 0.5)))",
            MEMBER(observability.variant)),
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
            "nov+gs, posecompass-diverse; table3: the method's Table 3 (all but "
            "posecompass-diverse)",
            MEMBER(select.strategies),
            NonEmpty{}),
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
            MEMBER(model.map_relative.head)),
      Field("model.coordinates",
            "--coordinates",
            "map-relative: where the coordinate maps come from: network (the trained "
            "scene-coordinate network) or patch-index (nearest training patches; nothing trained)",
            MEMBER(model.map_relative.source)),
      Field("model.pose",
            "--pose",
            "map-relative: the pose each row reports: head (the pose head's) or supported (the "
            "head's or RANSAC-PnP's on the same map, whichever the map supports more); the -pnp "
            "rows are RANSAC-PnP's either way",
            MEMBER(model.pose)),
      Field("model.coordinate_width",
            "--coordinate-width",
            "map-relative: scene-coordinate network channels",
            MEMBER(model.map_relative.width),
            AtLeast(MapTrainingOptions::kMinWidth)),
      Field("model.coordinate_epochs",
            "--coordinate-epochs",
            "map-relative: scene-coordinate network training epochs",
            MEMBER(model.map_relative.training.epochs),
            AtLeast(1)),
      Field("model.coordinate_batch_size",
            "--coordinate-batch-size",
            "map-relative: scene-coordinate network batch size",
            MEMBER(model.map_relative.training.batch_size),
            AtLeast(1)),
      Field("model.coordinate_learning_rate",
            "--coordinate-learning-rate",
            "map-relative: scene-coordinate network Adam learning rate",
            MEMBER(model.map_relative.training.learning_rate),
            Positive()),
      Field("model.coordinate_refine_epochs",
            "--coordinate-refine-epochs",
            "map-relative: epochs refitting the coordinate network's output layers on "
            "shuffled cells after its image epochs (0: none)",
            MEMBER(model.map_relative.refine.epochs),
            AtLeast(0)),
      Field("model.coordinate_refine_learning_rate",
            "--coordinate-refine-learning-rate",
            "map-relative: Adam learning rate of that refit",
            MEMBER(model.map_relative.refine.learning_rate),
            Positive()),
      Field("model.refine_frames",
            "--refine-frames",
            "map-relative network: refine each map against this many training frames nearest "
            "its RANSAC-PnP pose (0: off)",
            MEMBER(model.map_relative.frame_refine.frames),
            Between(0, FrameRefineOptions::kMaxFrames)),
      Field("model.baseline",
            "--baseline",
            "a trained model file (empty: train one on the real training frames)",
            MEMBER(model.baseline)),
      Field("model.input_width",
            "--input-width",
            "network input width, pixels",
            MEMBER(model.network.input_width),
            Between(16, ModelOptions::kMaxInputSide)),
      Field("model.input_height",
            "--input-height",
            "network input height, pixels",
            MEMBER(model.network.input_height),
            Between(16, ModelOptions::kMaxInputSide)),
      Field("model.head_hidden",
            "--head-hidden",
            "width of the head's hidden layer",
            MEMBER(model.network.head_hidden),
            Between(1, ModelOptions::kMaxHeadHidden)),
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
            Positive()),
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
            Positive()),
      Field("finetune.budgets",
            "--budgets",
            "comma-separated synthetic budgets K as fractions of --k (or of N)",
            MEMBER(finetune.budgets),
            EachIn{0.0, 100.0}),
      Field("finetune.real_fractions",
            "--real-fractions",
            "comma-separated fractions of the real frames in the fine-tuning set",
            MEMBER(finetune.real_fractions),
            EachIn{0.0, 1.0}),
      Field("finetune.raw",
            "--raw",
            "also fine-tune each synthetic strategy on its unaligned renders",
            MEMBER(finetune.raw)),
      Field("finetune.adapt",
            "--adapt",
            "map-relative: what the synthetic frames reach: head (the pose head on the frozen "
            "maps), frames (also the frames the maps are refined against) or map (also the "
            "scene-coordinate network); frames and map render the splat's depth at their poses",
            MEMBER(finetune.adapt)),
      Field("report", "--report", "write report.html and results.json", MEMBER(report)),
      Field("oracle.enabled",
            "--oracle",
            "diagnostic, not a strategy (it looks at the test poses): also fine-tune on the "
            "splat's renders at the test poses, aligned (arm oracle-splat); needs --model",
            MEMBER(oracle.enabled)),
      Field("oracle.ground_truth",
            "--oracle-ground-truth",
            "with --oracle: a ground-truth 3DGS scene whose unaligned renders at the test poses "
            "make the arm oracle",
            MEMBER(oracle.ground_truth)),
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
