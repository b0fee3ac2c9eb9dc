#include "posecompass/pipeline/run_config.h"

#include <algorithm>
#include <charconv>
#include <cmath>

#include "posecompass/util/error.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using Type = ConfigFieldType;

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
  RunConfig config;
  for (const ConfigField& field : RunConfigFields()) {
    const Json* value = Lookup(config_json, field.key);
    if (value != nullptr && !value->is_null()) field.set(*value, where, &config);
  }
  config.Check();
  return config;
}

Json RunConfigJson(const RunConfig& config) {
  Json json = Json::object();
  for (const ConfigField& field : RunConfigFields()) {
    Json value = field.get(config);
    const bool unset = value.is_null() || (field.type == Type::kPath && value == "");
    if (!unset) SetDotted(field.key, std::move(value), &json);
  }
  return json;
}

void AddConfigSettings(const RunConfig& config,
                       std::initializer_list<std::string_view> keys,
                       nlohmann::ordered_json* settings) {
  for (const std::string_view key : keys) {
    const size_t dot = key.rfind('.');
    const std::string name(dot == std::string_view::npos ? key : key.substr(dot + 1));
    (*settings)[name] = RunConfigField(key).get(config);
  }
}

RunConfig RunConfig::WithReconstruction() const {
  RunConfig resolved = *this;
  if (reconstruct.enabled) {
    resolved.splat = work / kReconstructionFile;
    resolved.splat_from_world.clear();  // the reconstruction is in the dataset's frame
  }
  return resolved;
}

void RunConfig::Check() const {
  PC_CHECK_INPUT(!train.empty(),
                 "train: no training dataset given (config field 'train' or --train)");
  PC_CHECK_INPUT(!work.empty(), "work: the work folder must not be empty");
  PC_CHECK_INPUT(!reconstruct.enabled || splat.empty() || splat == work / kReconstructionFile,
                 "reconstruct.enabled trains the splat from the frames: leave 'splat' (--splat) "
                 "empty, or turn reconstruction off");
  // What the stages after reconstruct see: the reconstruction as the splat.
  if (reconstruct.enabled && splat.empty()) {
    WithReconstruction().Check();
    return;
  }
  // The regressor's sections matter only when its stages run.
  const auto regressor_section = [](std::string_view key) {
    return key.starts_with("model.") || key.starts_with("align.") || key.starts_with("finetune.");
  };
  for (const ConfigField& field : RunConfigFields()) {
    if (field.check && (model.enabled || !regressor_section(field.key))) field.check(*this);
  }
  candidates.Resolve(seed).Check();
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
  PC_CHECK_INPUT(align.method != AlignMethod::kModel || !align.model.empty(),
                 "align.method model needs align.model (--align-model), a TorchScript file");
  PC_CHECK_INPUT(!Synthesizes() || (!splat.empty() && render.enabled),
                 "the regressor stages fine-tune on renders: give 'splat' (or use only the "
                 "strategy none)");
  PC_CHECK_INPUT(
      model.kind != RegressorKind::kMapRelative || !splat.empty() || !model.baseline.empty(),
      "model.regressor map-relative trains its scene-coordinate network on the splat's "
      "depth: give 'splat' (or a trained model.baseline, or model.regressor image)");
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
