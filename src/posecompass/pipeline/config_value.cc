#include "posecompass/pipeline/config_value.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cmath>
#include <utility>

#include "posecompass/util/error.h"

namespace posecompass::config_value {
namespace {

namespace fs = std::filesystem;

// "<where>: <key>", or the key alone for a config built in code.
std::string Prefix(const Where& at) {
  return at.where.empty() ? std::string(at.key) : fmt::format("{}: {}", at.where, at.key);
}

std::string ReadString(const Json& value, const Where& at) {
  PC_CHECK_INPUT(value.is_string(), "{}: field '{}' must be a string", at.where, at.key);
  return value.get<std::string>();
}

// The range of an interval for --help: "", ">= 1", "> 0", "in [0, 3]".
// An unsigned type's 0 is shown; the other ends of a type are left out.
template <typename T>
std::string Describe(const Interval<T>& rule) {
  const bool has_min = rule.min != std::numeric_limits<T>::lowest() || std::is_unsigned_v<T>;
  const bool has_max = rule.max != std::numeric_limits<T>::max();
  if (has_min && has_max) {
    return fmt::format("in {}{}, {}]", rule.open_min ? "(" : "[", rule.min, rule.max);
  }
  if (has_min) return fmt::format("{} {}", rule.open_min ? ">" : ">=", rule.min);
  if (has_max) return fmt::format("<= {}", rule.max);
  return "";
}

std::string WithRange(std::string type, const std::string& range) {
  return range.empty() ? type : type + " " + range;
}

std::string Choices(const std::vector<std::string>& names) {
  return fmt::format("{{{}}}", fmt::join(names, ","));
}

// What an integer field takes, in full: "an integer in [1, 2147483647]".
template <typename T>
std::string IntegerRange(const Interval<T>& rule) {
  return fmt::format("an integer in [{}, {}]", rule.min, rule.max);
}

std::string NumberRange(const Interval<double>& rule) {
  return WithRange("a finite number", Describe(rule));
}

// Any JSON integer (or nothing: a fraction, a string, a number past int64 and
// uint64) as T when T holds it.
template <typename T>
std::optional<T> IntegerOf(const Json& value) {
  if (value.is_number_unsigned()) {
    const uint64_t number = value.get<uint64_t>();
    if (std::in_range<T>(number)) return static_cast<T>(number);
  } else if (value.is_number_integer()) {
    const int64_t number = value.get<int64_t>();
    if (std::in_range<T>(number)) return static_cast<T>(number);
  }
  return std::nullopt;
}

template <typename T>
void ReadInteger(const Json& value, const Where& at, const Interval<T>& rule, T* out) {
  const std::optional<T> number = IntegerOf<T>(value);
  PC_CHECK_INPUT(number.has_value() && rule.Admits(*number),
                 "{} must be {}, not {}",
                 Prefix(at),
                 IntegerRange(rule),
                 value.dump());
  *out = *number;
}

bool IsFiniteNumber(const Json& value) {
  return value.is_number() && std::isfinite(value.get<double>());
}

}  // namespace

void Read(const Json& value, const Where& at, const Interval<int>& rule, int* out) {
  ReadInteger(value, at, rule, out);
}
void Read(const Json& value, const Where& at, const Interval<uint64_t>& rule, uint64_t* out) {
  ReadInteger(value, at, rule, out);
}
void Read(const Json& value, const Where& at, const Interval<double>& rule, double* out) {
  PC_CHECK_INPUT(IsFiniteNumber(value) && rule.Admits(value.get<double>()),
                 "{} must be {}, not {}",
                 Prefix(at),
                 NumberRange(rule),
                 value.dump());
  *out = value.get<double>();
}
void Read(const Json& value,
          const Where& at,
          const Interval<double>& rule,
          std::optional<double>* out) {
  double number = 0.0;
  Read(value, at, rule, &number);
  *out = number;
}
void Read(const Json& value, const Where& at, const EachIn& rule, std::vector<double>* out) {
  bool valid = value.is_array() && !value.empty();
  for (const Json& item : value) {
    valid = valid && IsFiniteNumber(item) && item.get<double>() > rule.low &&
            item.get<double>() <= rule.high;
  }
  PC_CHECK_INPUT(valid,
                 "{} must be a non-empty list of numbers each in ({}, {}], not {}",
                 Prefix(at),
                 rule.low,
                 rule.high,
                 value.dump());
  out->clear();
  for (const Json& item : value) out->push_back(item.get<double>());
}
void Read(const Json& value, const Where& at, const NonEmpty& rule, std::vector<Strategy>* out) {
  PC_CHECK_INPUT(value.is_array(), "{}: field '{}' must be a list of strings", at.where, at.key);
  std::vector<std::string> names;
  for (const Json& item : value) {
    PC_CHECK_INPUT(item.is_string(), "{}: field '{}' must be a list of strings", at.where, at.key);
    names.push_back(item.get<std::string>());
  }
  std::vector<Strategy> strategies = ParseStrategies(names, Prefix(at));
  Admit(strategies, at, rule);
  *out = std::move(strategies);
}
void Read(const Json& value, const Where& at, AnyValue, bool* out) {
  PC_CHECK_INPUT(value.is_boolean(), "{}: field '{}' must be true or false", at.where, at.key);
  *out = value.get<bool>();
}
void Read(const Json& value, const Where& at, AnyValue, fs::path* out) {
  const std::string text = ReadString(value, at);
  if (!text.empty()) *out = text;  // an empty path keeps the default
}
void Read(const Json& value, const Where& at, AnyValue, std::map<std::string, fs::path>* out) {
  PC_CHECK_INPUT(value.is_object(), "{}: field '{}' must map labels to files", at.where, at.key);
  for (const auto& [label, path] : value.items()) {
    PC_CHECK_INPUT(
        path.is_string(), "{}: field '{}.{}' must be a file path", at.where, at.key, label);
    (*out)[label] = path.get<std::string>();
  }
}
void Read(const Json& value, const Where& at, AnyValue, DatasetFormat* out) {
  *out = ParseDatasetFormat(ReadString(value, at), Prefix(at));
}
void Read(const Json& value, const Where& at, AnyValue, CandidatePreset* out) {
  *out = ParseCandidatePreset(ReadString(value, at), Prefix(at));
}
void Read(const Json& value, const Where& at, AnyValue, AlignMethod* out) {
  *out = ParseAlignMethod(ReadString(value, at), Prefix(at));
}
void Read(const Json& value, const Where& at, AnyValue, ObservabilityVariant* out) {
  *out = ParseObservabilityVariant(ReadString(value, at), Prefix(at));
}
void Read(const Json& value, const Where& at, AnyValue, RegressorKind* out) {
  *out = ParseRegressorKind(ReadString(value, at), Prefix(at));
}
void Read(const Json& value, const Where& at, AnyValue, CoordinateSource* out) {
  *out = ParseCoordinateSource(ReadString(value, at), Prefix(at));
}
void Read(const Json& value, const Where& at, AnyValue, AdaptMode* out) {
  *out = ParseAdaptMode(ReadString(value, at), Prefix(at));
}
void Read(const Json& value, const Where& at, AnyValue, PoseChoice* out) {
  *out = ParsePoseChoice(ReadString(value, at), Prefix(at));
}
void Read(const Json& value, const Where& at, AnyValue, InitMode* out) {
  *out = ParseInitMode(ReadString(value, at), Prefix(at));
}

void Admit(int value, const Where& at, const Interval<int>& rule) {
  PC_CHECK_INPUT(
      rule.Admits(value), "{} must be {}, not {}", Prefix(at), IntegerRange(rule), value);
}
void Admit(uint64_t value, const Where& at, const Interval<uint64_t>& rule) {
  PC_CHECK_INPUT(
      rule.Admits(value), "{} must be {}, not {}", Prefix(at), IntegerRange(rule), value);
}
void Admit(double value, const Where& at, const Interval<double>& rule) {
  PC_CHECK_INPUT(std::isfinite(value) && rule.Admits(value),
                 "{} must be {}, not {}",
                 Prefix(at),
                 NumberRange(rule),
                 value);
}
void Admit(const std::optional<double>& value, const Where& at, const Interval<double>& rule) {
  if (value) Admit(*value, at, rule);
}
void Admit(const std::vector<double>& values, const Where& at, const EachIn& rule) {
  bool valid = !values.empty();
  for (const double value : values) {
    valid = valid && std::isfinite(value) && value > rule.low && value <= rule.high;
  }
  PC_CHECK_INPUT(valid,
                 "{} must be a non-empty list of numbers each in ({}, {}], not [{}]",
                 Prefix(at),
                 rule.low,
                 rule.high,
                 fmt::join(values, ", "));
}
void Admit(const std::vector<Strategy>& values, const Where& at, const NonEmpty&) {
  PC_CHECK_INPUT(!values.empty(), "{} must name at least one strategy", Prefix(at));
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
Json ToJson(ObservabilityVariant value) { return std::string(ObservabilityVariantName(value)); }
Json ToJson(RegressorKind value) { return std::string(RegressorKindName(value)); }
Json ToJson(InitMode value) { return std::string(InitModeName(value)); }
Json ToJson(CoordinateSource value) { return std::string(CoordinateSourceName(value)); }
Json ToJson(AdaptMode value) { return std::string(AdaptModeName(value)); }
Json ToJson(PoseChoice value) { return std::string(PoseChoiceName(value)); }

std::string TypeName(const int*, const Interval<int>& rule) {
  return WithRange("INT", Describe(rule));
}
std::string TypeName(const uint64_t*, const Interval<uint64_t>& rule) {
  return WithRange("INT", Describe(rule));
}
std::string TypeName(const double*, const Interval<double>& rule) {
  return WithRange("FLOAT", Describe(rule));
}
std::string TypeName(const std::optional<double>*, const Interval<double>& rule) {
  return WithRange("FLOAT", Describe(rule));
}
std::string TypeName(const std::vector<double>*, const EachIn& rule) {
  return fmt::format("FLOAT,... each in ({}, {}]", rule.low, rule.high);
}
std::string TypeName(const std::vector<Strategy>*, const NonEmpty&) { return "STRATEGY,..."; }
std::string TypeName(const bool*, AnyValue) { return "BOOL"; }
std::string TypeName(const fs::path*, AnyValue) { return "PATH"; }
std::string TypeName(const std::map<std::string, fs::path>*, AnyValue) { return "LABEL=PATH,..."; }
std::string TypeName(const DatasetFormat*, AnyValue) { return Choices(DatasetFormatNames()); }
std::string TypeName(const CandidatePreset*, AnyValue) { return Choices(CandidatePresetNames()); }
std::string TypeName(const AlignMethod*, AnyValue) { return Choices(AlignMethodNames()); }
std::string TypeName(const ObservabilityVariant*, AnyValue) {
  return Choices(ObservabilityVariantNames());
}
std::string TypeName(const RegressorKind*, AnyValue) {
  return Choices({std::string(RegressorKindName(RegressorKind::kImage)),
                  std::string(RegressorKindName(RegressorKind::kMapRelative))});
}
std::string TypeName(const CoordinateSource*, AnyValue) {
  return Choices({std::string(CoordinateSourceName(CoordinateSource::kNetwork)),
                  std::string(CoordinateSourceName(CoordinateSource::kPatchIndex))});
}
std::string TypeName(const AdaptMode*, AnyValue) {
  std::vector<std::string> names;
  for (const AdaptMode mode : {AdaptMode::kHead, AdaptMode::kFrames, AdaptMode::kMap}) {
    names.emplace_back(AdaptModeName(mode));
  }
  return Choices(names);
}
std::string TypeName(const PoseChoice*, AnyValue) {
  return Choices({std::string(PoseChoiceName(PoseChoice::kHead)),
                  std::string(PoseChoiceName(PoseChoice::kSupported))});
}
std::string TypeName(const InitMode*, AnyValue) {
  std::vector<std::string> names;
  for (const InitMode mode :
       {InitMode::kAuto, InitMode::kPoints, InitMode::kDepth, InitMode::kRandom}) {
    names.emplace_back(InitModeName(mode));
  }
  return Choices(names);
}

}  // namespace posecompass::config_value
