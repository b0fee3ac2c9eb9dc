#include "posecompass/pipeline/run_config.h"

#include <charconv>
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
      "{}: unknown strategy '{}' (random, posecompass, diff, nov, gs, diff+nov, "
      "diff+gs, nov+gs)",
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
       "comma-separated: random, posecompass, diff, nov, gs, diff+nov, diff+gs, nov+gs"},
      {"select.alpha", "--alpha", Type::kDouble, "exponent of q_diff in V"},
      {"select.beta", "--beta", Type::kDouble, "exponent of (1 + q_nov) in V"},
      {"select.gamma", "--gamma", Type::kDouble, "exponent of q_gs in V"},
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
    for (const std::string& name : strategies) {
      const Strategy strategy = ParseStrategy(name, where + ": select.strategies");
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
  read.Bool("render.enabled", &config.render.enabled);
  read.Number("render.width", &config.render.width);
  read.Number("render.views", &config.render.views);
  read.Number("render.threads", &config.render.threads);
  read.PathMap("eval.predictions", &config.eval.predictions);
  read.Bool("eval.allow_missing_predictions", &config.eval.allow_missing_predictions);
  read.Bool("report", &config.report);
  config.Check();
  return config;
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
  PC_CHECK_INPUT(!select.strategies.empty(), "select.strategies must name at least one strategy");
  PC_CHECK_INPUT(select.alpha >= 0.0 && select.beta >= 0.0 && select.gamma >= 0.0,
                 "select.alpha, beta and gamma must be >= 0");
  PC_CHECK_INPUT(render.width >= 0, "render.width must be >= 0, not {}", render.width);
  PC_CHECK_INPUT(render.views >= 0, "render.views must be >= 0, not {}", render.views);
  // The full value uses whichever criteria have input (a missing one is a factor 1);
  // an ablation that names a criterion needs its input.
  for (const Strategy strategy : select.strategies) {
    if (strategy == Strategy::kPoseCompass) continue;
    PC_CHECK_INPUT(!CriteriaOf(strategy).diff || !predictions.empty(),
                   "select.strategies: '{}' needs f_diff: give 'predictions'",
                   StrategyName(strategy));
    PC_CHECK_INPUT(!CriteriaOf(strategy).gs || !splat.empty(),
                   "select.strategies: '{}' needs f_gs: give 'splat' (and 'camera')",
                   StrategyName(strategy));
  }
}

}  // namespace posecompass
