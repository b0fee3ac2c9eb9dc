#include "posecompass/pipeline/run_config.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <set>

#include "posecompass/util/error.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using Type = ConfigFieldType;

struct StrategyName_ {
  Strategy strategy;
  const char* name;
};
constexpr StrategyName_ kStrategyNames[] = {
    {Strategy::kNone, "none"},
    {Strategy::kRandom, "random"},
    {Strategy::kPoseCompass, "posecompass"},
    {Strategy::kDiff, "diff"},
    {Strategy::kNov, "nov"},
    {Strategy::kGs, "gs"},
    {Strategy::kDiffNov, "diff+nov"},
    {Strategy::kDiffGs, "diff+gs"},
    {Strategy::kNovGs, "nov+gs"},
};

const ConfigField* FindField(std::string_view key) {
  for (const ConfigField& field : RunConfigFields()) {
    if (key == field.key) return &field;
  }
  return nullptr;
}

// The JSON value at a dotted key, or nullptr.
const Json* Lookup(const Json& config, std::string_view key) {
  const Json* node = &config;
  size_t start = 0;
  while (true) {
    const size_t dot = key.find('.', start);
    const std::string part(
        key.substr(start, dot == std::string_view::npos ? key.size() - start : dot - start));
    if (!node->is_object() || !node->contains(part)) return nullptr;
    node = &(*node)[part];
    if (dot == std::string_view::npos) return node;
    start = dot + 1;
  }
}

void CheckKnownKeys(const Json& node, const std::string& prefix, const std::string& where) {
  PC_CHECK_INPUT(node.is_object(),
                 "{}: '{}' must be an object",
                 where,
                 prefix.empty() ? "the config" : prefix);
  for (const auto& [key, value] : node.items()) {
    const std::string full = prefix.empty() ? key : prefix + "." + key;
    if (FindField(full) != nullptr) continue;
    bool section = false;
    for (const ConfigField& field : RunConfigFields()) {
      section = section || std::string_view(field.key).starts_with(full + ".");
    }
    PC_CHECK_INPUT(section, "{}: unknown field '{}' (see docs/pipeline.md)", where, full);
    CheckKnownKeys(value, full, where);
  }
}

// Typed reads of one field; each names the field when the type is wrong.
class FieldReader {
 public:
  FieldReader(const Json& config, std::string where) : config_(config), where_(std::move(where)) {}

  template <typename T>
  void Number(const char* key, T* out) const {
    const Json* value = Lookup(config_, key);
    if (value == nullptr || value->is_null()) return;
    PC_CHECK_INPUT(value->is_number(), "{}: field '{}' must be a number", where_, key);
    if constexpr (std::is_integral_v<T>) {
      PC_CHECK_INPUT(value->is_number_integer(), "{}: field '{}' must be an integer", where_, key);
    }
    *out = value->get<T>();
  }
  void Optional(const char* key, std::optional<double>* out) const {
    const Json* value = Lookup(config_, key);
    if (value == nullptr || value->is_null()) return;
    double number = 0.0;
    Number(key, &number);
    *out = number;
  }
  void Bool(const char* key, bool* out) const {
    const Json* value = Lookup(config_, key);
    if (value == nullptr || value->is_null()) return;
    PC_CHECK_INPUT(value->is_boolean(), "{}: field '{}' must be true or false", where_, key);
    *out = value->get<bool>();
  }
  void String(const char* key, std::string* out) const {
    const Json* value = Lookup(config_, key);
    if (value == nullptr || value->is_null()) return;
    PC_CHECK_INPUT(value->is_string(), "{}: field '{}' must be a string", where_, key);
    *out = value->get<std::string>();
  }
  void Path(const char* key, fs::path* out) const {
    std::string text;
    String(key, &text);
    if (!text.empty()) *out = text;
  }
  void Strings(const char* key, std::vector<std::string>* out) const {
    const Json* value = Lookup(config_, key);
    if (value == nullptr || value->is_null()) return;
    PC_CHECK_INPUT(value->is_array(), "{}: field '{}' must be a list of strings", where_, key);
    out->clear();
    for (const Json& item : *value) {
      PC_CHECK_INPUT(item.is_string(), "{}: field '{}' must be a list of strings", where_, key);
      out->push_back(item.get<std::string>());
    }
  }
  void Numbers(const char* key, std::vector<double>* out) const {
    const Json* value = Lookup(config_, key);
    if (value == nullptr || value->is_null()) return;
    PC_CHECK_INPUT(value->is_array(), "{}: field '{}' must be a list of numbers", where_, key);
    out->clear();
    for (const Json& item : *value) {
      PC_CHECK_INPUT(item.is_number(), "{}: field '{}' must be a list of numbers", where_, key);
      out->push_back(item.get<double>());
    }
  }
  void PathMap(const char* key, std::map<std::string, fs::path>* out) const {
    const Json* value = Lookup(config_, key);
    if (value == nullptr || value->is_null()) return;
    PC_CHECK_INPUT(value->is_object(), "{}: field '{}' must map labels to files", where_, key);
    for (const auto& [label, path] : value->items()) {
      PC_CHECK_INPUT(path.is_string(), "{}: field '{}.{}' must be a file path", where_, key, label);
      (*out)[label] = path.get<std::string>();
    }
  }

 private:
  const Json& config_;
  std::string where_;
};

void SetDotted(const std::string& key, Json value, Json* config) {
  Json* node = config;
  size_t start = 0;
  while (true) {
    const size_t dot = key.find('.', start);
    if (dot == std::string::npos) {
      (*node)[key.substr(start)] = std::move(value);
      return;
    }
    node = &(*node)[key.substr(start, dot - start)];
    start = dot + 1;
  }
}

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> items;
  for (std::string_view item : SplitFields(text, ',')) {
    if (!item.empty()) items.emplace_back(item);
  }
  return items;
}

// Makes the relative paths of a parsed file absolute against `base`.
void ResolvePaths(const fs::path& base, Json* config) {
  for (const ConfigField& field : RunConfigFields()) {
    const Json* value = Lookup(*config, field.key);
    if (value == nullptr) continue;
    if (field.type == Type::kPath && value->is_string() && !value->get<std::string>().empty()) {
      SetDotted(field.key, (base / value->get<std::string>()).lexically_normal().string(), config);
    } else if (field.type == Type::kPathMap && value->is_object()) {
      Json resolved = *value;
      for (auto& [label, path] : resolved.items()) {
        if (path.is_string()) path = (base / path.get<std::string>()).lexically_normal().string();
      }
      SetDotted(field.key, resolved, config);
    }
  }
}

}  // namespace

Strategy ParseStrategy(std::string_view name, std::string_view where) {
  if (name == "diff+nov+gs") return Strategy::kPoseCompass;
  for (const auto& entry : kStrategyNames) {
    if (name == entry.name) return entry.strategy;
  }
  ThrowInputError(
      "{}: unknown strategy '{}' (none, random, posecompass, diff, nov, gs, diff+nov, "
      "diff+gs, nov+gs, or table3 for all)",
      where,
      name);
}

std::string_view StrategyName(Strategy strategy) {
  for (const auto& entry : kStrategyNames) {
    if (entry.strategy == strategy) return entry.name;
  }
  return "?";
}

StrategyCriteria CriteriaOf(Strategy strategy) {
  switch (strategy) {
    case Strategy::kNone:
    case Strategy::kRandom:
      return {false, false, false};
    case Strategy::kPoseCompass:
      return {true, true, true};
    case Strategy::kDiff:
      return {true, false, false};
    case Strategy::kNov:
      return {false, true, false};
    case Strategy::kGs:
      return {false, false, true};
    case Strategy::kDiffNov:
      return {true, true, false};
    case Strategy::kDiffGs:
      return {true, false, true};
    case Strategy::kNovGs:
      return {false, true, true};
  }
  return {};
}

std::vector<Strategy> AllStrategies() {
  return {Strategy::kNone,
          Strategy::kRandom,
          Strategy::kDiff,
          Strategy::kNov,
          Strategy::kGs,
          Strategy::kDiffNov,
          Strategy::kDiffGs,
          Strategy::kNovGs,
          Strategy::kPoseCompass};
}

const std::vector<ConfigField>& RunConfigFields() {
  static const std::vector<ConfigField> fields = {
      {"work", "--work", Type::kPath, "work folder for every stage's outputs and manifest.json"},
      {"train", "--train", Type::kPath, "training dataset (folder or file; any reader format)"},
      {"train_format", "--train-format", Type::kString, "format of --train (auto, 7scenes, ...)"},
      {"test", "--test", Type::kPath, "test dataset for eval (default: --train, test split)"},
      {"test_format", "--test-format", Type::kString, "format of --test"},
      {"predictions",
       "--predictions",
       Type::kPath,
       "pose CSV of zero-shot predictions for the training frames (f_diff)"},
      {"allow_missing_predictions",
       "--allow-missing-predictions",
       Type::kBool,
       "skip training frames without a prediction"},
      {"splat", "--splat", Type::kPath, "3DGS scene (.ply/.splat/.spz): f_gs and the render stage"},
      {"splat_from_world",
       "--splat-from-world",
       Type::kPath,
       "4x4 similarity mapping dataset coordinates to splat coordinates"},
      {"drop_invalid", "--drop-invalid", Type::kBool, "skip Gaussians holding NaN/Inf"},
      {"camera",
       "--camera",
       Type::kPath,
       "camera.json or a dataset with intrinsics (default: the training dataset)"},
      {"seed", "--seed", Type::kInt, "seed of the candidates and the random strategy"},
      {"candidates.pool_size", "--pool-size", Type::kInt, "target candidate pool size"},
      {"candidates.per_pose",
       "--per-pose",
       Type::kInt,
       "candidates per training pose M (> 0 overrides the pool size)"},
      {"candidates.preset",
       "--preset",
       Type::kString,
       "indoor or outdoor defaults of dt, dr, margin"},
      {"candidates.max_translation", "--max-translation", Type::kDouble, "dt, metres"},
      {"candidates.max_rotation_deg", "--max-rotation-deg", Type::kDouble, "dr, degrees"},
      {"candidates.box_margin", "--box-margin", Type::kDouble, "growth of the centre box, metres"},
      {"score.knn", "--knn", Type::kInt, "k nearest training poses of f_diff"},
      {"score.lambda", "--lambda", Type::kDouble, "weight of the angle (radians) in the distance"},
      {"score.diff_bandwidth", "--diff-bandwidth", Type::kDouble, "f_diff kernel bandwidth h"},
      {"score.scoring_width", "--scoring-width", Type::kInt, "width of the f_gs renders, pixels"},
      {"score.gs_offset", "--gs-offset", Type::kDouble, "I+/I- offset along camera x, metres"},
      {"score.gs_offset_deg",
       "--gs-offset-deg",
       Type::kDouble,
       "I+/I- turn about camera y, degrees"},
      {"score.threads", "--score-threads", Type::kInt, "threads of the f_gs renders (0: all)"},
      {"select.k", "--k", Type::kInt, "poses per strategy (0: the number of training frames)"},
      {"select.strategies",
       "--strategies",
       Type::kStringList,
       "comma-separated: none, random, posecompass, diff, nov, gs, diff+nov, diff+gs, nov+gs; "
       "table3: all of them"},
      {"select.alpha", "--alpha", Type::kDouble, "exponent of q_diff in V"},
      {"select.beta", "--beta", Type::kDouble, "exponent of (1 + q_nov) in V"},
      {"select.gamma", "--gamma", Type::kDouble, "exponent of q_gs in V"},
      {"select.max_per_source",
       "--max-per-source",
       Type::kInt,
       "ranked strategies keep at most this many candidates of one training frame (0: no cap)"},
      {"render.enabled", "--render", Type::kBool, "render the selected poses (needs --splat)"},
      {"render.width", "--render-width", Type::kInt, "render width, pixels (0: the camera's)"},
      {"render.views",
       "--report-views",
       Type::kInt,
       "best and worst candidates rendered for the report"},
      {"render.threads", "--render-threads", Type::kInt, "render threads (0: all)"},
      {"eval.predictions",
       "--eval-predictions",
       Type::kPathMap,
       "label=file,... pose CSVs of test-split predictions to evaluate"},
      {"eval.allow_missing_predictions",
       "--eval-allow-missing",
       Type::kBool,
       "evaluate only the test frames that have a prediction"},
      {"model.enabled",
       "--model",
       Type::kBool,
       "run the regressor stages: baseline, zero-shot, align, fine-tune, predict"},
      {"model.baseline",
       "--baseline",
       Type::kPath,
       "a trained model file (empty: train one on the real training frames)"},
      {"model.input_width", "--input-width", Type::kInt, "network input width, pixels"},
      {"model.input_height", "--input-height", Type::kInt, "network input height, pixels"},
      {"model.head_hidden", "--head-hidden", Type::kInt, "width of the head's hidden layer"},
      {"model.backbone", "--backbone", Type::kPath, "TorchScript backbone (empty: built-in CNN)"},
      {"model.epochs", "--epochs", Type::kInt, "baseline training epochs"},
      {"model.batch_size", "--batch-size", Type::kInt, "baseline training batch size"},
      {"model.learning_rate", "--learning-rate", Type::kDouble, "baseline Adam learning rate"},
      {"model.augment", "--augment", Type::kBool, "colour jitter while training the baseline"},
      {"model.zero_shot",
       "--zero-shot",
       Type::kBool,
       "without --predictions: f_diff from out-of-fold predictions"},
      {"model.folds", "--folds", Type::kInt, "out-of-fold models for zero-shot difficulty"},
      {"model.fold_block", "--fold-block", Type::kInt, "consecutive frames held out together"},
      {"model.fold_epochs",
       "--fold-epochs",
       Type::kInt,
       "training epochs of each fold model (0: --epochs)"},
      {"model.threads", "--model-threads", Type::kInt, "libtorch threads (0: all cores)"},
      {"align.method",
       "--align",
       Type::kString,
       "syn2real alignment of the renders: none, reinhard, histogram, learned, model"},
      {"align.model", "--align-model", Type::kPath, "TorchScript module of --align model"},
      {"align.max_pairs",
       "--align-pairs",
       Type::kInt,
       "--align learned: training frames rendered to train it"},
      {"finetune.epochs", "--finetune-epochs", Type::kInt, "head fine-tuning epochs"},
      {"finetune.batch_size", "--finetune-batch-size", Type::kInt, "head fine-tuning batch size"},
      {"finetune.learning_rate",
       "--finetune-learning-rate",
       Type::kDouble,
       "head fine-tuning Adam learning rate"},
      {"finetune.budgets",
       "--budgets",
       Type::kDoubleList,
       "comma-separated synthetic budgets K as fractions of --k (or of N)"},
      {"finetune.real_fractions",
       "--real-fractions",
       Type::kDoubleList,
       "comma-separated fractions of the real frames in the fine-tuning set"},
      {"finetune.raw",
       "--raw",
       Type::kBool,
       "also fine-tune each synthetic strategy on its unaligned renders"},
      {"report", "--report", Type::kBool, "write report.html and results.json"},
  };
  return fields;
}

void SetConfigField(const ConfigField& field, const std::string& text, Json* config) {
  switch (field.type) {
    case Type::kString:
      SetDotted(field.key, text, config);
      return;
    case Type::kPath:  // an empty value clears the path
      SetDotted(
          field.key, text.empty() ? text : fs::absolute(text).lexically_normal().string(), config);
      return;
    case Type::kInt: {
      long long value = 0;
      const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
      PC_CHECK_INPUT(error == std::errc() && end == text.data() + text.size(),
                     "{}: '{}' is not an integer",
                     field.flag,
                     text);
      SetDotted(field.key, value, config);
      return;
    }
    case Type::kDouble: {
      double value = 0.0;
      const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
      PC_CHECK_INPUT(error == std::errc() && end == text.data() + text.size(),
                     "{}: '{}' is not a number",
                     field.flag,
                     text);
      SetDotted(field.key, value, config);
      return;
    }
    case Type::kBool:
      PC_CHECK_INPUT(text == "true" || text == "false" || text == "1" || text == "0",
                     "{}: '{}' is not true or false",
                     field.flag,
                     text);
      SetDotted(field.key, text == "true" || text == "1", config);
      return;
    case Type::kStringList:
      SetDotted(field.key, SplitList(text), config);
      return;
    case Type::kDoubleList: {
      Json list = Json::array();
      for (const std::string& item : SplitList(text)) {
        double value = 0.0;
        const auto [end, error] = std::from_chars(item.data(), item.data() + item.size(), value);
        PC_CHECK_INPUT(error == std::errc() && end == item.data() + item.size(),
                       "{}: '{}' is not a number",
                       field.flag,
                       item);
        list.push_back(value);
      }
      SetDotted(field.key, list, config);
      return;
    }
    case Type::kPathMap: {
      Json map = Json::object();
      for (const std::string& item : SplitList(text)) {
        const size_t equals = item.find('=');
        PC_CHECK_INPUT(equals != std::string::npos && equals > 0 && equals + 1 < item.size(),
                       "{}: '{}' is not label=file",
                       field.flag,
                       item);
        map[item.substr(0, equals)] =
            fs::absolute(item.substr(equals + 1)).lexically_normal().string();
      }
      SetDotted(field.key, map, config);
      return;
    }
  }
}

Json ReadRunConfigJson(const fs::path& path) {
  Json config;
  try {
    config = Json::parse(ReadTextFile(path));
  } catch (const Json::exception& error) {
    ThrowInputError("{}: not valid JSON: {}", path.string(), error.what());
  }
  PC_CHECK_INPUT(config.is_object(), "{}: the config must be a JSON object", path.string());
  CheckKnownKeys(config, "", path.string());
  ResolvePaths(fs::absolute(path).parent_path(), &config);
  return config;
}

RunConfig ParseRunConfig(const Json& config_json, const std::string& where) {
  CheckKnownKeys(config_json, "", where);
  const FieldReader read(config_json, where);
  RunConfig config;
  read.Path("work", &config.work);
  read.Path("train", &config.train);
  read.String("train_format", &config.train_format);
  read.Path("test", &config.test);
  read.String("test_format", &config.test_format);
  read.Path("predictions", &config.predictions);
  read.Bool("allow_missing_predictions", &config.allow_missing_predictions);
  read.Path("splat", &config.splat);
  read.Path("splat_from_world", &config.splat_from_world);
  read.Bool("drop_invalid", &config.drop_invalid);
  read.Path("camera", &config.camera);
  read.Number("seed", &config.seed);
  read.Number("candidates.pool_size", &config.candidates.pool_size);
  read.Number("candidates.per_pose", &config.candidates.per_pose);
  read.String("candidates.preset", &config.candidates.preset);
  read.Optional("candidates.max_translation", &config.candidates.max_translation);
  read.Optional("candidates.max_rotation_deg", &config.candidates.max_rotation_deg);
  read.Optional("candidates.box_margin", &config.candidates.box_margin);
  read.Number("score.knn", &config.score.knn);
  read.Number("score.lambda", &config.score.lambda);
  read.Optional("score.diff_bandwidth", &config.score.diff_bandwidth);
  read.Number("score.scoring_width", &config.score.scoring_width);
  read.Number("score.gs_offset", &config.score.gs_offset);
  read.Number("score.gs_offset_deg", &config.score.gs_offset_deg);
  read.Number("score.threads", &config.score.threads);
  read.Number("select.k", &config.select.k);
  std::vector<std::string> strategies;
  read.Strings("select.strategies", &strategies);
  if (Lookup(config_json, "select.strategies") != nullptr) {
    config.select.strategies.clear();
    std::vector<Strategy> parsed;
    for (const std::string& name : strategies) {
      if (name == "table3") {
        const std::vector<Strategy> all = AllStrategies();
        parsed.insert(parsed.end(), all.begin(), all.end());
        continue;
      }
      parsed.push_back(ParseStrategy(name, where + ": select.strategies"));
    }
    for (const Strategy strategy : parsed) {
      const std::string_view name = StrategyName(strategy);
      PC_CHECK_INPUT(
          std::find(config.select.strategies.begin(), config.select.strategies.end(), strategy) ==
              config.select.strategies.end(),
          "{}: select.strategies names '{}' twice",
          where,
          name);
      config.select.strategies.push_back(strategy);
    }
  }
  read.Number("select.alpha", &config.select.alpha);
  read.Number("select.beta", &config.select.beta);
  read.Number("select.gamma", &config.select.gamma);
  read.Number("select.max_per_source", &config.select.max_per_source);
  read.Bool("render.enabled", &config.render.enabled);
  read.Number("render.width", &config.render.width);
  read.Number("render.views", &config.render.views);
  read.Number("render.threads", &config.render.threads);
  read.PathMap("eval.predictions", &config.eval.predictions);
  read.Bool("eval.allow_missing_predictions", &config.eval.allow_missing_predictions);
  read.Bool("model.enabled", &config.model.enabled);
  read.Path("model.baseline", &config.model.baseline);
  read.Number("model.input_width", &config.model.input_width);
  read.Number("model.input_height", &config.model.input_height);
  read.Number("model.head_hidden", &config.model.head_hidden);
  read.Path("model.backbone", &config.model.backbone);
  read.Number("model.epochs", &config.model.epochs);
  read.Number("model.batch_size", &config.model.batch_size);
  read.Number("model.learning_rate", &config.model.learning_rate);
  read.Bool("model.augment", &config.model.augment);
  read.Bool("model.zero_shot", &config.model.zero_shot);
  read.Number("model.folds", &config.model.folds);
  read.Number("model.fold_block", &config.model.fold_block);
  read.Number("model.fold_epochs", &config.model.fold_epochs);
  read.Number("model.threads", &config.model.threads);
  read.String("align.method", &config.align.method);
  read.Path("align.model", &config.align.model);
  read.Number("align.max_pairs", &config.align.max_pairs);
  read.Number("finetune.epochs", &config.finetune.epochs);
  read.Number("finetune.batch_size", &config.finetune.batch_size);
  read.Number("finetune.learning_rate", &config.finetune.learning_rate);
  read.Numbers("finetune.budgets", &config.finetune.budgets);
  read.Numbers("finetune.real_fractions", &config.finetune.real_fractions);
  read.Bool("finetune.raw", &config.finetune.raw);
  read.Bool("report", &config.report);
  config.Check();
  return config;
}

Json RunConfigJson(const RunConfig& config) {
  Json json = Json::object();
  const auto path = [&](const char* key, const fs::path& value) {
    if (!value.empty()) SetDotted(key, value.string(), &json);
  };
  const auto optional = [&](const char* key, const std::optional<double>& value) {
    if (value) SetDotted(key, *value, &json);
  };
  path("work", config.work);
  path("train", config.train);
  json["train_format"] = config.train_format;
  path("test", config.test);
  json["test_format"] = config.test_format;
  path("predictions", config.predictions);
  json["allow_missing_predictions"] = config.allow_missing_predictions;
  path("splat", config.splat);
  path("splat_from_world", config.splat_from_world);
  json["drop_invalid"] = config.drop_invalid;
  path("camera", config.camera);
  json["seed"] = config.seed;
  json["candidates"] = {{"pool_size", config.candidates.pool_size},
                        {"per_pose", config.candidates.per_pose},
                        {"preset", config.candidates.preset}};
  optional("candidates.max_translation", config.candidates.max_translation);
  optional("candidates.max_rotation_deg", config.candidates.max_rotation_deg);
  optional("candidates.box_margin", config.candidates.box_margin);
  json["score"] = {{"knn", config.score.knn},
                   {"lambda", config.score.lambda},
                   {"scoring_width", config.score.scoring_width},
                   {"gs_offset", config.score.gs_offset},
                   {"gs_offset_deg", config.score.gs_offset_deg},
                   {"threads", config.score.threads}};
  optional("score.diff_bandwidth", config.score.diff_bandwidth);
  Json strategies = Json::array();
  for (const Strategy strategy : config.select.strategies) {
    strategies.push_back(std::string(StrategyName(strategy)));
  }
  json["select"] = {{"k", config.select.k},
                    {"strategies", strategies},
                    {"alpha", config.select.alpha},
                    {"beta", config.select.beta},
                    {"gamma", config.select.gamma},
                    {"max_per_source", config.select.max_per_source}};
  json["render"] = {{"enabled", config.render.enabled},
                    {"width", config.render.width},
                    {"views", config.render.views},
                    {"threads", config.render.threads}};
  Json predictions = Json::object();
  for (const auto& [label, file] : config.eval.predictions) predictions[label] = file.string();
  json["eval"] = {{"predictions", predictions},
                  {"allow_missing_predictions", config.eval.allow_missing_predictions}};
  const RunConfig::Model& model = config.model;
  json["model"] = {{"enabled", model.enabled},
                   {"input_width", model.input_width},
                   {"input_height", model.input_height},
                   {"head_hidden", model.head_hidden},
                   {"epochs", model.epochs},
                   {"batch_size", model.batch_size},
                   {"learning_rate", model.learning_rate},
                   {"augment", model.augment},
                   {"zero_shot", model.zero_shot},
                   {"folds", model.folds},
                   {"fold_block", model.fold_block},
                   {"fold_epochs", model.fold_epochs},
                   {"threads", model.threads}};
  path("model.baseline", model.baseline);
  path("model.backbone", model.backbone);
  json["align"] = {{"method", config.align.method}, {"max_pairs", config.align.max_pairs}};
  path("align.model", config.align.model);
  json["finetune"] = {{"epochs", config.finetune.epochs},
                      {"batch_size", config.finetune.batch_size},
                      {"learning_rate", config.finetune.learning_rate},
                      {"budgets", config.finetune.budgets},
                      {"real_fractions", config.finetune.real_fractions},
                      {"raw", config.finetune.raw}};
  json["report"] = config.report;
  return json;
}

CandidateOptions RunConfig::CandidateSettings() const {
  PC_CHECK_INPUT(candidates.preset == "indoor" || candidates.preset == "outdoor",
                 "candidates.preset: '{}' is neither indoor nor outdoor",
                 candidates.preset);
  CandidateOptions options = CandidateOptions::ForPreset(
      candidates.preset == "indoor" ? CandidatePreset::kIndoor : CandidatePreset::kOutdoor);
  options.pool_size = candidates.pool_size;
  options.per_pose = candidates.per_pose;
  if (candidates.max_translation) options.max_translation = *candidates.max_translation;
  if (candidates.max_rotation_deg) options.max_rotation_deg = *candidates.max_rotation_deg;
  if (candidates.box_margin) options.box_margin = *candidates.box_margin;
  options.seed = seed;
  return options;
}

void RunConfig::Check() const {
  PC_CHECK_INPUT(!train.empty(),
                 "train: no training dataset given (config field 'train' or --train)");
  PC_CHECK_INPUT(!work.empty(), "work: the work folder must not be empty");
  CandidateSettings().Check();
  PC_CHECK_INPUT(score.knn >= 1, "score.knn must be at least 1, not {}", score.knn);
  PC_CHECK_INPUT(score.lambda >= 0.0, "score.lambda must be >= 0, not {}", score.lambda);
  PC_CHECK_INPUT(!score.diff_bandwidth || *score.diff_bandwidth > 0.0,
                 "score.diff_bandwidth must be > 0");
  PC_CHECK_INPUT(score.scoring_width >= 8, "score.scoring_width must be at least 8 pixels");
  PC_CHECK_INPUT(score.threads >= 0 && render.threads >= 0, "threads must be >= 0");
  PC_CHECK_INPUT(select.k >= 0, "select.k must be >= 0, not {}", select.k);
  PC_CHECK_INPUT(select.max_per_source >= 0,
                 "select.max_per_source must be >= 0, not {}",
                 select.max_per_source);
  PC_CHECK_INPUT(!select.strategies.empty(), "select.strategies must name at least one strategy");
  PC_CHECK_INPUT(select.alpha >= 0.0 && select.beta >= 0.0 && select.gamma >= 0.0,
                 "select.alpha, beta and gamma must be >= 0");
  PC_CHECK_INPUT(render.width >= 0, "render.width must be >= 0, not {}", render.width);
  PC_CHECK_INPUT(render.views >= 0, "render.views must be >= 0, not {}", render.views);
  // The full value uses whichever criteria have input (a missing one is a factor 1);
  // an ablation that names a criterion needs its input.
  const bool has_difficulty = !predictions.empty() || (model.enabled && model.zero_shot);
  for (const Strategy strategy : select.strategies) {
    PC_CHECK_INPUT(strategy != Strategy::kNone || model.enabled,
                   "select.strategies: 'none' (real frames only) needs the regressor stages: "
                   "set model.enabled (--model true)");
    if (strategy == Strategy::kPoseCompass) continue;
    PC_CHECK_INPUT(!CriteriaOf(strategy).diff || has_difficulty,
                   "select.strategies: '{}' needs f_diff: give 'predictions' (or enable "
                   "model.zero_shot)",
                   StrategyName(strategy));
    PC_CHECK_INPUT(!CriteriaOf(strategy).gs || !splat.empty(),
                   "select.strategies: '{}' needs f_gs: give 'splat' (and 'camera')",
                   StrategyName(strategy));
  }
  if (!model.enabled) return;
  PC_CHECK_INPUT(model.input_width >= 16 && model.input_height >= 16 && model.head_hidden >= 1,
                 "model.input_width and input_height must be at least 16 pixels");
  PC_CHECK_INPUT(model.epochs >= 1 && model.batch_size >= 1 && model.learning_rate > 0.0,
                 "model.epochs, batch_size and learning_rate must be positive");
  PC_CHECK_INPUT(model.folds >= 2 && model.fold_block >= 1 && model.fold_epochs >= 0,
                 "model.folds must be at least 2, fold_block at least 1, fold_epochs >= 0");
  PC_CHECK_INPUT(model.threads >= 0, "model.threads must be >= 0");
  static constexpr std::string_view kAlignMethods[] = {
      "none", "reinhard", "histogram", "learned", "model"};
  PC_CHECK_INPUT(std::find(std::begin(kAlignMethods), std::end(kAlignMethods), align.method) !=
                     std::end(kAlignMethods),
                 "align.method: '{}' is not none, reinhard, histogram, learned or model",
                 align.method);
  PC_CHECK_INPUT(align.method != "model" || !align.model.empty(),
                 "align.method model needs align.model (--align-model), a TorchScript file");
  PC_CHECK_INPUT(align.max_pairs >= 1, "align.max_pairs must be at least 1");
  PC_CHECK_INPUT(!Synthesizes() || (!splat.empty() && render.enabled),
                 "the regressor stages fine-tune on renders: give 'splat' (or use only the "
                 "strategy none)");
  PC_CHECK_INPUT(finetune.epochs >= 1 && finetune.batch_size >= 1 && finetune.learning_rate > 0.0,
                 "finetune.epochs, batch_size and learning_rate must be positive");
  PC_CHECK_INPUT(!finetune.budgets.empty() && !finetune.real_fractions.empty(),
                 "finetune.budgets and finetune.real_fractions must not be empty");
  for (const double budget : finetune.budgets) {
    PC_CHECK_INPUT(std::isfinite(budget) && budget > 0.0 && budget <= 100.0,
                   "finetune.budgets: {} is not in (0, 100]",
                   budget);
  }
  for (const double fraction : finetune.real_fractions) {
    PC_CHECK_INPUT(std::isfinite(fraction) && fraction > 0.0 && fraction <= 1.0,
                   "finetune.real_fractions: {} is not in (0, 1]",
                   fraction);
  }
}

std::vector<Strategy> RunConfig::SelectingStrategies() const {
  std::vector<Strategy> strategies;
  for (const Strategy strategy : select.strategies) {
    if (strategy != Strategy::kNone) strategies.push_back(strategy);
  }
  return strategies;
}

size_t RunConfig::BudgetSize(double budget, size_t training_frames) const {
  const double base =
      select.k > 0 ? static_cast<double>(select.k) : static_cast<double>(training_frames);
  return static_cast<size_t>(std::llround(budget * base));
}

double RunConfig::LargestBudget() const {
  return model.enabled ? *std::max_element(finetune.budgets.begin(), finetune.budgets.end()) : 1.0;
}

size_t RunConfig::SelectionSize(size_t training_frames) const {
  return BudgetSize(LargestBudget(), training_frames);
}

}  // namespace posecompass
