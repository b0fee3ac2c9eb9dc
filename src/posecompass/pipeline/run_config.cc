#include "posecompass/pipeline/run_config.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include "posecompass/util/error.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;
using SortedJson = nlohmann::json;
using Type = ConfigFieldType;

const ConfigField* FindField(std::string_view key) {
  for (const ConfigField& field : RunConfigFields()) {
    if (key == field.key) return &field;
  }
  return nullptr;
}

// The JSON value at a dotted key, or nullptr.
const SortedJson* Lookup(const SortedJson& config, std::string_view key) {
  const SortedJson* node = &config;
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

void CheckKnownKeys(const SortedJson& node, const std::string& prefix, const std::string& where) {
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

void SetDotted(const std::string& key, SortedJson value, SortedJson* config) {
  SortedJson* node = config;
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
void ResolvePaths(const fs::path& base, SortedJson* config) {
  for (const ConfigField& field : RunConfigFields()) {
    const SortedJson* value = Lookup(*config, field.key);
    if (value == nullptr) continue;
    if (field.type == Type::kPath && value->is_string() && !value->get<std::string>().empty()) {
      SetDotted(field.key, (base / value->get<std::string>()).lexically_normal().string(), config);
    } else if (field.type == Type::kPathMap && value->is_object()) {
      SortedJson resolved = *value;
      for (auto& [label, path] : resolved.items()) {
        if (path.is_string()) path = (base / path.get<std::string>()).lexically_normal().string();
      }
      SetDotted(field.key, resolved, config);
    }
  }
}

// The JSON of a number's flag text: an integer as an integer (int64, else
// uint64), else a finite number; other text (2.5e, nan, 1e400) stays a
// string, so that the field's reader names it in its message.
SortedJson NumberText(const std::string& text) {
  const char* begin = text.data();
  const char* end = begin + text.size();
  int64_t integer = 0;
  if (const auto [at, error] = std::from_chars(begin, end, integer);
      error == std::errc() && at == end) {
    return integer;
  }
  uint64_t large = 0;
  if (const auto [at, error] = std::from_chars(begin, end, large);
      error == std::errc() && at == end) {
    return large;
  }
  double number = 0.0;
  const auto [at, error] = std::from_chars(begin, end, number);
  if (error == std::errc() && at == end && std::isfinite(number)) return number;
  return text;
}

// The JSON a flag's text stands for, by the field's type (unchecked).
SortedJson FlagValue(const ConfigField& field, const std::string& text) {
  switch (field.type) {
    case Type::kString:
      return text;
    case Type::kPath:  // an empty value clears the path
      return text.empty() ? text : fs::absolute(text).lexically_normal().string();
    case Type::kInt:
    case Type::kDouble:
      return NumberText(text);
    case Type::kBool:
      if (text == "true" || text == "1") return true;
      if (text == "false" || text == "0") return false;
      return text;
    case Type::kStringList:
      return SplitList(text);
    case Type::kDoubleList: {
      SortedJson list = SortedJson::array();
      for (const std::string& item : SplitList(text)) list.push_back(NumberText(item));
      return list;
    }
    case Type::kPathMap: {
      SortedJson map = SortedJson::object();
      for (const std::string& item : SplitList(text)) {
        const size_t equals = item.find('=');
        PC_CHECK_INPUT(equals != std::string::npos && equals > 0 && equals + 1 < item.size(),
                       "{}: '{}' is not label=file",
                       field.flag,
                       item);
        map[item.substr(0, equals)] =
            fs::absolute(item.substr(equals + 1)).lexically_normal().string();
      }
      return map;
    }
  }
  return text;
}

// Builds the document as SortedJson::parse does, knowing the dotted key of the
// value being read: a number too large for a double (1e400), which the
// parser reports only by its position, is named by its field.
class ConfigParser : public nlohmann::json_sax<SortedJson> {
 public:
  explicit ConfigParser(std::string file) : file_(std::move(file)) {}

  // The document; throws InputError naming the file (and the field) for invalid JSON.
  SortedJson Take() {
    if (!error_.empty()) throw InputError(error_);
    return std::move(root_);
  }

  bool null() override { return Add(nullptr); }
  bool boolean(bool value) override { return Add(value); }
  bool number_integer(number_integer_t value) override { return Add(value); }
  bool number_unsigned(number_unsigned_t value) override { return Add(value); }
  bool number_float(number_float_t value, const string_t& /*text*/) override { return Add(value); }
  bool string(string_t& value) override { return Add(value); }
  bool binary(binary_t& /*value*/) override {  // only the binary formats have them
    error_ = fmt::format("{}: not valid JSON: a binary value", file_);
    return false;
  }
  bool start_object(std::size_t /*elements*/) override { return Open(SortedJson::object()); }
  bool key(string_t& key) override {
    open_.back().key = key;
    return true;
  }
  bool end_object() override { return Close(); }
  bool start_array(std::size_t /*elements*/) override { return Open(SortedJson::array()); }
  bool end_array() override { return Close(); }
  bool parse_error(std::size_t /*position*/,
                   const std::string& token,
                   const nlohmann::detail::exception& error) override {
    const std::string key = Key();
    error_ = fmt::format("{}: not valid JSON: {}", file_, error.what());
    if (error.id != kNumberOverflow || key.empty()) return false;
    error_ = fmt::format("{}: {}: {} is too large for a number", file_, key, token);
    // The field's own message, as for any value it refuses (a path takes the text).
    if (const ConfigField* field = FindField(key)) {
      try {
        RunConfig scratch;
        field->set(SortedJson(token), file_, &scratch);
      } catch (const InputError& refused) {
        error_ = refused.what();
      }
    }
    return false;
  }

 private:
  // nlohmann's out_of_range.406: "number overflow parsing '1e400'".
  static constexpr int kNumberOverflow = 406;

  struct Frame {
    SortedJson* node;  // an object or an array
    std::string key;   // of the value being read, in an object
  };

  // The value's place: the root, the open object's key, or the open array's end.
  SortedJson* Place() {
    if (open_.empty()) return &root_;
    SortedJson& node = *open_.back().node;
    if (node.is_array()) {
      node.push_back(nullptr);
      return &node.back();
    }
    return &node[open_.back().key];
  }
  bool Add(SortedJson value) {
    *Place() = std::move(value);
    return true;
  }
  bool Open(SortedJson container) {
    SortedJson* node = Place();
    *node = std::move(container);
    open_.push_back({node, ""});
    return true;
  }
  bool Close() {
    open_.pop_back();
    return true;
  }
  // The dotted key of the value being read (the keys of the open objects;
  // an array's items belong to its key).
  std::string Key() const {
    std::string key;
    for (const Frame& frame : open_) {
      if (!frame.node->is_object()) break;
      key += (key.empty() ? "" : ".") + frame.key;
    }
    return key;
  }

  std::string file_;
  SortedJson root_;
  std::vector<Frame> open_;
  std::string error_;
};

}  // namespace

void SetConfigField(const ConfigField& field, const std::string& text, SortedJson* config) {
  SortedJson value = FlagValue(field, text);
  RunConfig scratch;
  field.set(value, field.flag, &scratch);  // the type and the range, named by the flag
  SetDotted(field.key, std::move(value), config);
}

SortedJson ReadRunConfigJson(const fs::path& path) {
  const std::string text = ReadTextFile(path);
  ConfigParser parser(path.string());
  SortedJson::sax_parse(text, &parser);
  SortedJson config = parser.Take();
  PC_CHECK_INPUT(config.is_object(), "{}: the config must be a JSON object", path.string());
  CheckKnownKeys(config, "", path.string());
  ResolvePaths(fs::absolute(path).parent_path(), &config);
  return config;
}

RunConfig ParseRunConfig(const SortedJson& config_json, const std::string& where) {
  CheckKnownKeys(config_json, "", where);
  RunConfig config;
  for (const ConfigField& field : RunConfigFields()) {
    const SortedJson* value = Lookup(config_json, field.key);
    if (value != nullptr && !value->is_null()) field.set(*value, where, &config);
  }
  config.Check();
  return config;
}

SortedJson RunConfigJson(const RunConfig& config) {
  SortedJson json = SortedJson::object();
  for (const ConfigField& field : RunConfigFields()) {
    SortedJson value = field.get(config);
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

void AddSplitSettings(const RunConfig& config, nlohmann::ordered_json* settings) {
  if (config.test_every != DatasetOptions::kDefaultTestEvery) {
    AddConfigSettings(config, {"test_every"}, settings);
  }
}

DatasetOptions RunConfig::TrainDatasetOptions() const {
  DatasetOptions options;
  options.format = train_format;
  options.split = Split::kTrain;
  options.test_every = test_every;
  return options;
}

DatasetOptions RunConfig::TestDatasetOptions() const {
  DatasetOptions options;
  options.format = test.empty() ? train_format : test_format;
  options.split = Split::kTest;
  options.test_every = test_every;
  return options;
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
    if (model.enabled || !regressor_section(field.key)) field.check(*this);
  }
  // The regressor module's own rules, on what the table does not set too.
  if (model.enabled) model.map_relative.Check();
  candidates.Resolve(seed).Check();
  // The full value uses whichever criteria have input (a missing one is a factor 1);
  // an ablation that names a criterion needs its input.
  const bool has_difficulty = !predictions.empty() || (model.enabled && model.zero_shot);
  for (const Strategy strategy : select.strategies) {
    PC_CHECK_INPUT(strategy != Strategy::kNone || model.enabled,
                   "select.strategies: 'none' (real frames only) needs the regressor stages: "
                   "set model.enabled (--model true)");
    if (strategy == Strategy::kPoseCompass || strategy == Strategy::kPoseCompassDiverse) continue;
    PC_CHECK_INPUT(!CriteriaOf(strategy).diff || has_difficulty,
                   "select.strategies: '{}' needs f_diff: give 'predictions' (or enable "
                   "model.zero_shot)",
                   StrategyName(strategy));
    PC_CHECK_INPUT(!CriteriaOf(strategy).gs || !splat.empty(),
                   "select.strategies: '{}' needs f_gs: give 'splat' (and 'camera')",
                   StrategyName(strategy));
  }
  PC_CHECK_INPUT(!oracle.enabled || model.enabled,
                 "oracle.enabled adds fine-tune arms: set model.enabled (--model true)");
  PC_CHECK_INPUT(oracle.ground_truth.empty() || oracle.enabled,
                 "oracle.ground_truth is read only with oracle.enabled (--oracle true)");
  if (!model.enabled) return;
  PC_CHECK_INPUT(!oracle.enabled || (!splat.empty() && render.enabled),
                 "oracle.enabled renders the test poses: give 'splat' (or reconstruct.enabled) "
                 "and keep render.enabled");
  PC_CHECK_INPUT(align.method != AlignMethod::kModel || !align.model.empty(),
                 "align.method model needs align.model (--align-model), a TorchScript file");
  PC_CHECK_INPUT(!Synthesizes() || (!splat.empty() && render.enabled),
                 "the regressor stages fine-tune on renders: give 'splat' (or use only the "
                 "strategy none)");
  PC_CHECK_INPUT(
      model.kind != RegressorKind::kMapRelative || !splat.empty() || !model.baseline.empty(),
      "model.regressor map-relative trains its scene-coordinate network on the splat's "
      "depth: give 'splat' (or a trained model.baseline, or model.regressor image)");
  PC_CHECK_INPUT(finetune.adapt == AdaptMode::kHead || model.kind == RegressorKind::kMapRelative,
                 "finetune.adapt {}: the image regressor has no coordinate maps to adapt (use "
                 "head, or model.regressor map-relative)",
                 AdaptModeName(finetune.adapt));
  PC_CHECK_INPUT(
      finetune.adapt == AdaptMode::kHead || model.map_relative.source == CoordinateSource::kNetwork,
      "finetune.adapt {}: model.coordinates patch-index cannot take new frames (use "
      "head, or model.coordinates network)",
      AdaptModeName(finetune.adapt));
  PC_CHECK_INPUT(finetune.adapt != AdaptMode::kFrames || model.map_relative.frame_refine.enabled(),
                 "finetune.adapt frames adds the synthetic frames to the frame refinement, which "
                 "model.refine_frames 0 turns off (use map or head)");
  PC_CHECK_INPUT(finetune.adapt == AdaptMode::kHead || !splat.empty(),
                 "finetune.adapt {}: the synthetic frames' targets are the splat's depth at "
                 "their poses: give 'splat' (and 'camera')",
                 AdaptModeName(finetune.adapt));
}

std::vector<Strategy> RunConfig::SelectingStrategies() const {
  std::vector<Strategy> strategies;
  for (const Strategy strategy : select.strategies) {
    if (strategy != Strategy::kNone) strategies.push_back(strategy);
  }
  return strategies;
}

std::vector<std::string> RunConfig::OracleArms() const {
  if (!oracle.enabled || !model.enabled) return {};
  std::vector<std::string> arms = {kOracleSplatArm};
  if (!oracle.ground_truth.empty()) arms.push_back(kOracleArm);
  return arms;
}

std::vector<std::string> RunConfig::RenderedSets() const {
  std::vector<std::string> sets;
  for (const Strategy strategy : SelectingStrategies()) sets.emplace_back(StrategyName(strategy));
  for (const std::string& arm : OracleArms()) sets.push_back(arm);
  return sets;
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
